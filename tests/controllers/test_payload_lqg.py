"""Multi-model LQR and gain scheduling over the payload (controllers/payload_lqg.py):
computed, not assumed.
"""

import numpy as np
import pytest

from controllers import LQG, make_controller
from controllers.payload_lqg import (
    PAYLOAD_GRID,
    ScheduledGain,
    lq_cost,
    multi_model_lqr,
    paper_truck,
    payload_designs,
)
from scenarios.experiments.road_names import make_road
from scenarios.loop import REALISTIC
from suspension import TruckModel, TruckParameters
from suspension.hardware.conditions import IDEAL
from suspension.truck.payload import PAPER_PAYLOAD, with_payload

WEIGHTS = LQG.DEFAULT_WEIGHTS


@pytest.fixture(scope="module")
def designs():
    # the ideal LQR's plant (no road states, no actuator lag): small and quick
    return payload_designs(TruckParameters(), ("13", "23"), WEIGHTS, None, 0.0)


def test_cost_gradient_is_the_derivative(designs):
    d, K = designs[0], designs[-1].K
    J, g = lq_cost(d, K)
    i, j = np.unravel_index(np.argmax(np.abs(g)), g.shape)
    h = 1e-4 * max(abs(K[i, j]), 1.0)
    E = np.zeros_like(K)
    E[i, j] = h
    fd = (lq_cost(d, K + E)[0] - lq_cost(d, K - E)[0]) / (2 * h)
    assert fd == pytest.approx(g[i, j], rel=1e-4)
    # each payload's own LQR is its own optimum
    assert J > lq_cost(d, d.K)[0]


@pytest.mark.parametrize("objective", ["worst", "mean"])
def test_multi_model_gain_reduces_the_worst_case_cost(designs, objective):
    result = multi_model_lqr(designs, PAYLOAD_GRID, objective=objective, max_iter=100)
    nominal = np.array([lq_cost(d, designs[-1].K)[0] / lq_cost(d, d.K)[0] for d in designs])
    np.testing.assert_allclose(result.nominal_ratios, nominal, rtol=1e-9)
    assert nominal.max() > 1.01  # the full truck's gain is off on the empty one
    robust = np.array([lq_cost(d, result.K)[0] / lq_cost(d, d.K)[0] for d in designs])
    assert np.all(robust >= 1 - 1e-9)
    assert robust.max() < nominal.max() - 0.3 * (nominal.max() - 1)
    if objective == "mean":
        assert robust.mean() < nominal.mean()


def test_schedule_interpolates_between_designs(designs):
    schedule = ScheduledGain(PAYLOAD_GRID, tuple(d.K for d in designs))
    np.testing.assert_array_equal(schedule(PAYLOAD_GRID[1]), designs[1].K)
    mid = 0.5 * (PAYLOAD_GRID[1] + PAYLOAD_GRID[2])
    np.testing.assert_allclose(schedule(mid), 0.5 * (designs[1].K + designs[2].K))
    with pytest.raises(ValueError, match="payload"):
        schedule(20000.0)


def test_payload_controllers_by_name_share_the_estimator_and_differ_in_gain():
    model = TruckModel(with_payload(None, 4750.0))
    nominal = make_controller("lqg-nominal", model, conditions=IDEAL)
    scheduled = make_controller("lqg-scheduled", model, conditions=IDEAL)
    own = make_controller("lqg", model, conditions=IDEAL)
    assert nominal.name == "lqg-nominal" and scheduled.name == "lqg-scheduled"
    np.testing.assert_allclose(nominal.estimator.L, own.estimator.L)
    full = make_controller("lqg", TruckModel(), conditions=IDEAL)
    np.testing.assert_allclose(nominal.lqr.K, full.lqr.K)
    assert not np.allclose(scheduled.lqr.K, nominal.lqr.K)


@pytest.mark.parametrize(
    "name", [pytest.param("mpc-nominal", marks=pytest.mark.slow), "lq-preview-nominal"]
)
def test_nominal_preview_designs_are_made_for_the_full_truck(name):
    empty = TruckModel(with_payload(None, 2500.0))
    road = make_road("iso:C", speed=20.0, seed=0, length=300)
    nominal = make_controller(name, empty, road, conditions=REALISTIC)
    own = make_controller(name.removesuffix("-nominal"), empty, road, conditions=REALISTIC)
    assert nominal.name == name and nominal.model.parameters.m7 == PAPER_PAYLOAD
    assert own.model.parameters.m7 == 2500.0
    # the same design otherwise: sensors and rate
    assert nominal.measurements == own.measurements
    assert nominal.sample_time == own.sample_time


def test_designs_for_the_full_truck_ignore_whether_the_truck_levels_its_load():
    # a not-levelled payload shortens the springs' reference lengths; the full truck's
    # design is the levelled paper truck's whatever the truck it runs on does
    road = make_road("iso:C", speed=20.0, seed=0, length=300)
    sunk = TruckModel(with_payload(None, 7000.0, levelled=False))
    level = TruckModel(with_payload(None, 7000.0))
    assert sunk.parameters.l13 < level.parameters.l13  # the premise: the truck differs
    assert paper_truck(sunk).parameters == paper_truck(level).parameters
    a, b = (make_controller("lqg-nominal", m, road, conditions=REALISTIC) for m in (sunk, level))
    assert np.array_equal(a.lqr.K, b.lqr.K)
