"""Equal-effort tuning (scenarios/experiments/equal_effort.py): the target force reached,
and every bad request refused before the first closed loop.
"""

from __future__ import annotations

import math

import pytest
from refusals import assert_refuses

from scenarios.experiments.equal_effort import tune_effort
from scenarios.experiments.road_names import make_road
from suspension import roads

INF, NAN = math.inf, math.nan


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _tune(name="lqr", target=2000.0, **kwargs):
    kwargs.setdefault("road", _flat())
    return lambda: tune_effort(name, target, t_end=0.1, engine="fixed-step", **kwargs)


@pytest.mark.slow
def test_equal_effort_tuning_reaches_the_target_force():
    from scenarios.experiments.equal_effort import tune_effort

    road = make_road("iso:C", speed=20.0, seed=3, length=100)
    tuned = tune_effort("lqr", 2500.0, road, 3.0, engine="fixed-step")
    assert tuned.reached and tuned.evaluations <= 8
    assert tuned.run.scorecard.actuator_rms == pytest.approx(2500.0, rel=0.02)
    assert tuned.scale > 1  # less force than the default design: a larger effort weight
    with pytest.raises(ValueError, match="has no effort weight"):
        tune_effort("passive", 2500.0, road, 3.0)


def test_equal_effort_accepts_the_controller_name_as_make_controller_does():
    """Refused for its seed, not for its name: 'LQR' is lqr, as in make_controller."""
    with pytest.raises(ValueError, match="seed"):
        tune_effort(" LQR ", 2000.0, _flat(), 0.1, seed=-1)


REALISM_CASES = [
    # equal effort: every one refused before the first closed loop
    pytest.param(_tune("passive"), ValueError, ("'passive'", "effort weight"), id="tune-passive"),
    pytest.param(_tune("pid"), ValueError, ("'pid'", "lqr"), id="tune-unknown"),
    pytest.param(_tune(target=0.0), ValueError, ("target_rms", "> 0"), id="tune-target-0"),
    pytest.param(_tune(target=-1.0), ValueError, "target_rms", id="tune-target-negative"),
    pytest.param(_tune(target=NAN), ValueError, "target_rms", id="tune-target-nan"),
    pytest.param(_tune(target=INF), ValueError, "target_rms", id="tune-target-inf"),
    pytest.param(_tune(target=True), ValueError, "target_rms", id="tune-target-bool"),
    pytest.param(_tune(target="2000"), ValueError, "target_rms", id="tune-target-string"),
    pytest.param(_tune(target=None), ValueError, "target_rms", id="tune-target-none"),
    pytest.param(
        _tune(target=3e4),
        ValueError,
        ("target_rms = 30000 N", "force_limit = 30000 N"),
        id="tune-target-at-the-default-force-limit",
    ),
    pytest.param(
        _tune(target=2e4, force_limit=1e4),
        ValueError,
        ("target_rms", "force_limit = 10000 N"),
        id="tune-target-above-the-force-limit",
    ),
    pytest.param(_tune(road="iso-c"), TypeError, "road", id="tune-road-string"),
    pytest.param(_tune(conditions="ideal"), TypeError, "conditions", id="tune-conditions-str"),
    pytest.param(_tune(seed=-1), ValueError, "seed", id="tune-seed-negative"),
    pytest.param(_tune(seed=1.5), ValueError, "seed", id="tune-seed-float"),
    pytest.param(
        _tune("LQR", seed=-1), ValueError, "seed", id="tune-name-is-case-blind-as-make-controller"
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)
