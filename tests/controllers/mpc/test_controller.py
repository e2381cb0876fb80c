"""The MPC controller (controllers/mpc/controller.py): constraints and comfort in closed
loop, its fallback, the converged optimum, and its deadline.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from controllers import MPC, ExactRoad, MPCSettings, make_controller
from controllers.mpc import OptimalControlProblem
from scenarios.experiments.road_names import make_road
from scenarios.loop import REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel
from suspension.hardware.conditions import IDEAL
from suspension.roads import CosineBump, PaperRoad

BUMP = CosineBump(height=0.08, length=3.0, start=5.0, speed=20.0)


NO_DEADLINE = MPCSettings(time_budget=None)


@pytest.fixture(scope="module")
def bump_runs(model):
    runs = {}
    for preview in (True, False):
        # no deadline: on a loaded machine a late update would add fallback events
        c = MPC(model, ExactRoad(BUMP, model.wheelbase), NO_DEADLINE, preview=preview)
        runs[preview] = (
            c,
            run_closed_loop(
                model, BUMP, c, 2.5, formulation="state-space", skip=0.0, conditions=IDEAL
            ),
        )
    return runs


@pytest.fixture(scope="module")
def problem(model):
    return MPC(model, ExactRoad(BUMP, model.wheelbase)).problem


def _ipopt_solution(problem: OptimalControlProblem, x0: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The MPC's NLP transcribed independently with casadi.Opti, solved by IPOPT."""
    dm, st = problem.dims, problem.settings
    opti = ca.Opti()
    X, U, K = (
        opti.variable(dm.nxt, dm.N + 1),
        opti.variable(dm.nu, dm.N),
        opti.variable(dm.nK, dm.N),
    )
    amax = st.force_limit / st.weights.force_scale
    cost = ca.bilin(ca.DM(problem.terminal_cost), X[:, dm.N], X[:, dm.N])
    for k in range(dm.N):
        col, xn, res, con, sc = problem.stage(
            X[:, k], U[:, k], K[:, k], R[:, k * (dm.d + 1) : (k + 1) * (dm.d + 1)]
        )
        opti.subject_to(
            [
                col == 0,
                X[:, k + 1] == xn,
                con[:4] <= 1,  # travel up and down
                opti.bounded(-1, con[4 : 4 + dm.na], 1),  # force rate
                con[4 + dm.na :] <= 1,  # tyre unloading
                opti.bounded(-amax, U[: dm.na, k], amax),
                U[dm.na :, k] >= 0,
            ]
        )
        cost += ca.sumsqr(res) + sc
    opti.subject_to(X[:, 0] == x0)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    return np.array(opti.solve().value(U[: dm.na, :])).reshape(dm.na, dm.N)


EARLY_BUMP = CosineBump(height=0.08, length=3.0, start=0.3, speed=20.0)


@pytest.mark.slow
def test_constraints_hold_in_closed_loop(bump_runs):
    c, run = bump_runs[True]
    st = c.settings
    a = run.result.actuator_forces
    assert np.max(np.abs(a)) <= st.force_limit + 1e-6
    # the bump makes the force limit bind
    assert np.max(np.abs(a)) > 0.99 * st.force_limit
    # force changes between samples within the rate limit (forces are held per sample)
    held = a[:: int(round(c.sample_time / (run.result.t[1] - run.result.t[0])))]
    assert np.max(np.abs(np.diff(held, axis=0))) <= st.rate_limit * c.sample_time * (1 + 1e-6)
    assert run.scorecard.travel_peak_rear <= st.travel_limit
    assert run.scorecard.travel_peak_front <= st.travel_limit
    assert not run.events  # every solve succeeded


@pytest.mark.slow
def test_preview_improves_comfort_on_a_bump(bump_runs):
    with_preview = bump_runs[True][1].scorecard.a_w
    without = bump_runs[False][1].scorecard.a_w
    assert with_preview < 0.8 * without


@pytest.mark.slow
def test_solve_times_are_reported(bump_runs):
    c, run = bump_runs[True]
    timing = c.timing()
    assert timing["solves"] == len(c.solve_times) > 100
    assert timing["fallbacks"] == 0
    assert 0 < timing["median"] <= timing["p95"] <= timing["max"]
    assert run.solve_times["median"] == timing["median"]


def test_fallback_engages_on_an_injected_failure_and_the_run_completes(model):
    c = MPC(model, ExactRoad(BUMP, model.wheelbase), NO_DEADLINE)
    real = c.sqp.solve
    calls = [0]

    def failing(it, R):
        calls[0] += 1
        if 10 < calls[0] <= 45:  # samples 10..44 fail: 0.7 s, longer than the 0.5 s plan
            raise RuntimeError("injected failure")
        return real(it, R)

    c.sqp.solve = failing
    run = run_closed_loop(
        model, BUMP, c, 1.5, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    actions = [e.action for e in run.events]
    assert run.result.t[-1] == pytest.approx(1.5)
    assert actions[0] == "shifted plan" and "LQR fallback" in actions
    assert actions.count("shifted plan") == c.settings.horizon - 1  # the plan, then the LQR
    assert all(e.reason == "injected failure" for e in run.events)
    assert len(run.events) == 35  # 0.7 s at 50 Hz, and only those
    assert c.timing()["fallbacks"] == 35
    assert np.all(np.isfinite(run.result.actuator_forces))


@pytest.mark.slow
def test_rti_and_converged_modes_agree_on_a_smooth_road(model):
    road = PaperRoad()
    runs = {
        mode: run_closed_loop(
            model,
            road,
            MPC(model, ExactRoad(road, model.wheelbase), MPCSettings(mode=mode, time_budget=None)),
            3.0,
            formulation="state-space",
            skip=0.0,
            conditions=IDEAL,
        )
        for mode in ("rti", "converged")
    }
    a_rti, a_conv = (runs[k].result.actuator_forces for k in ("rti", "converged"))
    scale = np.sqrt(np.mean(a_conv**2))
    assert scale > 100.0  # the controller works
    assert np.sqrt(np.mean((a_rti - a_conv) ** 2)) < 0.05 * scale
    assert runs["rti"].scorecard.a_w == pytest.approx(runs["converged"].scorecard.a_w, rel=0.03)


@pytest.mark.slow
def test_converged_sqp_finds_the_optimum_of_the_stage_problem(model):
    # the whole chain (scaling, elimination, structured QP) against IPOPT on the same NLP,
    # with the bump in the horizon and the force limit active
    c = MPC(
        model,
        ExactRoad(BUMP, model.wheelbase),
        MPCSettings(mode="converged", max_iter=50, tol=1e-10, time_budget=None),
    )
    t, y = 0.2, np.zeros(len(c.measurements))  # at rest, the bump 0.05 s ahead
    a0 = c.update(t, y)
    assert not c.events and c.iterations[-1] < 50
    dm = c.problem.dims
    plan = c.iterate.forces(dm).T
    x0 = c.problem.stage_state(y[: 2 * dm.nq], np.zeros(dm.nw), np.zeros(dm.na))
    reference = _ipopt_solution(
        c.problem, x0, c.problem.road_parameters(ExactRoad(BUMP, model.wheelbase), t)
    )
    amax = c.settings.force_limit / c.settings.weights.force_scale
    assert np.max(np.abs(reference)) > 0.99 * amax  # the limit binds
    assert np.allclose(plan, reference, atol=1e-5 * amax)
    assert np.allclose(
        a0, reference[:, 0] * c.settings.weights.force_scale, atol=1e-5 * c.settings.force_limit
    )


def test_default_deadline_is_the_sample_time_less_the_margin(model):
    # enforced by default; None counts misses against the same deadline without enforcing
    c = MPC(model, ExactRoad(EARLY_BUMP, model.wheelbase))
    assert c.deadline == pytest.approx(0.8 * c.sample_time) == c.nominal_deadline
    off = MPC(model, None, MPCSettings(time_budget=None))
    assert off.deadline is None and off.nominal_deadline == pytest.approx(0.8 * off.sample_time)


@pytest.mark.slow
def test_realistic_mpc_enforces_the_deadline_and_ideal_only_counts(model):
    # ideal mode assumes an ideal computer: its scores must not depend on the load
    realistic = make_controller("mpc", model, EARLY_BUMP, conditions=REALISTIC)
    ideal = make_controller("mpc", model, EARLY_BUMP, conditions=IDEAL)
    assert realistic.deadline == pytest.approx(0.8 * realistic.sample_time)
    assert ideal.deadline is None and ideal.nominal_deadline == realistic.deadline


def test_misses_are_counted_without_enforcing(model, monkeypatch):
    settings = MPCSettings(time_budget=None, deadline_clock="wall-clock")
    c = MPC(model, ExactRoad(EARLY_BUMP, model.wheelbase), settings)
    _slowed_from_the_sixth_solve(c, 2, c.nominal_deadline * 1.5, monkeypatch)
    run_closed_loop(
        model, EARLY_BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    assert c.timing()["deadline_misses"] == 2 and not c.events


class _Clock:
    """The MPC's clock in a test: 1 ms from one reading to the next, plus injected delays.

    With it the measured time of an update depends on nothing but the test, so a
    wall-clock deadline trips exactly where a delay was injected.
    """

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 1e-3
        return self.now


def _slowed_from_the_sixth_solve(c: MPC, solves: int, seconds: float, monkeypatch) -> None:
    """Make ``solves`` solves of ``c``, from the sixth on, take ``seconds`` longer on its clock."""
    import controllers.mpc.controller as mpc_module

    clock, real, calls = _Clock(), c.sqp.solve, [0]
    monkeypatch.setattr(mpc_module, "time", clock)

    def slow(it, R):
        calls[0] += 1
        if 5 < calls[0] <= 5 + solves:
            clock.now += seconds
        return real(it, R)

    c.sqp.solve = slow


def test_an_injected_slow_solve_trips_the_deadline_and_the_fallback(model, monkeypatch):
    # the default 16 ms enforced, decided by the measured time as on the truck's computer
    c = MPC(model, ExactRoad(EARLY_BUMP, model.wheelbase), MPCSettings(deadline_clock="wall-clock"))
    _slowed_from_the_sixth_solve(c, 3, 0.03, monkeypatch)
    run_closed_loop(
        model, EARLY_BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    timing = c.timing()
    assert timing["deadline_misses"] == 3 == timing["fallbacks"] == timing["wall_clock_misses"]
    assert [e.action for e in c.events] == ["shifted plan"] * 3
    assert all(e.reason.startswith("deadline: update took") for e in c.events)
    assert timing["max"] > 0.03 and timing["p99"] <= timing["max"]
    assert set(timing) >= {"median", "p95", "p99", "max", "solves", "fallbacks"}


def test_the_modelled_deadline_does_not_depend_on_the_machines_load(model, monkeypatch):
    # the default clock: the modelled computation decides, the measured time is reported
    runs = []
    for delay in (0.0, 0.03):
        c = MPC(model, ExactRoad(EARLY_BUMP, model.wheelbase))
        _slowed_from_the_sixth_solve(c, 3, delay, monkeypatch)
        run = run_closed_loop(
            model, EARLY_BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL
        )
        runs.append((run, c.timing()))
    (calm, calm_timing), (busy, busy_timing) = runs
    assert busy_timing["deadline_misses"] == 0 == busy_timing["fallbacks"]
    assert busy_timing["wall_clock_misses"] == 3 and calm_timing["wall_clock_misses"] == 0
    np.testing.assert_array_equal(busy.result.actuator_forces, calm.result.actuator_forces)


def test_a_modelled_update_past_its_budget_is_late(model):
    # 1 ms + 2 SQP steps x 9 ms = 19 ms > 16 ms: every converged update is late, by the model
    settings = MPCSettings(mode="converged", max_iter=2, tol=1e-12, sqp_step_cost=9e-3)
    c = MPC(model, ExactRoad(EARLY_BUMP, model.wheelbase), settings)
    run_closed_loop(
        model, EARLY_BUMP, c, 0.2, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    timing = c.timing()
    assert timing["deadline_misses"] == timing["solves"] == timing["fallbacks"] > 0
    assert all(e.reason.startswith("deadline: update modelled at 19.0 ms") for e in c.events)


def test_a_budget_beyond_the_sample_time_is_refused(model):
    with pytest.raises(ValueError, match=r"time_budget must be at most the sample time"):
        MPC(model, None, MPCSettings(time_budget=0.05))  # 20 ms samples


@pytest.mark.slow
def test_realistic_mpc_is_stable_and_reports_what_it_knew():
    model = TruckModel()
    road = make_road("iso:D", speed=20.0, seed=2, length=200)
    mpc = make_controller("mpc", model, road, conditions=REALISTIC)
    run = run_closed_loop(model, road, mpc, 4.0, engine="fixed-step", conditions=REALISTIC)
    c = run.conditions
    assert c["mode"] == "realistic" and c["estimator"] == "ekf"
    assert c["preview_m"] == 15.0 and c["latency_s"] == 0.01 and c["actuator_bandwidth_hz"] == 10.0
    assert run.scorecard.travel_peak_rear < 0.1 and run.scorecard.travel_peak_front < 0.1
    assert run.estimation_error_rms["v3"] < 0.05
    passive = run_closed_loop(
        model,
        road,
        make_controller("passive", model, road, conditions=REALISTIC),
        4.0,
        engine="fixed-step",
        conditions=REALISTIC,
    )
    assert run.scorecard.a_w < 0.7 * passive.scorecard.a_w


@pytest.mark.slow
def test_a_realistic_mpc_run_is_the_same_with_the_cores_busy():
    import subprocess
    import sys

    model, road = TruckModel(), make_road("iso:C", speed=20.0, seed=3, length=200)

    def run():
        mpc = make_controller("mpc", model, road, conditions=REALISTIC)
        return run_closed_loop(model, road, mpc, 2.0, engine="fixed-step", seed=1)

    calm = run()
    # CPU-bound neighbours on every core (and one more), for the length of the second run
    spin = [
        sys.executable,
        "-c",
        "import time\nend = time.time() + 120\nwhile time.time() < end: pass",
    ]
    neighbours = [subprocess.Popen(spin) for _ in range(3)]
    try:
        busy = run()
    finally:
        for p in neighbours:
            p.kill()
            p.wait()
    np.testing.assert_array_equal(busy.result.actuator_forces, calm.result.actuator_forces)
    assert busy.scorecard.a_w == calm.scorecard.a_w
    assert busy.solve_times["deadline_misses"] == calm.solve_times["deadline_misses"] == 0


def _realistic_mpc_run(model, road, t_end, monkeypatch=None, margin="default"):
    import functools

    import controllers.builtin_designs as builtin

    if margin != "default":
        monkeypatch.setattr(
            builtin, "MPCSettings", functools.partial(MPCSettings, tyre_contact_margin=margin)
        )
    c = make_controller("mpc", model, road)
    return run_closed_loop(model, road, c, t_end, conditions=c.conditions, engine="fixed-step")


@pytest.mark.slow
def test_the_tyre_bound_keeps_wheels_on_a_rough_road_and_leaves_a_smooth_one(model, monkeypatch):
    from suspension import ISO8608Road

    smooth, rough = (ISO8608Road(c, speed=20.0, seed=0) for c in "CE")
    bounded = _realistic_mpc_run(model, smooth, 3.0)
    free = _realistic_mpc_run(model, smooth, 3.0, monkeypatch, margin=None)
    # ISO C: the tyres stay far from lifting off, the bound is inactive
    a, b = bounded.result.actuator_forces, free.result.actuator_forces
    assert np.max(np.abs(b)) > 1e3
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-5 * np.max(np.abs(b)))
    # ISO E: without it a wheel is off the road 17 % of the time, with it 11 %
    monkeypatch.undo()
    bounded = _realistic_mpc_run(model, rough, 6.0)
    free = _realistic_mpc_run(model, rough, 6.0, monkeypatch, margin=None)
    assert free.scorecard.lift_off_fraction > 0.1
    assert bounded.scorecard.lift_off_fraction < 0.75 * free.scorecard.lift_off_fraction
