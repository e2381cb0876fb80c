"""The linear MPC: the same OCP with the truck's tangent at rest as prediction model."""

import numpy as np
import pytest

from controllers.mpc import GaussNewtonSQP, Iterate, MPCSettings, OptimalControlProblem
from controllers.road_knowledge import ExactRoad, RoadKnowledge
from suspension.analysis.linearization import linearize
from suspension.roads import CosineBump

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


def _first_plan(problem, sqp, road, model):
    it = Iterate.zeros(problem.dims)
    sqp.solve(it, problem.road_parameters(ExactRoad(road, model.wheelbase), 0.0))
    return it.forces(problem.dims) * problem.settings.weights.force_scale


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


class _Fixed(RoadKnowledge):
    def __init__(self, rows):
        self.rows = rows

    def wheel_inputs(self, times):
        return np.tile([0.01, 0.02, 0.3, 0.4], (self.rows or len(times), 1))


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
