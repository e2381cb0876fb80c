"""The numerical findings of Simeon et al. (1994), Section 3, on this implementation
(scenarios/experiments/paper.py).
"""

import numpy as np
import pytest

from scenarios.experiments.paper import (
    INDEX3_TOLERANCES,
    ODASSL_TOLERANCES,
    condition_numbers,
    dae_ode_agreement,
    drift_profile,
    index3_failure,
)
from suspension import simulate

TIMES = (1.0, 5.0, 10.0, 20.0)


@pytest.mark.parametrize("lambda_scale", [1.0, 1e-6])
def test_index3_bdf_breaks_down_in_the_first_fraction_of_a_second(model, lambda_scale):
    outcome = index3_failure(model, lambda_scale=lambda_scale)
    assert outcome.failed
    assert outcome.t_fail < 0.5
    # the step size collapsed (h near machine precision) or the step limit ran out
    assert (
        outcome.last_step is not None and outcome.last_step < 1e-8
    ) or "mxstep" in outcome.reason


def test_index3_breaks_down_where_stabilised_form_runs(model, paper_road):
    assert index3_failure(model, **ODASSL_TOLERANCES).failed
    ggl = simulate(model, paper_road, 20.0, "ggl", **ODASSL_TOLERANCES)
    assert ggl.t[-1] == 20.0


@pytest.fixture(scope="module")
def runs(model, paper_road):
    out = {}
    for name in ("index1", "ggl", "state-space"):
        out[name] = simulate(model, paper_road, 20.0, name, **INDEX3_TOLERANCES)
    return out


def test_index1_drifts_off_the_position_constraint_and_the_drift_grows(runs):
    drift = drift_profile(runs["index1"], TIMES)
    assert all(b > a for a, b in zip(drift, drift[1:]))  # monotone growth
    assert drift[-1] > 50 * drift[0]  # roughly quadratic over 1 s -> 20 s
    # while it keeps the twice-differentiated constraint it was given
    assert np.max(np.abs(runs["index1"].Gv)) < INDEX3_TOLERANCES["atol"]


def test_stabilised_dae_and_state_space_hold_the_constraint(runs):
    atol = INDEX3_TOLERANCES["atol"]
    ggl = drift_profile(runs["ggl"], TIMES)
    index1 = drift_profile(runs["index1"], TIMES)
    assert runs["ggl"].max_constraint_residual < 1e-3 * atol
    assert np.max(np.abs(runs["ggl"].Gv)) < atol
    assert ggl[-1] <= ggl[0] * 10  # no growth
    assert index1[-1] > 100 * ggl[-1]
    assert runs["state-space"].max_constraint_residual < 1e-14  # exact by construction


def test_dae_and_state_space_ode_agree_on_the_seat(model, paper_road):
    a = dae_ode_agreement(model, paper_road)
    assert a["max_abs_p9_difference"] < 1e-6
    assert a["max_abs_p9"] > 1e-3  # the seat really moves
    assert a["max_rel_lambda_difference"] < 1e-5


def test_lambda_scaling_tames_the_newton_matrix(model):
    table = condition_numbers(model, steps=(1e-1, 1e-3, 1e-5, 1e-7), scales=(1.0, 1e-6))
    for unscaled, scaled in zip(table[1.0], table[1e-6]):
        assert scaled < 1e-2 * unscaled
