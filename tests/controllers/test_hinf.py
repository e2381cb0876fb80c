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
