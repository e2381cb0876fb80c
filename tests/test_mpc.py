import casadi as ca
import numpy as np
import pytest

from controllers import MPC, ExactRoad, MPCSettings, RideWeights
from controllers.mpc import MPC_WEIGHTS, OptimalControlProblem
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.conditions import IDEAL
from suspension.roads import CosineBump, PaperRoad
from suspension.simulation.buffered_function import BufferedFunction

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


def test_preview_improves_comfort_on_a_bump(bump_runs):
    with_preview = bump_runs[True][1].scorecard.a_w
    without = bump_runs[False][1].scorecard.a_w
    assert with_preview < 0.8 * without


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


def test_buffered_evaluation_follows_its_inputs(problem):
    dm = problem.dims
    rng = np.random.default_rng(0)
    for _ in range(2):
        args = (
            rng.normal(size=(dm.nxt, dm.N)) * 1e-3,
            rng.normal(size=(dm.nu, dm.N)) * 1e-2,
            rng.normal(size=(dm.nK, dm.N)) * 1e-3,
            rng.normal(size=(4, dm.N * (dm.d + 1))) * 1e-3,
        )
        direct = [np.array(o) for o in problem.stage_map.fn(*args)]
        buffered = problem.stage_map(*args)
        for d, b in zip(direct, buffered):
            assert np.allclose(d, b)
    assert isinstance(problem.stage_map, BufferedFunction)


def _central_difference(fn, x: np.ndarray, step: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = step
        cols.append((fn(x + e) - fn(x - e)) / (2 * step))
    return np.column_stack(cols)


def test_linearisation_matches_finite_differences_of_the_stage(problem):
    # the SQP's derivatives, against the stage problem the other transcriptions use
    dm = problem.dims
    rng = np.random.default_rng(1)
    xt, u = rng.normal(size=dm.nxt) * 1e-2, np.abs(rng.normal(size=dm.nu)) * 0.1
    K, r = rng.normal(size=dm.nK) * 1e-2, rng.normal(size=(4, dm.d + 1)) * 1e-2
    lin = dict(
        zip(
            problem.linearisation.name_out(),
            (np.array(o) for o in problem.linearisation(xt, u, K, r)),
        )
    )

    def stage(z, Kv):
        out = problem.stage(z[: dm.nxt], z[dm.nxt :], Kv, r)
        return [np.array(o).ravel() for o in out]

    z = np.r_[xt, u]
    colloc, x_next, resid, lincon, _ = stage(z, K)
    assert np.array_equal(lin["colloc"].ravel(), colloc)
    assert np.array_equal(lin["x_next"].ravel(), x_next)
    assert np.array_equal(lin["lincon"].ravel(), lincon)
    for i, name in enumerate(("colloc", "x_next")):
        fd_z = _central_difference(lambda zz, i=i: stage(zz, K)[i], z)
        fd_K = _central_difference(lambda kk, i=i: stage(z, kk)[i], K)
        assert np.allclose(lin[f"{name}_z"], fd_z, rtol=1e-5, atol=1e-6)
        assert np.allclose(lin[f"{name}_K"], fd_K, rtol=1e-5, atol=1e-6)
    assert np.allclose(
        lin["lincon_z"], _central_difference(lambda zz: stage(zz, K)[3], z), rtol=1e-6, atol=1e-8
    )
    # Gauss–Newton: JᵀJ of the residual and the gradient of ½|r|² + slack penalty
    J = _central_difference(lambda zz: stage(zz, K)[2], z)
    gradient = J.T @ resid + _central_difference(lambda zz: stage(zz, K)[4], z).ravel()
    assert np.allclose(lin["hessian"], J.T @ J, rtol=1e-5, atol=1e-6 * np.abs(J.T @ J).max())
    assert np.allclose(
        lin["gradient"].ravel(), gradient, rtol=1e-5, atol=1e-6 * np.abs(gradient).max()
    )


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
                con[:4] <= 1,
                opti.bounded(-1, con[4:], 1),
                opti.bounded(-amax, U[: dm.na, k], amax),
                U[dm.na :, k] >= 0,
            ]
        )
        cost += ca.sumsqr(res) + sc
    opti.subject_to(X[:, 0] == x0)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    return np.array(opti.solve().value(U[: dm.na, :])).reshape(dm.na, dm.N)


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


def test_problem_object_matches_the_settings(problem):
    dm, st = problem.dims, problem.settings
    assert (dm.N, dm.d) == (st.horizon, st.degree)
    assert problem.terminal_cost.shape == (dm.nxt, dm.nxt)
    assert np.allclose(problem.terminal_cost, problem.terminal_cost.T)
    assert np.all(problem.terminal_cost[dm.nx :] == 0)  # no cost on the previous force
    assert problem.dynamics.size1_out(0) == dm.nx
    # without preview the present road is held flat over the horizon
    R = problem.road_parameters(ExactRoad(BUMP, problem.model.wheelbase), 0.3, preview=False)
    assert R.shape == (4, dm.N * (dm.d + 1))
    assert np.all(R == R[:, :1]) and np.all(R[2:] == 0)
    assert np.all(problem.road_parameters(None, 0.3, preview=False) == 0)


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda: MPCSettings(horizon=1), "horizon"),
        (lambda: MPCSettings(degree=7), "degree"),
        (lambda: MPCSettings(weights=MPC_WEIGHTS.replace(effort=-1.0)), "effort"),
        (lambda: MPCSettings(weights={"comfort": 1.0}), "weights"),
        (lambda: MPCSettings(weights=RideWeights(wk_shaping=False)), "wk_shaping"),
        (lambda: MPCSettings(force_limit=0.0), "force_limit"),
        (lambda: MPCSettings(travel_limit=float("nan")), "travel_limit"),
        (lambda: MPCSettings(mode="fast"), "mode"),
        (lambda: MPCSettings(qp_solver="cplex"), "qp_solver"),
        (lambda: MPCSettings(max_iter=0), "max_iter"),
        (lambda: MPCSettings(time_budget=-1.0), "time_budget"),
    ],
)
def test_bad_settings_are_refused(make, fragment):
    with pytest.raises(ValueError, match=fragment):
        make()
