"""Runs that are no performance figure: diverged, or held by the saturation (feasibility.py)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from controllers import RideWeights
from scenarios.experiments.compare import INFEASIBLE, scorecard_table, to_records, warnings_for
from scenarios.loop import design_and_run
from scenarios.loop.feasibility import infeasibility
from suspension import ISO8608Road, TruckModel, defaults


@pytest.fixture(scope="module")
def passive_card():
    road = ISO8608Road("C", speed=20.0, length=200.0)
    return design_and_run("passive", TruckModel(), road, 1.0, engine="fixed-step").scorecard


def test_a_quiet_run_is_a_performance_figure(passive_card):
    assert infeasibility(passive_card, 0.0) is None
    assert infeasibility(passive_card, defaults.MAX_SATURATED_FRACTION) is None


@pytest.mark.parametrize(
    ("changes", "saturated", "fragment"),
    [
        ({}, 0.06, "held by the saturation: at the force limit in 6.0 %"),
        ({"travel_peak_front": 0.31}, 0.0, "diverged: 310 mm of travel, beyond 3 x the 100 mm"),
        ({"a_w": math.nan}, 0.0, "diverged: a score is not finite"),
        ({"actuator_rms": math.inf}, 0.0, "diverged: a score is not finite"),
    ],
    ids=["saturated", "travel-beyond-physical", "a_w-nan", "force-inf"],
)
def test_a_diverged_or_saturated_run_says_why(passive_card, changes, saturated, fragment):
    card = dataclasses.replace(passive_card, **changes)
    assert fragment in infeasibility(card, saturated)


def test_an_estimator_that_lost_the_truck_is_diverged(passive_card):
    working = {"v1": 0.05, "v3": 0.02}
    assert infeasibility(passive_card, 0.0, working) is None
    lost = {"v1": 0.05, "v2": 136.0}
    assert infeasibility(passive_card, 0.0, lost) == (
        "diverged: the estimate of v2 is off by 136 m/s RMS, beyond 1 m/s"
    )
    assert "v3 is off by nan" in infeasibility(passive_card, 0.0, {"v1": 0.1, "v3": math.nan})


@pytest.mark.slow
def test_a_lqr_gain_held_by_the_saturation_is_flagged_not_scored():
    # the realistic LQR at a tenth of the effort weight of the old one's (which, before the
    # estimators learnt the springs' mean force, saturated 73 % of the time): it saturates
    # more than half the time on ISO C, and with ten times the force limit its travel runs away
    model, road = TruckModel(), ISO8608Road("C", speed=20.0, seed=0)
    weights = RideWeights(effort=0.01)
    runs = {
        "passive": design_and_run("passive", model, road, 20.0, engine="fixed-step"),
        "lqr": design_and_run("lqr", model, road, 20.0, weights=weights, engine="fixed-step"),
        "lqg": design_and_run("lqg", model, road, 20.0, engine="fixed-step"),
    }
    assert runs["lqr"].infeasible.startswith("held by the saturation")
    assert runs["lqg"].infeasible is None and runs["passive"].infeasible is None
    table = scorecard_table(runs)
    delta = table.headers.index("Δa_w")
    rows = {r[0]: r for r in table.rows}
    assert rows["lqr"][delta] == INFEASIBLE and rows["lqg"][delta].endswith("%")
    records = {r["controller"]: r for r in to_records(runs)}
    assert (
        records["lqr"]["infeasible"] == runs["lqr"].infeasible and not records["lqg"]["infeasible"]
    )
    assert any(w.startswith("lqr: infeasible, held by the saturation") for w in warnings_for(runs))
    unbounded = design_and_run(
        "lqr", model, road, 20.0, weights=weights, engine="fixed-step", force_limit=300e3
    )
    assert unbounded.infeasible.startswith("diverged")


def test_a_travel_over_a_tight_limit_breaks_the_limit_it_does_not_diverge(passive_card):
    # a 1 mm limit asked for: the passive truck's 29 mm is a limit broken, not a divergence
    tight = dataclasses.replace(passive_card, travel_limit=0.001, travel_peak_rear=0.029)
    assert infeasibility(tight, 0.0) is None
    far = dataclasses.replace(tight, travel_peak_rear=0.31)
    assert "beyond 3 x the 100 mm stroke" in infeasibility(far, 0.0)
