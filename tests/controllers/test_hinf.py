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
from controllers.hinf import HInfShaping, generalized_plant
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
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
