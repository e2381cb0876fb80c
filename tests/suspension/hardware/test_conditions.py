"""The conditions of a run (suspension/hardware/conditions.py): the fields and modes refused."""

from __future__ import annotations

import pytest
from refusals import assert_refuses

from controllers import make_controller
from scenarios.loop import IDEAL, REALISTIC, Conditions, conditions_for, run_closed_loop
from suspension import Actuation, FlatRoad, Sensor, SensorSet


@pytest.mark.parametrize(
    "changes",
    [
        {"tyre_contact": "liftoff"},
        {"sample_time": -0.02},
        {"sensors": "all"},
        {"preview": 15.0},
        {"actuation": None},
    ],
    ids=["tyre-typo", "sample-time-negative", "sensors-str", "preview-number", "actuation-none"],
)
def test_conditions_refuse_bad_fields(changes):
    with pytest.raises((TypeError, ValueError), match=next(iter(changes))):
        Conditions(**changes)


REALISM_CASES = [
    pytest.param(lambda: conditions_for("Ideal"), ValueError, ("mode", "'Ideal'"), id="mode-typo")
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)


def test_the_mode_says_how_much_realism_applies():
    assert REALISTIC.mode == "realistic" and IDEAL.mode == "ideal"
    assert IDEAL.replace(sensors=SensorSet()).mode == "partly realistic"
    assert REALISTIC.replace(tyre_contact="linear").mode == "partly realistic"


def test_conditions_built_twice_are_the_same_conditions():
    # a design is run only under the conditions it was made for: equal ones must compare equal
    def build():
        return Conditions(sensors=SensorSet([Sensor("seat_acc", 0.1)], noise_scale=2.0))

    assert build() == build() and hash(build().sensors) == hash(build().sensors)
    assert build() != Conditions(sensors=SensorSet([Sensor("seat_acc", 0.2)], noise_scale=2.0))
    assert build() != build().replace(preview=None)
    assert Conditions() == REALISTIC


def test_a_design_runs_under_equal_conditions_built_anew(model):
    def realistic():
        return Conditions(sensors=SensorSet(), actuation=Actuation(latency=0.01))

    road = FlatRoad(20.0)
    lqg = make_controller("lqg", model, road, conditions=realistic())
    run = run_closed_loop(model, road, lqg, 0.2, engine="fixed-step", conditions=realistic())
    assert run.conditions["mode"] == "realistic"
    with pytest.raises(ValueError, match="designed for realistic conditions"):
        run_closed_loop(model, road, lqg, 0.2, conditions=realistic().replace(sample_time=0.04))
