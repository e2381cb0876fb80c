"""The LQG (controllers/lqg.py) in its closed loop: accelerometer biases and the
unmodelled force of the pneumatic springs."""

import dataclasses

import numpy as np
import pytest

from controllers import make_controller
from controllers.estimation.kalman import is_accelerometer
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.conditions import REALISTIC
from suspension.hardware.sensors import SENSOR_CATALOGUE, SensorSet
from suspension.roads import ISO8608Road

ROAD = ISO8608Road("C", speed=20.0, length=300.0, seed=0)


def biased(conditions, bias: float):
    """``conditions`` with every accelerometer of the catalogue reading ``bias`` too."""
    sensors = [
        dataclasses.replace(s, bias=bias) if is_accelerometer(s.signal) else s
        for s in SENSOR_CATALOGUE.values()
    ]
    return conditions.replace(sensors=SensorSet(sensors))


def _run(name, model, conditions, t_end=12.0):
    c = make_controller(name, model, ROAD, conditions=conditions)
    return run_closed_loop(
        model, ROAD, c, t_end, conditions=conditions, skip=2.0, engine="fixed-step"
    )


@pytest.fixture(scope="module")
def passive_a_w(model):
    return _run("passive", model, REALISTIC).scorecard.a_w


@pytest.mark.parametrize("name", ["lqg", "lqr"])
def test_an_accelerometer_bias_barely_moves_the_ride(model, passive_a_w, name):
    # the LQR in realistic mode is the LQG with the LQR's weights; before the offset
    # states it sat at the force limit (55 % of the samples here, 73 % on iso-c-20)
    runs = {b: _run(name, model, biased(REALISTIC, b)) for b in (0.0, 0.05)}
    change = {b: 100 * (r.scorecard.a_w / passive_a_w - 1) for b, r in runs.items()}
    for b, r in runs.items():
        assert r.saturated_fraction <= 0.05, (b, r.saturated_fraction)
        assert change[b] < -25.0, change  # it does control
    # measured: lqg −35.5 and −35.4 %, lqr −50.3 and −50.4 %
    assert abs(change[0.05] - change[0.0]) < 3.0, change


def test_the_estimate_learns_the_bias_in_the_loop(model):
    learnt, offsets = {}, {}
    for bias in (0.0, 0.05):
        c = make_controller("lqg", model, ROAD, conditions=biased(REALISTIC, bias))
        c.linear_form = lambda: None  # sampled from Python: the estimator read here is the loop's
        run_closed_loop(model, ROAD, c, 8.0, conditions=c.conditions, engine="fixed-step")
        learnt[bias], offsets[bias] = c.estimator.bias(), c.estimator.force_offsets()
    assert set(learnt[0.05]) == {"seat_acc", "chassis_acc", "chassis_pitch_acc"}
    # the linearisation's own error reads as an offset too (measured: 0.009, 0.035,
    # −0.012 without a bias); the bias adds to it (measured: 0.0505, 0.0505, 0.0500)
    for name, value in learnt[0.05].items():
        assert abs(value - learnt[0.0][name] - 0.05) < 0.005, (name, value)
    # the force offsets take up the pneumatic springs' rectified force (measured
    # −0.3 and −0.15 kN), whatever the bias
    assert np.all(np.abs(offsets[0.0]) > 50.0) and np.all(np.abs(offsets[0.0]) < 3e3)
    np.testing.assert_allclose(offsets[0.05], offsets[0.0], atol=50.0)
