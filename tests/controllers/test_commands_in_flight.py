"""The commands in flight (controllers/commands_in_flight.py) against the plant's rule:
the command of sample k acts from t_k + latency on."""

import numpy as np
import pytest

from controllers.commands_in_flight import CommandsInFlight


@pytest.mark.parametrize("latency", [0.0, 0.004, 0.02, 0.026, 0.06])
def test_the_acting_command_is_the_one_the_latency_says(latency):
    T = 0.02
    flight = CommandsInFlight(latency, T, 1)
    assert sum(d for _, d, _ in flight.until_acting()) == pytest.approx(latency)
    for k in range(6):
        t = k * T
        # the sensors read before a command due at this very instant acts: the last one
        # due strictly before t (nothing sent: zero)
        due = [j for j in range(k) if j * T + latency < t - 1e-12]
        expected = float(due[-1] + 1) if due else 0.0
        assert flight.acting[0] == expected
        now, after = flight.over_this_sample(np.array([k + 1.0]))
        # after the rest of the latency: the next command due within this sample
        later = [j for j in range(k + 1) if j * T + latency <= t + flight.rest + 1e-12]
        assert after[0] == (float(later[-1] + 1) if later else 0.0) and now is flight.acting
        flight.send(np.array([k + 1.0]))


def test_a_negative_latency_is_refused():
    with pytest.raises(ValueError, match="latency must be a finite number >= 0 s"):
        CommandsInFlight(-0.01, 0.02, 2)
