"""The closed loop (scenarios/loop/runner.py): saturation, the two plant forms, noise by
seed, the scoring window, and the controllers, settings and engines it refuses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from realism_cases import design_on_flat, flat_road, realism, truck
from refusals import FAST_STUDY, assert_refuses

import controllers
import suspension
from controllers import LQG, LQR, Controller, Passive, make_controller
from scenarios.experiments.road_names import make_road
from scenarios.loop import IDEAL, REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel
from suspension.hardware.actuator import Actuation, Actuator
from suspension.hardware.sensors import Sensor, SensorSet
from suspension.roads import CosineBump, FlatRoad, ISO8608Road

INF, NAN = math.inf, math.nan


class _Scripted(Controller):
    """Returns good forces until ``t_bad``, then ``bad`` (a value or a callable of n_a)."""

    def __init__(self, model, name: str, bad, t_bad: float = 0.05) -> None:
        super().__init__(model, (), 0.01)
        self.name, self.bad, self.t_bad = name, bad, t_bad

    def update(self, t, y):
        if t < self.t_bad - 1e-9:
            return np.zeros(self.model.n_a)
        return self.bad(self.model.n_a) if callable(self.bad) else self.bad


def _passive(sample_time=0.01):
    return lambda: controllers.Passive(truck(), sample_time=sample_time)


CLOSED_LOOP_CASES = [
    pytest.param(
        dict(controller=_passive(2.0), t_end=1.0),
        ValueError,
        ("passive", "sample"),
        id="sample-time-longer-than-run",
    ),
    pytest.param(
        dict(controller=_passive(1.0), t_end=1.0),
        ValueError,
        ("passive", "sample"),
        id="sample-time-equal-to-run",
    ),
    pytest.param(dict(force_limit=0.0), ValueError, "force_limit", id="force-limit-0"),
    pytest.param(dict(force_limit=NAN), ValueError, "force_limit", id="force-limit-nan"),
    pytest.param(dict(dt_out=0.003), ValueError, "dt_out", id="dt-out-does-not-divide-sample-time"),
    pytest.param(dict(dt_out=0.0), ValueError, "dt_out", id="dt-out-0"),
    pytest.param(dict(t_end=0.0), ValueError, "t_end", id="t-end-0"),
    pytest.param(dict(t_end=NAN), ValueError, "t_end", id="t-end-nan"),
    pytest.param(dict(t_end=1e9), ValueError, ("t_end", "5e+06"), id="t-end-over-output-limit"),
    pytest.param(dict(skip=-1.0), ValueError, "skip", id="skip-negative"),
    pytest.param(dict(travel_limit=0.0), ValueError, "travel_limit", id="travel-limit-0"),
    pytest.param(dict(formulation="index7"), ValueError, "formulation", id="formulation-index7"),
    pytest.param(dict(rtol=0.0), ValueError, "rtol", id="rtol-0"),
    pytest.param(dict(road="paper"), TypeError, "road", id="road-is-a-string"),
    pytest.param(dict(road=None), TypeError, ("road", "FlatRoad"), id="road-is-none"),
    pytest.param(dict(model=None), TypeError, ("model", "TruckModel"), id="model-is-none"),
    pytest.param(dict(model="truck"), TypeError, ("model", "str"), id="model-is-a-string"),
    pytest.param(
        dict(controller=lambda: "lqr"), TypeError, "controller", id="controller-is-a-string"
    ),
    pytest.param(
        dict(controller=lambda: controllers.Passive(suspension.TruckModel(actuators=("13",)))),
        ValueError,
        "actuators",
        id="controller-for-other-actuators",
    ),
]


class _loop:
    """A call that designs ``name`` (with sensors and a 10 m preview sensor by default)
    and runs it for 0.1 s under the same conditions.

    ``run`` (fields of :func:`_conditions`) runs it under other conditions: the
    controller is then unstamped, as one made by hand is, so that the runner's
    own checks of those conditions refuse it (a stamped one is refused for the
    mismatch first).  ``options`` go to ``run_closed_loop``.

    :meth:`design` builds the controller ahead of the timed refusal (an MPC's
    first design compiles its QP assembly); a design that fails is left to
    the call.
    """

    def __init__(
        self, name: str = "lqr", *, design: dict | None = None, run: dict | None = None, **options
    ) -> None:
        self.name, self.run, self.options = name, run, options
        self.realism = {"sensors": SensorSet(), "preview_m": 10.0} if design is None else design
        self.controller = None

    def design(self) -> None:
        try:
            self.controller = design_on_flat(self.name, **self.realism)
        except Exception:  # refused at design: the timed call shows it
            self.controller = None

    def __call__(self):
        c = self.controller
        if c is None:
            c = design_on_flat(self.name, **self.realism)
        conditions = c.conditions
        if self.run is not None:
            conditions = realism(**self.run)
            c.designed_as(c.name, None)  # as if made by hand: runs under any conditions
        return run_closed_loop(
            truck(), flat_road(), c, 0.1, engine="fixed-step", conditions=conditions, **self.options
        )


_SMALL = [Sensor("seat_acc", 0.1)]


MAX_OUTPUT_S = 10_000  # 5e6 output points at 2 ms: the longest run


ENGINE_CASES = [
    pytest.param(
        dict(engine="fixed-step", formulation="ggl"),
        ValueError,
        ("formulation", "ggl", "state-space"),
        id="fixed-step-with-ggl",
    ),
    pytest.param(
        dict(engine="fixed-step", formulation="index3"),
        ValueError,
        ("formulation", "index3"),
        id="fixed-step-with-index3",
    ),
    pytest.param(dict(engine="warp"), ValueError, ("engine", "warp"), id="engine-warp"),
    pytest.param(dict(engine="Fixed-Step"), ValueError, ("engine", "Fixed-Step"), id="case"),
    pytest.param(dict(engine=None), ValueError, "engine", id="engine-none"),
    pytest.param(
        dict(engine="fixed-step", dt_out=0.003),
        ValueError,
        ("dt_out", "sample_time"),
        id="fixed-step-dt-out-does-not-divide-sample-time",
    ),
    pytest.param(
        dict(engine="fixed-step", dt_out=0.02),
        ValueError,
        ("dt_out", "sample_time"),
        id="fixed-step-dt-out-longer-than-sample-time",
    ),
    pytest.param(
        dict(engine="fixed-step", controller=_passive(0.003)),
        ValueError,
        ("sample_time", "0.003"),
        id="fixed-step-sample-time-not-multiple",
    ),
    pytest.param(
        dict(engine="fixed-step", t_end=1e9),
        ValueError,
        ("t_end", str(MAX_OUTPUT_S)),
        id="fixed-step-t-end-over-output-limit",
    ),
    pytest.param(dict(engine="fixed-step", t_end=-1.0), ValueError, "t_end", id="t-end-negative"),
    pytest.param(
        dict(engine="fixed-step", force_limit=math.inf), ValueError, "force_limit", id="force-inf"
    ),
    pytest.param(dict(engine="fixed-step", skip=-1.0), ValueError, "skip", id="skip-negative"),
    pytest.param(
        dict(engine="fixed-step", substeps=0), TypeError, "substeps", id="substeps-not-an-option"
    ),
    pytest.param(dict(engine="adaptive", rtol=0.0), ValueError, "rtol", id="adaptive-rtol-0"),
]


def test_saturation_is_enforced_and_counted(model):
    road = CosineBump(height=0.05, length=1.0, start=2.0, speed=15.0)
    run = run_closed_loop(
        model, road, LQR(model), 2.0, formulation="state-space", force_limit=500.0, conditions=IDEAL
    )
    assert np.max(np.abs(run.result.actuator_forces)) <= 500.0
    assert run.saturated_fraction > 0


def test_ggl_and_state_space_plants_give_the_same_closed_loop(model):
    road = CosineBump(height=0.02, length=1.0, start=2.0, speed=15.0)
    runs = [
        run_closed_loop(
            model, road, LQR(model), 1.5, formulation=f, rtol=1e-8, atol=1e-10, conditions=IDEAL
        )
        for f in ("ggl", "state-space")
    ]
    assert np.max(np.abs(runs[0].result.p[:, 8] - runs[1].result.p[:, 8])) < 1e-6
    assert np.max(np.abs(runs[0].result.actuator_forces - runs[1].result.actuator_forces)) < 1.0


def test_closed_loop_noise_by_seed():
    model, road = TruckModel(), make_road("iso:C", speed=20.0, seed=1, length=200)
    lqg = LQG(model, sample_time=0.02)  # made by hand: runs under the conditions given
    sensed = IDEAL.replace(sensors=SensorSet())
    runs = [
        run_closed_loop(model, road, lqg, 2.0, engine="fixed-step", conditions=sensed, seed=s)
        for s in (5, 5, 6)
    ]
    forces = [r.result.actuator_forces for r in runs]
    assert np.array_equal(forces[0], forces[1]) and not np.allclose(forces[0], forces[2])


def test_a_controller_reading_what_no_sensor_measures_is_refused():
    model, road = TruckModel(), make_road("iso:C", speed=20.0, seed=1, length=200)
    # reads the exact state; made by hand, so the sensors, not the stamp, refuse it
    lqr = LQR(model)
    sensed = IDEAL.replace(sensors=SensorSet())
    with pytest.raises(ValueError, match="which no sensor measures"):
        run_closed_loop(model, road, lqr, 1.0, engine="fixed-step", conditions=sensed)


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


def test_an_explicit_skip_is_kept_and_the_default_follows_the_rule():
    from controllers import make_controller
    from scenarios import run_closed_loop
    from suspension import TruckModel, defaults

    model, road = TruckModel(), ISO8608Road("C", speed=20.0, length=200.0)
    c = make_controller("passive", model, conditions=IDEAL)
    assert (
        run_closed_loop(model, road, c, 6.0, engine="fixed-step", skip=4.0, conditions=IDEAL).skip
        == 4.0
    )
    assert run_closed_loop(
        model, road, c, 6.0, engine="fixed-step", conditions=IDEAL
    ).skip == pytest.approx(min(defaults.SCORING_SKIP, 0.2 * 6.0))


def test_the_runner_refuses_a_controller_it_cannot_run(model):
    with pytest.raises(ValueError, match="drives actuators"):
        run_closed_loop(
            model, CosineBump(), Passive(TruckModel(actuators=("13",))), 1.0, conditions=IDEAL
        )
    with pytest.raises(ValueError, match="whole multiple"):
        run_closed_loop(
            model, CosineBump(), Passive(model, 0.01), 1.0, dt_out=0.003, conditions=IDEAL
        )


@pytest.mark.parametrize(
    "bad",
    [
        lambda n: np.full(n, INF),
        lambda n: np.full(n, -INF),
        lambda n: np.r_[NAN, np.zeros(n - 1)],
        lambda n: np.zeros(n + 1),
        lambda n: np.zeros(n - 1),
        lambda n: None,
        lambda n: "ab",
    ],
    ids=[
        "plus-inf",
        "minus-inf",
        "nan",
        "too-many-forces",
        "too-few-forces",
        "returns-none",
        "returns-text",
    ],
)
def test_closed_loop_refuses_bad_controller_output(bad):
    controller = _Scripted(truck(), "broken-ctrl", bad)
    run = lambda: run_closed_loop(truck(), flat_road(), controller, 0.2, conditions=IDEAL)
    assert_refuses(run, ValueError, ("broken-ctrl", "t = 0.05"))
    if bad(2) is None or isinstance(bad(2), str):  # said as it is, not as one NaN force
        assert_refuses(run, ValueError, f"returned {bad(2)!r}")


def test_a_controller_reading_a_signal_twice_is_named():
    controller = _Scripted(truck(), "twice", lambda n: np.zeros(n))
    controller.measurements = ("x13", "x13")
    run = lambda: run_closed_loop(truck(), flat_road(), controller, 0.2, conditions=IDEAL)
    assert_refuses(run, ValueError, ("controller 'twice'", "x13", "more than once"))


def test_closed_loop_refuses_an_actuation_of_the_wrong_type():
    # the run's actuation is a field of its Conditions now, refused as they are made
    with pytest.raises(TypeError, match="actuation"):
        _loop(run={"sensors": SensorSet(), "actuation": Actuator()})()


@pytest.mark.parametrize("kwargs, error, fragments", CLOSED_LOOP_CASES)
def test_closed_loop_refuses_bad_settings(kwargs, error, fragments):
    args = {"model": truck(), "road": flat_road(), "controller": _passive(), "t_end": 0.1, **kwargs}
    args["controller"] = args["controller"]()
    assert_refuses(lambda: run_closed_loop(**args), error, fragments)


@pytest.mark.parametrize("kwargs, error, fragments", ENGINE_CASES)
def test_closed_loop_engine_refuses_bad_settings(kwargs, error, fragments):
    args = {"model": truck(), "road": FlatRoad(), "controller": _passive(), "t_end": 0.2}
    args.update(kwargs)
    args["controller"] = args["controller"]()
    assert_refuses(lambda: run_closed_loop(**args), error, fragments, within=FAST_STUDY)


REALISM_CASES = [
    # the closed loop under realism
    pytest.param(
        _loop(design={"sensors": SensorSet(), "actuation": Actuation(latency=0.003)}),
        ValueError,
        ("latency = 0.003", "dt_out"),
        id="loop-latency-off-the-output-grid",
    ),
    pytest.param(
        _loop(design={"sensors": SensorSet()}, run={"sensors": SensorSet(_SMALL)}),
        ValueError,
        ("controller 'lqr'", "x13", "no sensor measures"),
        id="loop-sensor-set-lacks-what-the-controller-reads",
    ),
    pytest.param(
        _loop(design={}, run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'lqr'", "p1", "ideal mode"),
        id="loop-full-state-controller-under-sensors",
    ),
    pytest.param(
        _loop("mpc", run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'mpc'", "preview=PreviewSpec"),
        id="loop-mpc-without-its-preview-sensor",
    ),
    pytest.param(
        _loop("lq-preview", run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'lq-preview'", "preview"),
        id="loop-lq-preview-without-its-preview-sensor",
    ),
    pytest.param(
        # refused by the Conditions now, which take the preview sensor
        _loop("mpc", run={"sensors": SensorSet(), "preview": {"look_ahead": 10.0}}),
        TypeError,
        "PreviewSpec",
        id="loop-preview-a-dict",
    ),
    pytest.param(_loop(seed=-1), ValueError, "seed", id="loop-seed-negative"),
    pytest.param(_loop(seed=True), ValueError, "seed", id="loop-seed-bool"),
    pytest.param(
        # refused by the Conditions now, which take the sensors
        _loop(run={"sensors": _SMALL}),
        TypeError,
        "SensorSet",
        id="loop-sensors-a-list",
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    truck()  # built outside the timing, as is the controller to be run
    call.design()
    assert_refuses(call, error, fragments)


def test_a_run_gives_the_same_numbers_whatever_threads_blas_is_given():
    """A Dask worker's BLAS has one thread, a notebook's every core: a passive run differed
    by 5e-8 in a_w between them before the loop ran on one BLAS thread itself."""
    from threadpoolctl import threadpool_limits

    from scenarios.loop import IDEAL, design_and_run
    from suspension import ISO8608Road, TruckModel

    road = ISO8608Road("C", speed=20.0, length=100.0, seed=0)
    scores = []
    for threads in (1, 4):
        with threadpool_limits(limits=threads, user_api="blas"):
            run = design_and_run("passive", TruckModel(), road, 2.0, IDEAL, engine="fixed-step")
        scores.append(run.scorecard.a_w)
    assert scores[0] == scores[1]


def test_an_implausible_closed_loop_warns_in_python_and_keeps_its_findings():
    """A 1 m bump in the ideal loop (no stops): a Python caller of run_closed_loop is told
    with an ImplausibleResultWarning, as simulate() tells, and the result keeps the
    lines; compare's notes are the same lines; a 5 cm bump says nothing."""
    import warnings

    from scenarios.experiments.compare import warnings_for
    from suspension import ImplausibleResultWarning

    def run(height):
        road = CosineBump(height=height, length=3.0, start=2.0, speed=20.0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = run_closed_loop(truck(), road, Passive(truck()), 1.5, conditions=IDEAL)
        said = [str(w.message) for w in caught if w.category is ImplausibleResultWarning]
        return result, said

    big, said = run(1.0)
    assert said == [f"passive: {line}" for line in big.implausible] and len(said) >= 2
    assert any("beyond the 100 mm limit" in s for s in said)
    assert warnings_for({"passive": big})[: len(said)] == said
    small, quiet = run(0.05)
    assert small.implausible == [] and quiet == []


def test_a_preview_sensor_nobody_reads_is_not_run_and_changes_nothing():
    # the runner leaves out a preview sensor the controller would only discard; a
    # controller that takes the readings (and discards them) gets the same run
    model = TruckModel()
    road = ISO8608Road("C", speed=20.0, seed=3)
    lqg = make_controller("lqg", model, road)
    assert lqg.road_knowledge is None

    class Listening(type(lqg)):
        heard = 0

        def observe_road(self, reading):
            Listening.heard += 1
            super().observe_road(reading)

    listening = make_controller("lqg", model, road)
    listening.__class__ = Listening
    quiet = run_closed_loop(model, road, lqg, 1.0, engine="fixed-step")
    heard = run_closed_loop(model, road, listening, 1.0, engine="fixed-step")
    assert Listening.heard == 50  # every sample of the 50 Hz loop
    # (the quiet one runs compiled, the listening one sampled from Python: round-off apart)
    np.testing.assert_allclose(quiet.result.p, heard.result.p, rtol=1e-9, atol=1e-14)
    forces = heard.result.actuator_forces
    np.testing.assert_allclose(quiet.result.actuator_forces, forces, rtol=1e-9, atol=1e-9)
    assert quiet.scorecard.a_w == pytest.approx(heard.scorecard.a_w, rel=1e-9)


@pytest.mark.parametrize("engine", ["fixed-step", "adaptive"])
def test_a_controller_that_raises_fails_the_run_as_a_simulation_error_that_says_when(engine):
    from scenarios.loop.runner import ControllerFailed
    from suspension.simulation.sundials import SimulationError

    def bug(n_a):
        raise ZeroDivisionError("the user's bug")

    with pytest.raises(ControllerFailed) as info:
        controller = _Scripted(truck(), "buggy", bug)
        run_closed_loop(truck(), flat_road(), controller, 0.2, conditions=IDEAL, engine=engine)
    failure = info.value
    assert isinstance(failure, SimulationError) and failure.controller == "buggy"
    assert failure.t_fail == pytest.approx(0.05) and failure.formulation == "closed loop"
    assert failure.reason == "ZeroDivisionError: the user's bug"
    assert str(failure) == (
        "controller 'buggy' raised at t = 0.05 s: ZeroDivisionError: the user's bug"
    )
