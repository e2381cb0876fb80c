"""The fixed-step closed-loop engine (suspension/simulation/fixed_step.py) against the
adaptive reference.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from controllers import make_controller
from scenarios import run_closed_loop
from suspension import FlatRoad, ISO8608Road, Simulator, TruckModel
from suspension.hardware.conditions import IDEAL
from suspension.simulation.fixed_step import FixedStepEngine


@pytest.fixture(scope="module")
def iso_c():
    return ISO8608Road("C", speed=20.0, length=200.0, seed=3)


@functools.cache
def _model() -> TruckModel:
    return TruckModel()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["passive", "lqr", "hinf"])
def test_fixed_step_engine_scores_within_1_percent_of_tight_sundials(model, iso_c, name):
    c = make_controller(name, model, iso_c, conditions=IDEAL)
    ref = run_closed_loop(
        model, iso_c, c, 6.0, formulation="state-space", rtol=1e-8, atol=1e-10, conditions=IDEAL
    ).scorecard
    fast = run_closed_loop(model, iso_c, c, 6.0, engine="fixed-step", conditions=IDEAL).scorecard
    for key in (
        "a_w",
        "tyre_load_rms_rear",
        "tyre_load_rms_front",
        "travel_peak_rear",
        "travel_peak_front",
        "actuator_rms",
    ):
        want, got = getattr(ref, key), getattr(fast, key)
        assert got == pytest.approx(want, rel=1e-2, abs=1e-9), key


@pytest.mark.parametrize("name", ["skyhook", "lqr", "lqg", "hinf"])
def test_compiled_linear_loop_is_the_sampled_controller(model, iso_c, name):
    # two routes: the controller's update() sampled from Python, and its linear form
    # run inside the compiled sample function
    c = make_controller(name, model, iso_c, conditions=IDEAL)
    compiled = run_closed_loop(model, iso_c, c, 3.0, engine="fixed-step", conditions=IDEAL)
    c.linear_form = lambda: None  # force the Python route
    sampled = run_closed_loop(model, iso_c, c, 3.0, engine="fixed-step", conditions=IDEAL)
    a1, a0 = compiled.result.actuator_forces, sampled.result.actuator_forces
    assert np.max(np.abs(a0)) > 100.0  # the controller does act
    assert np.max(np.abs(a1 - a0)) < 1e-6 * np.max(np.abs(a0))
    assert compiled.saturated_fraction == sampled.saturated_fraction


def test_fixed_step_engine_needs_the_state_space_form(model, iso_c):
    with pytest.raises(ValueError, match="state-space"):
        run_closed_loop(
            model,
            iso_c,
            make_controller("passive", model, conditions=IDEAL),
            1.0,
            engine="fixed-step",
            formulation="ggl",
            conditions=IDEAL,
        )
    with pytest.raises(ValueError, match="engine must be one of"):
        run_closed_loop(
            model,
            iso_c,
            make_controller("passive", model, conditions=IDEAL),
            1.0,
            engine="euler",
            conditions=IDEAL,
        )


def test_fixed_step_engine_keeps_the_truck_at_rest_on_a_flat_road(model):
    # the equilibrium is a fixed point of the fixed-step map too
    run = run_closed_loop(
        model,
        FlatRoad(20.0),
        make_controller("lqg", model, conditions=IDEAL),
        2.0,
        engine="fixed-step",
        conditions=IDEAL,
    )
    assert np.max(np.abs(run.result.p)) < 1e-12
    assert np.max(np.abs(run.result.actuator_forces)) < 1e-6


@pytest.mark.slow
def test_fixed_step_engine_keeps_its_step_small_on_a_coarse_output_grid(model, iso_c):
    # at 10 ms output the engine takes 5 RK4 steps per interval: the plant stays accurate
    c = make_controller("hinf", model, iso_c, conditions=IDEAL)
    adaptive = run_closed_loop(
        model,
        iso_c,
        c,
        4.0,
        formulation="state-space",
        rtol=1e-9,
        atol=1e-11,
        dt_out=0.01,
        conditions=IDEAL,
    ).result
    fast = run_closed_loop(
        model, iso_c, c, 4.0, engine="fixed-step", dt_out=0.01, conditions=IDEAL
    ).result
    assert fast.stats.steps == 5 * (fast.t.size - 1)
    # 2 ms steps: ~1.6e-7 m here; one 10 ms step per interval would be ~1e-6 m
    assert np.max(np.abs(fast.p[:, 8] - adaptive.p[:, 8])) < 5e-7


@pytest.mark.parametrize("substeps", [0, -1, 1.5], ids=["0", "-1", "1.5"])
def test_fixed_step_engine_refuses_bad_substeps(substeps):
    plant = Simulator(_model(), FlatRoad(), "state-space", engine="fixed-step").plant
    with pytest.raises(ValueError, match="substeps"):
        FixedStepEngine(plant, substeps=substeps)


@pytest.mark.slow
def test_a_fast_actuator_makes_the_engine_take_steps_its_lag_can_follow(model, iso_c):
    # 300 Hz: τ = 0.53 ms, |λ h| = 3.8 at the 2 ms step, beyond RK4's stability (2.78)
    from suspension.hardware.actuator import Actuation, Actuator
    from suspension.hardware.conditions import REALISTIC

    conditions = REALISTIC.replace(
        actuation=Actuation(Actuator(300.0, None), REALISTIC.actuation.latency)
    )
    runs = {}
    for engine in ("fixed-step", "adaptive"):
        c = make_controller("skyhook", model, iso_c, conditions=conditions)
        options = {"engine": "fixed-step"} if engine == "fixed-step" else {"rtol": 1e-8}
        runs[engine] = run_closed_loop(
            model, iso_c, c, 3.0, formulation="state-space", conditions=conditions, **options
        )
    fast, ref = runs["fixed-step"], runs["adaptive"]
    assert fast.result.stats.steps >= 4 * (fast.result.t.size - 1)  # h ≤ τ: 4 steps per 2 ms
    assert fast.scorecard.a_w == pytest.approx(ref.scorecard.a_w, rel=1e-3)
    assert fast.scorecard.actuator_rms == pytest.approx(ref.scorecard.actuator_rms, rel=1e-3)


def test_an_actuator_faster_than_the_bound_is_refused_and_too_few_steps_are_named():
    from suspension.hardware.actuator import MAX_BANDWIDTH, Actuator

    with pytest.raises(ValueError, match="bandwidth_hz must be at most"):
        Actuator(2 * MAX_BANDWIDTH, None)
    plant = Simulator(_model(), FlatRoad(), "state-space", engine="fixed-step").plant
    engine = FixedStepEngine(plant, substeps=1)  # one 2 ms step per interval
    with pytest.raises(ValueError, match="substeps = 1 gives a 2 ms step, too long"):
        engine._use_output_interval(0.002, Actuator(300.0, None))
    assert FixedStepEngine(plant)._use_output_interval(0.002, Actuator(300.0, None)) <= 0.53e-3
