"""H-infinity (controllers/hinf.py): the generalized plant, the γ bound on the closed loop,
order reduction, and the shaping refused.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from refusals import assert_refuses

from controllers import HInfinity
from controllers.estimation.kalman import DEFAULT_SENSORS
from controllers.hinf import HINF_WEIGHTS, HInfShaping, delayed_zoh, generalized_plant
from suspension.analysis.linearization import linearize

INF, NAN = math.inf, math.nan


def test_hinf_gamma_bound_holds_on_the_closed_loop(model):
    c = HInfinity(model)
    CL = c.plant.lft(c.K, nu=model.n_a, ny=len(DEFAULT_SENSORS))
    assert np.all(CL.poles().real < 0)
    w = 2 * np.pi * np.geomspace(0.05, 200, 600)
    sv = np.asarray(control.singular_values_response(CL, w).magnitude)
    assert sv.max() <= c.gamma * (1 + 1e-6)
    assert 0 < c.gamma < 10


def test_hinf_order_reduction_keeps_a_stabilising_controller(model):
    full = HInfinity(model)
    reduced = HInfinity(model, order=16)
    assert reduced.K.nstates <= 16 < full.K.nstates
    CL = reduced.plant.lft(reduced.K, nu=2, ny=len(DEFAULT_SENSORS))
    assert np.all(CL.poles().real < 0)


def test_generalized_plant_has_the_expected_channels(model):
    P = generalized_plant(model)
    n_w = 2 + len(DEFAULT_SENSORS)
    n_z = 5 + model.n_a
    assert P.ninputs == n_w + model.n_a and P.noutputs == n_z + len(DEFAULT_SENSORS)
    # D12 full column rank and D21 full row rank (the synthesis assumptions)
    D = np.asarray(P.D)
    assert np.linalg.matrix_rank(D[:n_z, n_w:]) == model.n_a
    assert np.linalg.matrix_rank(D[n_z:, :n_w]) == len(DEFAULT_SENSORS)
    assert linearize(model).nstates == 20


API_CASES = [
    pytest.param(
        lambda: HInfShaping(rolloff=0.5), ValueError, "rolloff", id="hinf-rolloff-below-1"
    ),
    pytest.param(
        lambda: HInfShaping(road_velocity=0), ValueError, "road_velocity", id="hinf-road-velocity-0"
    ),
    pytest.param(
        lambda: HInfShaping(actuator_bandwidth_hz=INF),
        ValueError,
        "actuator_bandwidth_hz",
        id="hinf-bandwidth-inf",
    ),
    pytest.param(
        lambda: HInfShaping(gamma_margin=0.9),
        ValueError,
        ("gamma_margin", ">= 1"),
        id="hinf-gamma-margin-below-1",
    ),
    pytest.param(
        lambda: HInfShaping(washout_hz=-0.1), ValueError, ("washout_hz", ">= 0"), id="washout-neg"
    ),
    pytest.param(
        lambda: HInfShaping(other_washout_hz=NAN),
        ValueError,
        ("other_washout_hz", ">= 0"),
        id="other-washout-nan",
    ),
    pytest.param(
        lambda: HInfShaping(road_velocity=-1.0),
        ValueError,
        ("road_velocity", "or None"),
        id="hinf-road-velocity-negative",
    ),
    pytest.param(
        lambda: delayed_zoh(np.eye(2), np.ones((2, 1)), np.ones((2, 1)), 0.02, 0.02),
        ValueError,
        ("latency", "[0, T = 0.02)"),
        id="zoh-latency-a-whole-sample",
    ),
]


def _hinf(**options):
    from suspension import TruckModel

    return lambda: HInfinity(TruckModel(), **options)


API_CASES += [
    pytest.param(
        _hinf(latency=0.005, sampled=False), ValueError, ("latency", "sampled=True"), id="late-cont"
    ),
    pytest.param(
        _hinf(latency=0.02, sampled=True, sample_time=0.02),
        ValueError,
        ("latency", "[0, sample_time = 0.02)"),
        id="latency-a-whole-sample",
    ),
    pytest.param(
        _hinf(rate_limit=-1.0, sampled=True), ValueError, ("rate_limit", "> 0"), id="rate-limit-neg"
    ),
    pytest.param(
        _hinf(weights=HINF_WEIGHTS.replace(rate=1.0), rate_limit=1e6, sampled=False),
        ValueError,
        ("actuator_tau must be > 0", "weights.rate"),
        id="rate-weight-without-lag",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)


def _empty_truck_at_25():
    from controllers import make_controller
    from suspension import ISO8608Road, TruckModel, TruckParameters
    from suspension.truck.payload import with_payload

    empty = TruckModel(with_payload(TruckParameters(), 2500.0))
    road = ISO8608Road("C", speed=25.0, seed=0, length=700.0)
    return empty, road, make_controller("hinf", empty, road)


def _run(model, road, c, t_end=10.0):
    from scenarios.loop import run_closed_loop

    return run_closed_loop(model, road, c, t_end, conditions=c.conditions, engine="fixed-step")


def test_a_law_unstable_on_its_own_does_not_wind_up_when_the_limit_cuts_it(monkeypatch):
    empty, road, c = _empty_truck_at_25()
    assert np.max(np.abs(np.linalg.eigvals(c._A))) > 1.0  # the central controller: unstable
    assert np.max(np.abs(np.linalg.eigvals(c._A - c._L @ c._C))) < 1.0
    run = _run(empty, road, c)
    assert run.infeasible is None and run.saturated_fraction < 0.05
    # the same law with its states running on through the cut: held at the limit
    monkeypatch.setattr(c, "_L", None)
    wound = _run(empty, road, c)
    assert wound.saturated_fraction > 0.5 and wound.infeasible is not None
    assert wound.scorecard.a_w > 1.5 * run.scorecard.a_w


def test_within_the_force_limit_the_observer_form_is_the_law_itself(monkeypatch):
    from controllers import make_controller
    from suspension import ISO8608Road, TruckModel

    truck, road = TruckModel(), ISO8608Road("C", speed=20.0, seed=0)
    c = make_controller("hinf", truck, road)
    assert c._L is not None
    run = _run(truck, road, c, t_end=6.0)
    assert run.saturated_fraction == 0.0
    monkeypatch.setattr(c, "_L", None)
    plain = _run(truck, road, c, t_end=6.0)
    a, b = run.result.actuator_forces, plain.result.actuator_forces
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.max(np.abs(b)))


def test_a_law_stable_on_its_own_needs_no_anti_windup():
    from controllers.hinf import windup_gain

    A = np.diag([0.5, -0.9, 0.99])
    assert windup_gain(A, np.ones((1, 3))) is None
    A[2, 2] = 1.3
    L = windup_gain(A, np.array([[0.0, 0.0, 1.0]]))
    assert np.max(np.abs(np.linalg.eigvals(A - L @ np.array([[0.0, 0.0, 1.0]])))) < 1.0


def test_the_anti_windup_does_not_jolt_a_law_the_limit_cuts_now_and_then(monkeypatch):
    # the full truck on ISO D: the command meets the limit 1.5 % of the time; a gain that
    # moved the unstable pole far inside kicked the states at every cut (30 % at the limit)
    from controllers import make_controller
    from suspension import ISO8608Road, TruckModel

    truck, road = TruckModel(), ISO8608Road("D", speed=20.0, seed=0)
    c = make_controller("hinf", truck, road)
    run = _run(truck, road, c, t_end=20.0)
    monkeypatch.setattr(c, "_L", None)
    plain = _run(truck, road, c, t_end=20.0)
    assert 0.0 < plain.saturated_fraction < 0.05
    assert run.saturated_fraction <= plain.saturated_fraction + 0.005
    assert run.scorecard.a_w <= 1.01 * plain.scorecard.a_w
