"""The registry of designs: one entry per name, designs stamped with their conditions."""

import numpy as np
import pytest

from controllers import (
    DESIGNS,
    Controller,
    RideWeights,
    design_names,
    get_design,
    make_controller,
    register_design,
    unregister_design,
)
from controllers.registry import ROAD_KNOWLEDGE, WEIGHT_FIELDS
from scenarios.experiments.compare import compare
from scenarios.loop import IDEAL, REALISTIC, design_and_run, run_closed_loop
from scenarios.study import Study, study_from_dict
from suspension import FlatRoad, ISO8608Road, TruckModel


class _Gain(Controller):
    """A user's design: a force proportional to the chassis velocity above each axle."""

    def __init__(self, model, gain, sample_time):
        super().__init__(model, ["chassis_vel_rear", "chassis_vel_front"], sample_time)
        self.gain = gain

    def update(self, t, y):
        return self.gain * np.asarray(y)


@pytest.fixture
def user_design():
    def build(request):
        return _Gain(request.model, 1e3 * request.weights.comfort, request.sample_time)

    register_design("user-gain", build, weights=RideWeights(), road_knowledge="none")
    yield "user-gain"
    unregister_design("user-gain")


def test_every_design_declares_what_it_needs():
    assert design_names()[:2] == ("passive", "skyhook")
    for name, design in DESIGNS.items():
        assert design.name == name and design.road_knowledge in ROAD_KNOWLEDGE
        assert set(design.tunable) <= set(WEIGHT_FIELDS)
        assert (design.weights is None) == (not design.tunable) or name.startswith("mpc")
        if design.nominal_of is not None:
            base = DESIGNS[design.nominal_of]
            assert (design.weights, design.sample_time) == (base.weights, base.sample_time)
    # the previewing designs are the ones that read the road ahead; lqr-road reads it now
    previewing = {n for n, d in DESIGNS.items() if d.road_knowledge == "preview"}
    assert previewing == {
        "lq-preview",
        "mpc",
        "mpc-no-preview",
        "linear-mpc",
        "mpc-nominal",
        "lq-preview-nominal",
    }
    assert get_design("lqr-road").road_knowledge == "present"


def test_names_are_case_blind_and_unknown_ones_are_listed():
    assert get_design(" LQG ") is DESIGNS["lqg"]
    with pytest.raises(ValueError, match="unknown controller 'pid'; choose from passive"):
        get_design("pid")


def test_a_design_is_stamped_with_its_name_and_conditions(model):
    road = ISO8608Road("C", speed=20.0)
    for conditions in (REALISTIC, IDEAL):
        c = make_controller("LQR-road", model, road, conditions=conditions)
        assert c.name == "lqr-road" and c.conditions is conditions
    # realistic by default; the ideal loop is asked for by name
    assert make_controller("passive", model).conditions is REALISTIC
    assert make_controller("passive", model).sample_time == REALISTIC.sample_time
    assert make_controller("mpc", model, road, conditions=IDEAL).sample_time == 0.02
    assert make_controller("lqr", model, conditions=IDEAL).sample_time == 0.01


def test_the_runner_refuses_a_design_made_for_other_conditions(model):
    road = FlatRoad(20.0)
    ideal = make_controller("lqr", model, road, conditions=IDEAL)
    with pytest.raises(ValueError, match="designed for ideal conditions"):
        run_closed_loop(model, road, ideal, 0.2, conditions=REALISTIC)
    # without conditions a design runs under its own
    assert run_closed_loop(model, road, ideal, 0.2).conditions["mode"] == "ideal"


def test_a_hand_made_state_feedback_is_refused_by_the_realistic_default(model):
    from controllers import LQR

    with pytest.raises(ValueError, match="no sensor measures"):
        run_closed_loop(model, FlatRoad(20.0), LQR(model), 0.2, engine="fixed-step")


def test_a_user_design_runs_like_a_built_in(model, user_design):
    road = ISO8608Road("C", speed=20.0, length=200.0)
    assert user_design in design_names()
    soft, stiff = (
        design_and_run(
            user_design,
            model,
            road,
            2.0,
            IDEAL,
            weights=RideWeights(comfort=c),
            engine="fixed-step",
        )
        for c in (1.0, 5.0)
    )
    assert soft.controller == user_design
    assert stiff.scorecard.actuator_rms > soft.scorecard.actuator_rms > 0


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"road_knowledge": "psychic"}, "road_knowledge must be one of"),
        ({"tunable": ("comfort",)}, "are not weights it takes"),
        ({"nominal_of": "nope"}, "nominal_of 'nope' is not a design"),
        ({"sample_time": 0.0}, "sample_time must be a finite number > 0 s"),
    ],
)
def test_a_bad_registration_is_refused_naming_the_field(changes, fragment):
    with pytest.raises(ValueError, match=fragment):
        register_design("bad-design", lambda r: None, **changes)
    assert "bad-design" not in DESIGNS


def test_a_taken_name_is_refused_unless_replaced(user_design):
    with pytest.raises(ValueError, match="registered already"):
        register_design(user_design, lambda r: None)
    with pytest.raises(KeyError, match="no design 'nope'"):
        unregister_design("nope")


def test_a_design_that_builds_no_controller_is_refused(model):
    register_design("not-a-controller", lambda r: object())
    try:
        with pytest.raises(TypeError, match="built a object, not a Controller"):
            make_controller("not-a-controller", model)
    finally:
        unregister_design("not-a-controller")


def test_weights_for_a_design_without_any_are_refused(model):
    with pytest.raises(ValueError, match="'passive' has no ride-cost weights"):
        make_controller("passive", model, weights=RideWeights())


#: Duration of each run of the study-against-compare check (s).
DURATION = 3.0


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["ideal", "realistic"])
def test_a_study_of_every_design_equals_compare_run_by_run(mode, tmp_path):
    """The study's worker and compare design and run through the one function."""
    names = list(design_names())
    spec = study_from_dict(
        {
            "scenario": "iso-c-20",
            "controllers": names,
            "run": {"duration": DURATION, "mode": mode},
            "axes": {"road.seed": [0, 1]},
        },
        "every-design",
    )
    results = Study(spec, tmp_path / "study").run(executor="serial", progress=False).results
    assert (results["error"] == "").all(), results.loc[results["error"] != "", "error"].tolist()
    conditions = REALISTIC if mode == "realistic" else IDEAL
    compared = 0
    for seed in (0, 1):
        road = ISO8608Road("C", speed=20.0, seed=seed)
        runs = compare(
            road,
            names,
            DURATION,
            model=TruckModel(),
            conditions=conditions,
            seed=seed,
            progress=False,
            engine="fixed-step",
        )
        for name, run in runs.items():
            row = results[(results["controller"] == name) & (results["road.seed"] == seed)]
            late = (run.solve_times.get("deadline_misses") or 0) + np.nan_to_num(
                row["deadline_misses"].iloc[0]
            )
            if mode == "realistic" and late:  # an enforced wall-clock deadline: load, not logic
                continue
            assert row["a_w"].iloc[0] == pytest.approx(run.scorecard.a_w, rel=1e-9), name
            compared += 1
    # every run of the ideal loop; the realistic MPCs may miss a deadline on a busy machine
    assert compared >= (len(names) * 2 if mode == "ideal" else len(names))
