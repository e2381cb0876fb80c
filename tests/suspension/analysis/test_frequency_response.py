"""Frequency responses (suspension/analysis/frequency_response.py): the linear Bode plot
against sine runs of the nonlinear truck.
"""

import numpy as np
import pytest

from suspension.analysis.frequency_response import nonlinear_frequency_response, plot_bode_check
from suspension.analysis.linearization import linearize


@pytest.fixture(scope="module")
def sys(model):
    return linearize(model)


def test_bode_matches_nonlinear_sine_runs(model, sys, tmp_path):
    freqs = [0.7, 2.0, 5.0]
    nonlinear = nonlinear_frequency_response(model, freqs, actuator=0, output="seat_acc")
    linear = np.array(
        [complex(np.asarray(sys["seat_acc", "a13"](2j * np.pi * f)).ravel()[0]) for f in freqs]
    )
    assert np.all(np.abs(nonlinear - linear) < 0.02 * np.abs(linear))
    path = tmp_path / "bode.png"
    plot_bode_check(sys, freqs, nonlinear, "a13", "seat_acc", str(path))
    assert path.stat().st_size > 10_000
