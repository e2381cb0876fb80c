"""Natural modes (suspension/analysis/modes.py): derived from the linear model and named."""

import numpy as np
import pytest

from suspension.analysis.modes import modes, plot_modes


def test_modes_are_derived_and_named(model, tmp_path):
    found = modes(model)
    assert sum(2 if m.oscillatory else 1 for m in found) == 20
    engine = [m for m in found if m.body == "engine" and m.damping < 0.02]
    assert len(engine) == 1 and 7.0 < engine[0].frequency_hz < 7.6  # lightly damped pitch
    seat = min(found, key=lambda m: m.frequency_hz)
    assert seat.body == "seat" and 0.4 < seat.frequency_hz < 0.6 and 0.6 < seat.damping < 0.8
    hop = [m for m in found if m.oscillatory and 9.0 < m.frequency_hz < 11.5]
    assert len(hop) == 2  # the two axle hop modes
    for m in found:  # eigenvalue and (frequency, damping) describe the same pole
        w = 2 * np.pi * m.frequency_hz
        assert m.eigenvalue.real == pytest.approx(-m.damping * w, rel=1e-9, abs=1e-9)
    plot_modes(found, str(tmp_path / "modes.png"))
    assert (tmp_path / "modes.png").exists()
