"""The MPC's settings (controllers/mpc/settings.py): the values refused, naming the
parameter.
"""

from __future__ import annotations

import math

import pytest
from refusals import assert_refuses

import controllers
from controllers import MPCSettings, RideWeights
from controllers.mpc import MPC_WEIGHTS

INF, NAN = math.inf, math.nan


def _mpc(**kwargs):
    return lambda: controllers.MPCSettings(**kwargs)


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda: MPCSettings(horizon=1), "horizon"),
        # refused at once, not after minutes of building (2 000 stages: 110 s, 845 MB)
        (lambda: MPCSettings(horizon=2000), "horizon must be an integer from 2 to 500"),
        (lambda: MPCSettings(degree=7), "degree"),
        (lambda: MPCSettings(weights=MPC_WEIGHTS.replace(effort=-1.0)), "effort"),
        (lambda: MPCSettings(weights={"comfort": 1.0}), "weights"),
        (lambda: MPCSettings(weights=RideWeights(wk_shaping=False)), "wk_shaping"),
        (lambda: MPCSettings(force_limit=0.0), "force_limit"),
        (lambda: MPCSettings(travel_limit=float("nan")), "travel_limit"),
        (lambda: MPCSettings(mode="fast"), "mode"),
        (lambda: MPCSettings(qp_solver="cplex"), "qp_solver"),
        (lambda: MPCSettings(max_iter=0), "max_iter"),
        (lambda: MPCSettings(time_budget=-1.0), "time_budget"),
        (lambda: MPCSettings(tyre_contact_margin=1.0), r"tyre_contact_margin .*\[0, 1\)"),
        (lambda: MPCSettings(tyre_contact_margin=-0.1), "tyre_contact_margin"),
        (lambda: MPCSettings(tyre_contact_margin=NAN), "tyre_contact_margin"),
        (lambda: MPCSettings(tyre_contact_margin="0.1"), "tyre_contact_margin"),
    ],
)
def test_bad_settings_are_refused(make, fragment):
    with pytest.raises(ValueError, match=fragment):
        make()


def test_bad_backend_settings_name_the_parameter():
    with pytest.raises(ValueError, match="backend"):
        MPCSettings(backend="fortran")
    with pytest.raises(ValueError, match="time_budget"):
        MPCSettings(time_budget="soon")


API_CASES = [
    pytest.param(_mpc(max_iter=0), ValueError, "max_iter", id="mpc-max-iter-0"),
    pytest.param(_mpc(horizon=1), ValueError, "horizon", id="mpc-horizon-1"),
    pytest.param(_mpc(horizon=2.5), ValueError, "horizon", id="mpc-horizon-float"),
    pytest.param(_mpc(degree=9), ValueError, "degree", id="mpc-degree-9"),
    pytest.param(_mpc(qp_solver="foo"), ValueError, "qp_solver", id="mpc-qp-solver-foo"),
    pytest.param(_mpc(mode="x"), ValueError, "mode", id="mpc-mode-x"),
    pytest.param(_mpc(force_limit=0), ValueError, "force_limit", id="mpc-force-limit-0"),
    pytest.param(_mpc(rate_limit=NAN), ValueError, "rate_limit", id="mpc-rate-limit-nan"),
    pytest.param(_mpc(tol=-1e-6), ValueError, "tol", id="mpc-tol-negative"),
    pytest.param(_mpc(time_budget=0), ValueError, "time_budget", id="mpc-time-budget-0"),
    pytest.param(_mpc(jit="yes"), ValueError, "jit", id="mpc-jit-string"),
    pytest.param(
        _mpc(weights=controllers.RideWeights(wk_shaping=False)),
        ValueError,
        "wk_shaping",
        id="mpc-weights-without-wk",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
