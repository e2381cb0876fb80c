"""The registry of designs (controllers/registry.py): one entry per name, designs stamped
with their conditions, user designs, and what make_controller refuses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from realism_cases import design_on_flat, flat_road, truck
from refusals import assert_refuses

import controllers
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
from scenarios.loop import IDEAL, REALISTIC, design_and_run
from suspension import ISO8608Road
from suspension.hardware.actuator import Actuation
from suspension.hardware.sensors import Sensor, SensorSet
from suspension.simulation.engine import LinearFeedback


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


INF, NAN = math.inf, math.nan


_SMALL = [Sensor("seat_acc", 0.1)]


def test_every_design_declares_what_it_needs():
    assert design_names()[:2] == ("passive", "skyhook")
    for name, design in DESIGNS.items():
        assert design.name == name and design.road_knowledge in ROAD_KNOWLEDGE
        own = design.weights is not None and not isinstance(design.weights, RideWeights)
        assert set(design.tunable) <= set(WEIGHT_FIELDS) or (own and design.tunable)
        # every weighted design is tunable, the nonlinear MPCs included
        assert (design.weights is None) == (not design.tunable), name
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
        with pytest.raises(ValueError, match="built a object, not a Controller"):
            make_controller("not-a-controller", model)
    finally:
        unregister_design("not-a-controller")


def test_a_controller_that_skipped_the_base_init_is_refused_by_name(model):
    """A subclass whose __init__ forgot super().__init__ gave an AttributeError traceback
    ('no attribute sample_time') from deep in the registry."""
    from controllers import Controller

    class NoSuper(Controller):
        def __init__(self, model) -> None:
            self.gain = 1.0

        def update(self, t, y):
            return np.zeros(2)

    register_design("no-super", lambda r: NoSuper(r.model))
    try:
        with pytest.raises(ValueError, match=r"NoSuper without model.*super\(\).__init__"):
            make_controller("no-super", model)
    finally:
        unregister_design("no-super")


def test_weights_for_a_design_without_any_are_refused(model):
    with pytest.raises(ValueError, match="'passive' has no ride-cost weights"):
        make_controller("passive", model, weights=RideWeights())


def test_an_unknown_controller_is_refused(model):
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid", model, conditions=IDEAL)


def test_make_controller_refuses_an_actuation_of_the_wrong_type():
    with pytest.raises(TypeError, match="actuation"):
        design_on_flat("lqr", actuation="ideal")


def test_make_controller_refuses_conditions_of_the_wrong_type():
    with pytest.raises(TypeError, match="conditions"):
        make_controller("lqr", truck(), flat_road(), conditions="ideal", sample_time=0.02)


@pytest.mark.parametrize("preview_m", [-1.0, NAN, True, "10"], ids=["neg", "nan", "bool", "str"])
def test_make_controller_names_preview_m(preview_m):
    # the range is PreviewSpec's look_ahead now (make_controller's preview_m is gone)
    with pytest.raises(ValueError, match="look_ahead"):
        design_on_flat("mpc", preview_m=preview_m)


def test_make_controller_names_itself_when_a_sensor_is_missing():
    with pytest.raises(ValueError, match="controller 'lqr'"):
        design_on_flat("lqr", sensors=SensorSet(_SMALL))


@pytest.mark.parametrize("name", ["lqr", "mpc"])
def test_exact_sensors_can_design_the_estimating_controllers(name):
    exact = SensorSet(noise_scale=0.0)
    design_on_flat(name, sensors=exact, preview_m=10.0)


API_CASES = [
    pytest.param(
        lambda: controllers.make_controller("pid", truck(), conditions=IDEAL),
        ValueError,
        "pid",
        id="make-controller-pid",
    ),
    pytest.param(
        lambda: controllers.make_controller("lqr", truck(), sample_time=0, conditions=IDEAL),
        ValueError,
        "sample_time",
        id="make-controller-sample-time-0",
    ),
    pytest.param(
        lambda: controllers.make_controller("passive", truck(), sample_time=-1.0, conditions=IDEAL),
        ValueError,
        "sample_time",
        id="make-controller-sample-time-negative",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    truck()  # built outside the timing
    assert_refuses(call, error, fragments)


REALISM_CASES = [
    # controllers under realism
    pytest.param(
        lambda: design_on_flat("lqr", sensors=SensorSet(_SMALL)),
        ValueError,
        ("x13", "no sensor measures", "['seat_acc']"),
        id="lqr-reads-what-the-sensor-set-lacks",
    ),
    pytest.param(
        lambda: design_on_flat("mpc", sensors=SensorSet(_SMALL), preview_m=10.0),
        ValueError,
        ("cabin_acc", "no sensor measures"),
        id="mpc-ekf-reads-what-the-sensor-set-lacks",
    ),
    pytest.param(
        # refused by the Conditions now, which take the sensors
        lambda: design_on_flat("lqr", sensors=_SMALL),
        TypeError,
        "SensorSet",
        id="sensors-a-list",
    ),
    pytest.param(
        lambda: design_on_flat("hinf", sensors=SensorSet(), actuation=Actuation(latency=0.02)),
        ValueError,
        ("latency", "sample_time = 0.02"),
        id="hinf-latency-equal-to-the-sample-time",
    ),
    pytest.param(
        lambda: design_on_flat("lqr", sensors=SensorSet(), actuation=Actuation(latency=0.03)),
        ValueError,
        ("latency", "sample_time = 0.02"),
        id="kalman-latency-beyond-the-sample-time",
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    truck()  # built outside the timing
    assert_refuses(call, error, fragments)


@pytest.mark.parametrize("name", [n for n, d in DESIGNS.items() if d.road_knowledge == "preview"])
def test_a_previewing_design_without_a_road_to_read_is_refused(name):
    # in the ideal loop the previewing designs read the road itself: without one, refused
    with pytest.raises(ValueError, match=f"controller '{name}' previews the road"):
        make_controller(name, truck(), conditions=IDEAL)


def test_a_design_told_other_conditions_runs_under_the_true_ones():
    """design_conditions: the LQG designed for 10 ms runs where the latency is 20 ms
    (a whole sample, which no design may be told); it is stamped with the conditions it
    runs under and remembers what it was told."""
    later = REALISTIC.replace(actuation=Actuation(latency=0.02))
    assert_refuses(
        lambda: make_controller("lqg", truck(), flat_road(), conditions=later),
        ValueError,
        ("latency", "sample_time = 0.02"),
    )
    c = make_controller("lqg", truck(), flat_road(), conditions=later, design_conditions=REALISTIC)
    assert c.conditions == later and c.design_conditions == REALISTIC
    assert c.estimator.latency == pytest.approx(REALISTIC.actuation.latency)
    run = design_and_run("passive", truck(), flat_road(), 0.2, later)
    assert run.conditions["latency_s"] == pytest.approx(0.02)
    assert run.conditions["designed_for"] is None  # told the truth
    from scenarios.loop.runner import run_closed_loop

    told = run_closed_loop(truck(), flat_road(), c, 0.2, conditions=later).conditions
    assert told["latency_s"] == pytest.approx(0.02)
    assert told["designed_for"]["latency_s"] == pytest.approx(REALISTIC.actuation.latency)


@pytest.mark.parametrize(
    "told, fragment",
    [(IDEAL, "sensors"), (REALISTIC.replace(preview=None), "preview sensor")],
    ids=["ideal-told-of-a-realistic-loop", "no-preview-sensor"],
)
def test_design_conditions_must_read_the_same_kinds_of_signal(told, fragment):
    assert_refuses(
        lambda: make_controller("lqg", truck(), flat_road(), design_conditions=told),
        ValueError,
        ("design_conditions", fragment),
    )


def test_a_design_may_default_to_other_weights_in_the_ideal_loop():
    """The LQR's realistic defaults are the LQG's tuned ones; on the exact state it takes
    the ride cost's own (the tuned ones run its front travel past the limit there)."""
    lqr = DESIGNS["lqr"]
    assert lqr.default_weights(REALISTIC) == lqr.weights != lqr.ideal_weights
    assert lqr.default_weights(IDEAL) == lqr.ideal_weights == RideWeights()
    ideal = make_controller("lqr", truck(), flat_road(), conditions=IDEAL)
    realistic = make_controller("lqr", truck(), flat_road())
    assert ideal.weights == RideWeights() and realistic.weights == lqr.weights
    with pytest.raises(TypeError, match="ideal_weights must be a RideWeights"):
        register_design("bad-ideal", lambda r: None, weights=RideWeights(), ideal_weights=1.0)


def test_a_users_linear_law_may_list_its_signals_in_its_own_order():
    # the engines measure a law's signals in the law's order: the check must too
    from types import SimpleNamespace

    from controllers import Controller
    from controllers.registry import _check_linear_form
    from suspension import TruckModel
    from suspension.simulation.engine import LinearFeedback

    gain = np.array([[-1000.0, 200.0], [300.0, -4000.0]])
    signals = ["chassis_vel_rear", "chassis_vel_front"]

    class Static(Controller):
        def __init__(self, law_order, law_gain):
            super().__init__(TruckModel(), signals, 0.02)
            self.law = LinearFeedback.build(law_order, 2, D=law_gain)

        def update(self, t, y):
            return gain @ np.asarray(y)

        def linear_form(self):
            return self.law

    design = SimpleNamespace(name="static")
    _check_linear_form(design, Static(signals[::-1], gain[:, ::-1]))  # the same law
    with pytest.raises(ValueError, match="is not its update"):
        _check_linear_form(design, Static(signals[::-1], gain))  # columns not reordered
    with pytest.raises(ValueError, match="reads x13, which its controller does not measure"):
        _check_linear_form(design, Static(["x13", signals[1]], gain))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"A": np.eye(3)}, "LinearFeedback.B must have shape (3, 2) (3 states (A), 2 forces"),
        ({"D": np.ones((2, 3))}, "LinearFeedback.D must have shape (2, 2)"),
        ({"D": np.full((2, 2), np.nan)}, "LinearFeedback.D must be finite: 4 of its entries"),
        ({"D": np.diag([np.inf, 1.0])}, "LinearFeedback.D must be finite: 1 of its entries"),
        ({"D": "gains"}, "LinearFeedback.D must be a matrix of numbers, got str"),
        ({"estimate_names": ("v1",), "G": np.zeros((1, 1))}, "LinearFeedback.G must have"),
    ],
)
def test_a_linear_form_made_by_hand_is_refused_naming_the_matrix(kwargs, fragment):
    # built directly, not through LinearFeedback.build: the shapes and values are checked
    z = np.zeros
    mats = dict(A=z((0, 0)), B=z((0, 2)), C=z((2, 0)), D=z((2, 2)), E=z((0, 2)), F=z((0, 2)))
    with pytest.raises(ValueError) as info:
        LinearFeedback(**{**mats, **kwargs}, measurements=("x13", "x23"))
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("form", "fragment"),
    [
        (lambda: "a law", "its linear_form() must return a LinearFeedback or None, got str"),
        (
            lambda: LinearFeedback.build(("x13",), 3),
            "its linear_form() commands 3 forces; the truck has 2 actuators",
        ),
        (
            lambda: LinearFeedback.build(("x13",), 2, D=np.full((2, 1), np.nan)),
            "its linear_form(): LinearFeedback.D must be finite",
        ),
    ],
)
def test_a_users_linear_form_that_is_no_law_of_its_truck_is_refused(form, fragment):
    from types import SimpleNamespace

    from controllers import Controller
    from controllers.registry import _check_linear_form
    from suspension import TruckModel

    class Says(Controller):
        def __init__(self):
            super().__init__(TruckModel(), ["x13"], 0.02)

        def update(self, t, y):
            return np.zeros(2)

        def linear_form(self):
            return form()

    with pytest.raises(ValueError) as info:
        _check_linear_form(SimpleNamespace(name="says"), Says())
    assert "design 'says': " + fragment in str(info.value)
