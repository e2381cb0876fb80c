"""The MPC's optimal control problem (controllers/mpc/ocp.py): its stage, derivatives and
buffered evaluation, and the linear prediction (the truck's tangent at rest).
"""

import numpy as np
import pytest

from controllers import MPC, ExactRoad, MPCSettings
from controllers.mpc import GaussNewtonSQP, Iterate, OptimalControlProblem
from controllers.mpc.sqp_step import constraint_bounds
from controllers.road_knowledge import RoadKnowledge
from suspension.analysis.linearization import linearize
from suspension.roads import CosineBump
from suspension.simulation.buffered_function import BufferedFunction

BUMP = CosineBump(height=0.08, length=3.0, start=5.0, speed=20.0)


@pytest.fixture(scope="module")
def problem(model):
    return MPC(model, ExactRoad(BUMP, model.wheelbase)).problem


def _central_difference(fn, x: np.ndarray, step: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = step
        cols.append((fn(x + e) - fn(x - e)) / (2 * step))
    return np.column_stack(cols)


H = 0.02  # the MPC's sample time


@pytest.fixture(scope="module")
def problems(model):
    out = {}
    for prediction in ("nonlinear", "linear"):
        st = MPCSettings(prediction=prediction, mode="converged")
        p = OptimalControlProblem(model, st, H)
        out[prediction] = (p, GaussNewtonSQP(p))
    return out


def _xdot(problem, x, a, r):
    return np.asarray(problem.dynamics(x, a, r)).ravel()


def _first_plan(problem, sqp, road, model):
    it = Iterate.zeros(problem.dims)
    sqp.solve(it, problem.road_parameters(ExactRoad(road, model.wheelbase), 0.0))
    return it.forces(problem.dims) * problem.settings.weights.force_scale


class _Fixed(RoadKnowledge):
    def __init__(self, rows):
        self.rows = rows

    def wheel_inputs(self, times):
        return np.tile([0.01, 0.02, 0.3, 0.4], (self.rows or len(times), 1))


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


def test_prediction_is_validated_and_defaults_to_nonlinear():
    assert MPCSettings().prediction == "nonlinear"
    assert MPCSettings(prediction="linear").prediction == "linear"
    for bad in ("quadratic", "Linear", None, 1):
        with pytest.raises(ValueError, match="prediction must be one of 'nonlinear', 'linear'"):
            MPCSettings(prediction=bad)
    with pytest.raises(ValueError, match="prediction"):
        MPCSettings().replace(prediction="lin")


def test_linear_prediction_is_the_tangent_of_the_nonlinear_one(problems):
    lin, nl = problems["linear"][0], problems["nonlinear"][0]
    dm = lin.dims
    rng = np.random.default_rng(3)
    x, a, r = rng.standard_normal(dm.nx), rng.standard_normal(dm.na), rng.standard_normal(4)
    gap = {}
    for eps in (1e-2, 1e-3, 1e-4):
        fl, fn = _xdot(lin, eps * x, eps * a, eps * r), _xdot(nl, eps * x, eps * a, eps * r)
        gap[eps] = np.linalg.norm(fl - fn) / np.linalg.norm(fn)
    # the gap is second order: its share of ẋ falls with the perturbation
    assert gap[1e-4] < 1e-3
    assert 5 < gap[1e-3] / gap[1e-4] < 20
    # a perturbation of centimetres shows the truck's nonlinearity
    assert gap[1e-2] > 1e-2
    # and the linear model is linear
    f1, f2 = _xdot(lin, x, a, r), _xdot(lin, 2 * x, 2 * a, 2 * r)
    assert np.allclose(f2, 2 * f1, rtol=1e-12, atol=1e-9)


def test_linear_prediction_matches_the_independent_linearisation(model, problems):
    lin = problems["linear"][0]
    dm = lin.dims
    sys = linearize(model, outputs=("p1",))
    n, fs = 2 * dm.nq, lin.settings.weights.force_scale
    A = np.column_stack([_xdot(lin, e, np.zeros(dm.na), np.zeros(4))[:n] for e in np.eye(dm.nx)])
    B = np.column_stack([_xdot(lin, np.zeros(dm.nx), e, np.zeros(4))[:n] for e in np.eye(dm.na)])
    E = np.column_stack([_xdot(lin, np.zeros(dm.nx), np.zeros(dm.na), e)[:n] for e in np.eye(4)])
    assert np.allclose(A[:, :n], sys.A, rtol=1e-9, atol=1e-9 * np.abs(sys.A).max())
    assert np.allclose(A[:, n:], 0.0)  # the W_k filter does not act on the truck
    assert np.allclose(B / fs, np.asarray(sys.B)[:, : dm.na], rtol=1e-9, atol=1e-15)
    assert np.allclose(E, np.asarray(sys.B)[:, dm.na :], rtol=1e-9, atol=1e-9)


def test_linear_and_nonlinear_plans_agree_on_a_small_bump_only(model, problems):
    gap = {}
    for height in (0.001, 0.1):
        bump = CosineBump(height=height, length=3.0, start=3.0, speed=20.0)
        plans = {k: _first_plan(p, s, bump, model) for k, (p, s) in problems.items()}
        ref = plans["nonlinear"]
        gap[height] = np.linalg.norm(plans["linear"] - ref) / np.linalg.norm(ref)
        assert np.abs(ref).max() > 100 * height  # the bump is acted on (N per m)
    assert gap[0.001] < 0.01
    assert gap[0.1] > 0.1


def test_the_linear_ocp_keeps_cost_constraints_and_terminal_cost(problems):
    lin, nl = problems["linear"][0], problems["nonlinear"][0]
    assert lin.dims == nl.dims
    assert np.array_equal(lin.terminal_cost, nl.terminal_cost)
    dm = lin.dims
    rng = np.random.default_rng(0)
    xt, u = 1e-6 * rng.standard_normal(dm.nxt), 1e-6 * rng.standard_normal(dm.nu)
    K, r = np.tile(np.r_[xt[: dm.nx]], dm.d), np.zeros((4, dm.d + 1))
    out_l, out_n = lin.stage(xt, u, K, r), nl.stage(xt, u, K, r)
    for name, a, b in zip(("residual", "lincon"), out_l[2:4], out_n[2:4]):
        a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
        assert np.allclose(a, b, rtol=1e-6, atol=1e-9 * np.abs(b).max()), name


def test_road_parameters_come_from_the_road_knowledge(problems, model):
    p = problems["linear"][0]
    dm = p.dims
    R = p.road_parameters(_Fixed(0), 0.5)
    assert R.shape == (4, dm.N * (dm.d + 1))
    assert np.allclose(R, np.array([[0.01], [0.02], [0.3], [0.4]]))
    held = p.road_parameters(_Fixed(0), 0.5, preview=False)
    assert np.allclose(held[:2], [[0.01], [0.02]]) and np.all(held[2:] == 0)
    assert np.all(p.road_parameters(None, 0.5, preview=False) == 0)
    bump = CosineBump(height=0.05, length=3.0, start=0.0, speed=20.0)
    exact = ExactRoad(bump, model.wheelbase)
    times = (0.1 + H * (np.arange(dm.N)[:, None] + p.tau[None, :])).ravel()
    assert np.allclose(p.road_parameters(exact, 0.1), bump.wheel_inputs(times, model.wheelbase).T)


def test_road_parameters_refuse_bad_road_knowledge(problems):
    p = problems["linear"][0]
    with pytest.raises(ValueError, match="preview needs road_knowledge"):
        p.road_parameters(None, 0.0)
    bump = CosineBump()
    with pytest.raises(TypeError, match="road_knowledge must be a RoadKnowledge or None"):
        p.road_parameters(bump, 0.0)
    with pytest.raises(RuntimeError, match="road knowledge gave road inputs of shape"):
        p.road_parameters(_Fixed(3), 0.0)


class _Raised(RoadKnowledge):
    """A road raised by ``height`` everywhere (a preview sensor's offset), flat."""

    def __init__(self, height):
        self.height = height

    def wheel_inputs(self, times):
        return np.tile([self.height, self.height, 0.0, 0.0], (len(times), 1))


@pytest.mark.parametrize("prediction", ["nonlinear", "linear"])
def test_a_truck_at_rest_on_a_raised_road_asks_for_no_force(problems, prediction):
    """The terminal cost prices the last state against the truck at rest on the last road
    heights: raised with the road, the plan is no force (against the rest at zero height,
    the LQR's, it pushed the body toward it: the linear MPC into its end stops on ISO C at
    10 m/s with a body-mounted preview sensor)."""
    p, sqp = problems[prediction]
    dm, c = p.dims, 0.03
    R = p.road_parameters(_Raised(c), 0.0)
    rest = p.terminal_state(R)
    q = rest[: dm.nq]
    assert q[:2] == pytest.approx([c, c], rel=1e-6)  # both axles 30 mm up
    assert np.abs(rest[dm.nq : 2 * dm.nq]).max() == 0.0  # at rest
    it = Iterate.zeros(dm)
    stage = np.r_[rest, np.zeros(dm.nu)]
    it.W = np.r_[np.tile(stage, dm.N), rest]
    it.K = np.tile(np.tile(rest[: dm.nx], dm.d), (dm.N, 1))
    sqp.solve(it, R)
    forces = it.forces(dm) * p.settings.weights.force_scale
    assert np.abs(forces).max() < 20.0, forces  # newtons, for a 30 mm raise


@pytest.mark.parametrize("margin", [0.1, 0.0, None])
def test_the_tyre_bound_rows_are_the_unloading_beyond_the_axles_slack(model, margin):
    from suspension.truck.signals import signal_function

    st = MPCSettings(tyre_contact_margin=margin)
    p = OptimalControlProblem(model, st, H)
    dm = p.dims
    assert dm.ng == 4 + dm.na + (0 if margin is None else 2)
    rng = np.random.default_rng(4)
    xt = np.r_[1e-2 * rng.normal(size=2 * dm.nq), np.zeros(dm.nxt - 2 * dm.nq)]
    u = np.r_[0.3, -0.2, 0.05, 0.02]  # forces / force_scale, then the axles' slacks
    r = 0.01 * rng.normal(size=(4, dm.d + 1))
    lincon = np.asarray(p.stage(xt, u, np.zeros(dm.nK), r)[3]).ravel()
    assert lincon.size == dm.ng
    if margin is None:
        return
    # independently: the dynamic tyre loads of the same state, forces and road
    q, qd = xt[: dm.nq], xt[dm.nq : 2 * dm.nq]
    pos, vel = model.full_coordinates(q, qd)
    y = signal_function(model, ("tyre_force_rear", "tyre_force_front"))
    dF = np.asarray(y(pos, vel, r[:, 0], u[:2] * st.weights.force_scale)).ravel()
    static = -np.array([model.equilibrium.rest_forces[e] for e in ("10", "20")])
    want = (-dF / static) / (1 - margin) - u[2:]
    np.testing.assert_allclose(lincon[4 + dm.na :], want, rtol=1e-12, atol=1e-12)
    lba, uba = (b[dm.nxt : dm.nxt + dm.ng] for b in constraint_bounds(dm))
    assert np.all(uba[4 + dm.na :] == 1.0) and np.all(np.isneginf(lba[4 + dm.na :]))
