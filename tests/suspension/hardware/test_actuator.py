"""Actuators and latency (suspension/hardware/actuator.py): a first-order lag, a rate limit,
a delay of whole output intervals, measured latency rounded up, and the values refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import Simulator, TruckModel
from suspension.hardware.actuator import Actuation, Actuator
from suspension.roads import FlatRoad
from suspension.simulation.simulator import output_grid


def _step_feedback(t_step: float):
    def feedback(t, p, v, u, a):
        return np.array([1000.0, 0.0]) if t >= t_step - 1e-12 else np.zeros(2)

    return feedback


INF, NAN = math.inf, math.nan


DT_OUT = 0.002  # the closed loop's output interval


@pytest.mark.parametrize(
    ("engine", "formulation"), [("adaptive", "ggl"), ("fixed-step", "state-space")]
)
def test_actuator_step_reaches_63_percent_at_its_time_constant(engine, formulation):
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), formulation, engine=engine, rtol=1e-9, atol=1e-11)
    grid = output_grid(0.0, 0.2, 0.002)
    actuator = Actuator(bandwidth_hz=5.0, rate_limit=None)
    res = sim.engine.run(grid, 5, _step_feedback(0.05), actuation=Actuation(actuator, 0.0))
    tau = actuator.time_constant
    i = int(np.argmin(np.abs(res.t - (0.05 + tau))))
    expected = 1 - np.exp(-(res.t[i] - 0.05) / tau)
    assert res.actuator_forces[i, 0] / 1000.0 == pytest.approx(expected, abs=2e-5)
    assert res.actuator_forces[i, 0] / 1000.0 == pytest.approx(0.632, abs=0.02)


def test_rate_limit_holds():
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), "state-space", engine="fixed-step")
    grid = output_grid(0.0, 0.2, 0.002)
    actuator = Actuator(bandwidth_hz=20.0, rate_limit=2e4)
    res = sim.engine.run(grid, 5, _step_feedback(0.05), actuation=Actuation(actuator, 0.0))
    rate = np.diff(res.actuator_forces[:, 0]) / 0.002
    assert rate.max() == pytest.approx(2e4, rel=1e-3)


@pytest.mark.parametrize(
    ("engine", "formulation"), [("adaptive", "ggl"), ("fixed-step", "state-space")]
)
def test_latency_shifts_the_force_by_exactly_its_length(engine, formulation):
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), formulation, engine=engine)
    grid = output_grid(0.0, 0.2, 0.002)
    ideal = Actuator(bandwidth_hz=None, rate_limit=None)
    forces = [
        sim.engine.run(
            grid, 5, _step_feedback(0.05), actuation=Actuation(ideal, lat)
        ).actuator_forces[:, 0]
        for lat in (0.0, 0.006)
    ]
    assert np.array_equal(forces[1][3:], forces[0][:-3])
    assert forces[0][np.searchsorted(grid, 0.05) + 1] == 1000.0


def test_latency_off_the_output_grid_is_refused():
    with pytest.raises(ValueError, match=r"latency = 0\.003 s must be a whole multiple"):
        Actuation(latency=0.003).delay_intervals(0.002)
    with pytest.raises(ValueError, match=r"bandwidth_hz must be a finite number > 0 Hz"):
        Actuator(bandwidth_hz=-1.0)


def test_measured_latency_is_the_controllers_own_compute_time():
    import time as _time

    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), "state-space", engine="fixed-step")
    grid = output_grid(0.0, 0.1, 0.002)
    step = _step_feedback(0.05)

    def slow(t, p, v, u, a):
        _time.sleep(0.0045)  # more than two output intervals of compute
        return step(t, p, v, u, a)

    ideal = Actuator(bandwidth_hz=None, rate_limit=None)
    res = sim.engine.run(grid, 5, slow, actuation=Actuation(ideal, measured_latency=True))
    k = int(np.searchsorted(grid, 0.05))
    force = res.actuator_forces[:, 0]
    assert np.all(force[k + 1 : k + 3] == 0.0)  # not before 4.5 ms have passed
    assert force[k + 10] == 1000.0


@pytest.mark.parametrize(
    "latency, intervals", [(0.0, 0), (0.002, 1), (0.006, 3), (0.01, 5), (0.02, 10)]
)
def test_latency_is_a_whole_number_of_output_intervals(latency, intervals):
    assert Actuation(latency=latency).delay_intervals(DT_OUT) == intervals


@pytest.mark.parametrize(
    "compute, intervals",
    [(0.0, 0), (1e-6, 1), (0.002, 1), (0.002 + 1e-7, 2), (0.0039, 2), (0.0041, 3)],
)
def test_measured_latency_rounds_the_compute_time_up(compute, intervals):
    """A command never acts before it was computed: ceil, exact multiples kept."""
    measured = Actuation(latency=0.01, measured_latency=True)
    assert measured.delay_intervals(DT_OUT, compute) == intervals


def test_first_order_actuator_time_constant_and_rate_limit():
    a = Actuator(bandwidth_hz=10.0, rate_limit=1e5)
    assert a.time_constant == pytest.approx(1 / (20 * math.pi))
    assert a.rate(1000.0, 0.0) == pytest.approx(1000.0 / a.time_constant)
    assert a.rate(1e6, 0.0) == 1e5 and a.rate(-1e6, 0.0) == -1e5
    ideal = Actuator(None, None)
    assert not ideal.dynamic and ideal.time_constant == 0.0
    assert Actuation(ideal, latency=0.0).ideal and not Actuation(ideal, latency=0.002).ideal


REALISM_CASES = [
    # the actuator
    pytest.param(lambda: Actuator(0.0), ValueError, ("bandwidth_hz", "> 0"), id="bandwidth-0"),
    pytest.param(lambda: Actuator(-10.0), ValueError, "bandwidth_hz", id="bandwidth-negative"),
    pytest.param(lambda: Actuator(NAN), ValueError, "bandwidth_hz", id="bandwidth-nan"),
    pytest.param(lambda: Actuator(INF), ValueError, "bandwidth_hz", id="bandwidth-inf"),
    pytest.param(lambda: Actuator(True), ValueError, "bandwidth_hz", id="bandwidth-bool"),
    pytest.param(lambda: Actuator("10"), ValueError, "bandwidth_hz", id="bandwidth-string"),
    pytest.param(lambda: Actuator(10.0, 0.0), ValueError, "rate_limit", id="rate-limit-0"),
    pytest.param(lambda: Actuator(10.0, NAN), ValueError, "rate_limit", id="rate-limit-nan"),
    pytest.param(
        lambda: Actuator(None, 1e6),
        ValueError,
        ("rate_limit", "bandwidth_hz"),
        id="rate-limit-on-an-ideal-force-source",
    ),
    # latency
    pytest.param(lambda: Actuation(latency=-0.01), ValueError, ("latency", ">= 0"), id="lat-neg"),
    pytest.param(lambda: Actuation(latency=NAN), ValueError, "latency", id="latency-nan"),
    pytest.param(lambda: Actuation(latency=INF), ValueError, "latency", id="latency-inf"),
    pytest.param(lambda: Actuation(latency=True), ValueError, "latency", id="latency-bool"),
    pytest.param(lambda: Actuation(latency=None), ValueError, "latency", id="latency-none"),
    pytest.param(lambda: Actuation(actuator=None), TypeError, "actuator", id="actuator-none"),
    pytest.param(
        lambda: Actuation(measured_latency=1), ValueError, "measured_latency", id="measured-int"
    ),
    pytest.param(
        lambda: Actuation(latency=0.003).delay_intervals(DT_OUT),
        ValueError,
        ("latency = 0.003", "dt_out = 0.002", "0.004"),
        id="latency-off-the-output-grid",
    ),
    pytest.param(
        lambda: Actuation().delay_intervals(0.0), ValueError, ("dt_out", "> 0"), id="dt-out-0"
    ),
    pytest.param(lambda: Actuation().delay_intervals(NAN), ValueError, "dt_out", id="dt-out-nan"),
    pytest.param(
        lambda: Actuation(measured_latency=True).delay_intervals(DT_OUT, -1e-3),
        ValueError,
        ("compute_time", ">= 0"),
        id="compute-time-negative",
    ),
    pytest.param(
        lambda: Actuation(measured_latency=True).delay_intervals(DT_OUT, INF),
        ValueError,
        "compute_time",
        id="compute-time-inf",
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)
