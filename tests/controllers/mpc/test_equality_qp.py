"""The QP without its inequalities, tried first (controllers/mpc/equality_qp.py).

Where its solution satisfies the inequalities it must be the whole QP's
solution (checked against the whole QP solved by HPIPM and by OSQP, an
operator-splitting method); where it does not, the check must say so, and the step must
come from the whole QP.
"""

import casadi as ca
import numpy as np
import pytest
from mpc_cases import BUMP

from controllers import MPC, ExactRoad, MPCSettings
from controllers.mpc.equality_qp import EqualityQP
from controllers.mpc.sqp_step import GaussNewtonSQP, solver_options
from scenarios.loop import IDEAL
from scenarios.loop.runner import run_closed_loop

PYTHON = MPCSettings(time_budget=None)


def _captured_qps(model, settings, t_end):
    """Every QP a Python-backend MPC builds over the bump (with its SQP)."""
    c = MPC(model, ExactRoad(BUMP, model.wheelbase), settings)
    qps = []
    solve = c.sqp.solve_qp

    def keep(qp, reduced=None):
        # the reduced QP the step assembled from its blocks is the whole QP's part
        for k, part in c.sqp.equality.problem(qp).items():
            assert np.array_equal(np.array(ca.DM(reduced[k])), np.array(ca.DM(part))), k
        qps.append(qp)
        return solve(qp, reduced)

    c.sqp.solve_qp = keep
    run_closed_loop(model, BUMP, c, t_end, formulation="state-space", skip=0.0, conditions=IDEAL)
    return c.sqp, qps


def _violation(qp, x, equality: EqualityQP) -> float:
    """The largest violation of the whole QP's inequalities at x (NumPy, independent)."""
    A = np.array(ca.DM(qp["a"]))
    rows = np.setdiff1d(np.arange(A.shape[0]), equality.dynamics)
    Ax = A[rows] @ x
    return float(
        max(
            np.max(qp["lbx"] - x),
            np.max(x - qp["ubx"]),
            np.max(np.asarray(qp["lba"])[rows] - Ax),
            np.max(Ax - np.asarray(qp["uba"])[rows]),
        )
    )


def test_the_map_splits_the_qp_into_what_it_keeps_and_what_it_fixes(model):
    dm = GaussNewtonSQP(MPC(model, None, PYTHON).problem).dims
    eq = EqualityQP.of(dm)
    first_state = np.arange(dm.nxt)
    every = np.sort(np.concatenate([eq.variables, eq.slacks, first_state]))
    assert np.array_equal(every, np.arange(eq.n_w))  # each variable exactly once
    assert eq.variables.size == dm.N * dm.na + dm.N * dm.nxt
    assert eq.dynamics.size == dm.N * dm.nxt and eq.n_rows == dm.N * (dm.nxt + dm.ng)


@pytest.mark.slow
def test_where_its_solution_satisfies_the_inequalities_it_is_the_whole_qps(model):
    # a low force limit binds while the bump is in the horizon, not after it
    sqp, qps = _captured_qps(model, PYTHON.replace(force_limit=8e3), 1.0)
    eq, dm = sqp.equality, sqp.dims
    candidate = eq.candidate(qps[0]["a"].sparsity())
    sparsity = {"h": qps[0]["h"].sparsity(), "a": qps[0]["a"].sparsity()}
    tight = {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100000}
    splitting = ca.conic("check", "osqp", sparsity, {"osqp": {**tight, "polish": True}})
    kept = rejected = 0
    for qp in qps[::3]:
        sol = sqp.solvers.equality(**eq.problem(qp))
        x, ok = candidate(sol["x"], *(qp[k] for k in ("a", "lba", "uba", "lbx", "ubx")))
        x = np.array(x).ravel()
        whole = np.array(sqp.qp(**qp)["x"]).ravel()
        independent = np.array(splitting(**qp)["x"]).ravel()
        H, g = np.array(ca.DM(qp["h"])), qp["g"]

        def cost(w, H=H, g=g):
            return 0.5 * w @ H @ w + g @ w

        scale = np.max(np.abs(whole))
        # OSQP is loose along the flat directions: its cost, not its point, is sharp
        assert abs(cost(whole) - cost(independent)) < 1e-6 * abs(cost(whole))
        assert np.all(x[: dm.nxt] == 0)  # the first state stays fixed
        if bool(ok):
            kept += 1
            assert _violation(qp, x, eq) <= 1e-9
            # optimal: no lower cost found by either solver (OSQP's point may break the
            # inequalities by its 1e-9 tolerance, and so find a little less)
            assert cost(x) <= min(cost(whole), cost(independent)) + 1e-7 * abs(cost(x))
            # HPIPM stops at residuals of 1e-6: its point is that close to the exact one
            assert np.max(np.abs(x - whole)) < 1e-5 * scale
        else:
            rejected += 1
            assert _violation(qp, x, eq) > 1e-9
            assert _violation(qp, whole, eq) < 1e-5
    assert kept >= 3 and rejected >= 3  # both cases met


@pytest.mark.slow
def test_trying_it_first_keeps_the_forces_and_counts_the_steps_it_gave(model):
    runs = {}
    for first in (True, False):
        settings = PYTHON.replace(equality_first=first, force_limit=1.5e4)
        c = MPC(model, ExactRoad(BUMP, model.wheelbase), settings)
        run = run_closed_loop(
            model, BUMP, c, 0.6, formulation="state-space", skip=0.0, conditions=IDEAL
        )
        runs[first] = (run.result.actuator_forces, c.sqp)
        timing = c.timing()  # the counts as the run's timing reports them
        assert (timing["qps"], timing["equality_qps"]) == (c.sqp.counts.qps, c.sqp.counts.equality)
    (a, tried), (b, whole) = runs[True], runs[False]
    assert np.max(np.abs(b)) > 5e3  # the bump is in the horizon
    assert np.max(np.abs(a - b)) < 1e-5 * np.max(np.abs(b))
    assert whole.counts.equality == 0 and whole.counts.qps == tried.counts.qps
    assert 0 < tried.counts.equality < tried.counts.qps


def test_equality_first_must_be_a_bool():
    with pytest.raises(ValueError, match="equality_first"):
        MPCSettings(equality_first="yes")


def test_the_reduced_qp_has_hpipms_stage_structure(model):
    sqp = GaussNewtonSQP(MPC(model, None, PYTHON).problem)
    opts = solver_options(sqp.dims, sqp.settings, equality=True)
    assert opts["nx"][0] == 0 and set(opts["ng"]) == {0}
    assert opts["nu"][:-1] == [sqp.dims.na] * sqp.dims.N
