"""The MPC's QP assembled by compiled C, solved by the interpreted HPIPM.

The ``"mixed"`` backend moves the stage linearisation, the elimination of
the collocation states, the scaling and the assembly of the block-structured
QP (:mod:`~controllers.mpc.stage_qp`) into one generated, compiled function
(:func:`qp_function`) and keeps the QP solve interpreted: HPIPM through
CasADi's ``conic`` called from Python, which also gives its statistics.  Its
inputs are CasADi ``DM`` objects passed to the solver as they are (no NumPy
assembly, no pattern mapping); a second compiled function applies the step.
:mod:`~controllers.mpc.compiled_step` has the solve in the generated code too.

The library is built and cached by :func:`~controllers.mpc.c_library.build_library`.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from controllers.mpc.c_library import BuildInfo, build_and_load, link_flags
from controllers.mpc.compiled_step import COMPILED_FLAG, QP_INPUTS
from controllers.mpc.qp_solve import QPSolvers
from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate, solver_options, take_steps
from controllers.mpc.stage_qp import iterate_update, pack, qp_data, stacked_input, unpack


def qp_function(sqp: GaussNewtonSQP) -> tuple[ca.Function, ca.Function]:
    """``mpc_qp_data(v) -> (h, g, a, lba, uba, lbx, ubx, k0, S, equality_h, …)`` (the
    QP, the elimination, the QP without its inequalities: :mod:`~controllers.mpc.equality_qp`) and
    ``mpc_qp_update(v, x, k0, S) -> (W_next, vec K_next, step)`` stacked.

    v is :func:`~controllers.mpc.stage_qp.stacked_input`'s.
    """
    dm = sqp.dims
    N, nz, nK = dm.N, dm.nz, dm.nK
    n_w = N * nz + dm.nxt
    v, W, K, R = stacked_input(dm)
    data = qp_data(sqp, W, K, R)
    names = [*QP_INPUTS, "k0", "S"]
    # the QP without its inequalities too, assembled in the C (not indexed in Python)
    reduced = sqp.equality.problem({k: data[k] for k in QP_INPUTS})
    outputs = [data[n] for n in names] + list(reduced.values())
    names += [f"equality_{k}" for k in reduced]
    assemble = ca.Function("mpc_qp_data", [v], outputs, ["v"], names)
    x = ca.MX.sym("x", n_w)
    k0, S = ca.MX.sym("k0", nK, N), ca.MX.sym("S", nK, N * nz)
    W_next, K_next, step = iterate_update(sqp, W, K, x, k0, S)
    update = ca.Function(
        "mpc_qp_update",
        [v, x, k0, S],
        [ca.vertcat(W_next, ca.vec(K_next), step)],
        ["v", "x", "k0", "S"],
        ["next"],
    )
    return assemble, update


def assembled(out: list) -> tuple[dict, dict]:
    """(the QP, the QP without its inequalities) from ``mpc_qp_data``'s outputs."""
    n = len(QP_INPUTS)
    return dict(zip(QP_INPUTS, out[:n])), dict(zip(("h", "g", "a", "lba", "uba"), out[n + 2 :]))


class MixedSQP:
    """The SQP of :class:`GaussNewtonSQP`: compiled QP assembly, interpreted HPIPM.

    Same interface as :meth:`GaussNewtonSQP.solve`; ``info`` says how the
    library was obtained.

    Raises
    ------
    CompilerNotFound, CompilationFailed, CacheUnavailable
        From :func:`~controllers.mpc.c_library.build_library`.
    """

    def __init__(self, sqp: GaussNewtonSQP, directory: Path | None = None) -> None:
        self.settings, self.dims = sqp.settings, sqp.dims
        flags = link_flags(None, COMPILED_FLAG)
        self.info: BuildInfo
        self.info, (self.assemble, self.update) = build_and_load(
            list(qp_function(sqp)), "mpc_qp_mixed", flags, directory
        )
        sparsity = {"h": self.assemble.sparsity_out("h"), "a": self.assemble.sparsity_out("a")}
        # called from Python, not from inside one CasADi graph: its stats (success)
        # are only readable so, and a failing conic inside a graph (error_on_fail)
        # writes some 40 kB of its inputs to stderr; the price is about 0.25 ms a step
        self.solvers = QPSolvers(
            self.dims,
            self.settings,
            sparsity,
            lambda eq: solver_options(sqp.dims, sqp.settings, eq),
        )
        self.counts = self.solvers.counts

    def solve(self, it: Iterate, R: np.ndarray) -> int:
        """SQP steps from ``it`` (updated in place); see :meth:`GaussNewtonSQP.solve`."""
        return take_steps(self.step, self.settings, it, R)

    def step(self, it: Iterate, R: np.ndarray) -> float:
        """One SQP step on ``it`` (in place); returns the largest scaled step."""
        v = ca.DM(pack(it, R, np.empty(self.assemble.nnz_in(0))))
        out = self.assemble.call([v])
        x = self.solve_qp(*assembled(out))
        (nxt,) = self.update.call([v, x, *out[len(QP_INPUTS) : len(QP_INPUTS) + 2]])
        return unpack(nxt.full().ravel(), it, f"QP solver {self.settings.qp_solver}")

    def solve_qp(self, qp: dict, reduced: dict | None = None) -> np.ndarray:
        """The scaled step solving ``qp`` (the ``conic`` inputs; ``reduced``, the QP
        without its inequalities, if assembled; see :class:`QPSolvers`)."""
        return self.solvers.solve(qp, reduced)
