"""The MPC's QP assembled by compiled C, solved by the interpreted HPIPM.

The ``"mixed"`` backend keeps the QP solve where it converges today (HPIPM
through CasADi's ``conic``, interpreted) and moves everything else of an SQP
step into one generated, compiled function (:func:`qp_function`): every
stage's linearisation, the elimination of the collocation states, the
scaling and the assembly of the block-structured QP in the fixed sparsity
HPIPM's ``conic`` was set up with.  Its outputs are CasADi ``DM`` objects
passed to the solver as they are (no NumPy assembly, no pattern mapping);
a second compiled function applies the step to the iterate.

The elimination is the Newton step on the collocation equations,
ΔK = k0 + S Δz, solved by blocks (:func:`eliminate`): the position rows
(q̇ = q̇) are linear with constant coefficients and the W_k filter rows are
linear in the filter states, which the truck rows do not depend on, so only
the velocity block, nq · d unknowns, needs a factorisation (symbolic QR, in
the generated code); the rest are products with constant matrices.  Where
the structure is not there (another model) the whole block is solved.

The library is built and cached by :func:`~controllers.mpc.compiled.build_library`
(the same cache folder and key as the compiled step).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from .compiled import (
    RTI_FLAGS,
    BuildInfo,
    build_library,
    iterate_update,
    link_flags,
    qp_data,
    stage_qp_function,
)
from .ocp import OCPDims
from .qp import GaussNewtonSQP, Iterate, QPFailure, solver_options

#: The ``conic`` inputs :func:`qp_function` returns, in order, then k0 and S.
QP_INPUTS = ("h", "g", "a", "lba", "uba", "lbx", "ubx")
#: Optimisation flags of the library: -O1 builds in about 5 s against 12–14 s
#: for -O2/-O3, for about 0.06 ms more per assembly (0.63 against 0.57 ms).
MIXED_FLAGS = ("-O1",)
#: Entries of a constant block smaller than this share of its largest are
#: rounding noise of the inverse and dropped (structural zeros in the C).
_DROP = 1e-14


def _constant(block: ca.SX) -> np.ndarray:
    """The value of a constant SX block."""
    return np.array(ca.evalf(block), dtype=float)


def _sparse_dm(M: np.ndarray) -> ca.DM:
    """``M`` as a sparse DM without its (near-)zero entries."""
    M = np.where(np.abs(M) > _DROP * max(np.max(np.abs(M)), 1e-300), M, 0.0)
    return ca.sparsify(ca.DM(M))


def _blocks(dims: OCPDims) -> tuple[list[int], list[int], list[int]]:
    """Indices of the positions, velocities and filter states in vec(K)."""
    nq, nx = dims.nq, dims.nx

    def rows(lo: int, hi: int) -> list[int]:
        return [j * nx + i for j in range(dims.d) for i in range(lo, hi)]

    return rows(0, nq), rows(nq, 2 * nq), rows(2 * nq, nx)


def _structured(cK: ca.SX, B: ca.SX, dims: OCPDims) -> bool:
    """True if the collocation Jacobian has the block structure :func:`eliminate` uses."""
    P, Q, F = _blocks(dims)
    return (
        cK[P, P].is_constant()
        and cK[P, Q + F].is_constant()
        and B[P, 1:].is_constant()
        and cK[Q, F].nnz() == 0
        and cK[F, F].is_constant()
        and cK[P, F].nnz() == 0
    )


def eliminate(cK: ca.SX, B: ca.SX, dims: OCPDims) -> ca.SX:
    """X = −cK⁻¹ B by blocks: positions, then velocities, then the W_k filter.

    Parameters
    ----------
    cK : casadi.SX
        ∂(collocation equations)/∂K of one stage, sparse.
    B : casadi.SX
        [c, ∂c/∂z]: the equations' values and their Jacobian in z.
    dims : OCPDims
        Sizes (the state ordering of vec(K)).

    Returns
    -------
    casadi.SX
        [k0, S]: the Newton step on the equations for Δz = 0 and its
        derivative in Δz, exactly (no approximation: a block factorisation
        of the same linear system).
    """
    if not _structured(cK, B, dims):
        return -ca.solve(cK, B)
    P, Q, F = _blocks(dims)
    Rw = Q + F
    nQ = len(Q)
    E = np.linalg.inv(_constant(cK[P, P]))
    T = _sparse_dm(E @ _constant(cK[P, Rw]))
    bP = ca.mtimes(_sparse_dm(E), B[P, :])
    cRP = cK[Rw, P]
    M = cK[Rw, Rw] - ca.mtimes(cRP, T)
    bR = B[Rw, :] - ca.mtimes(cRP, bP)
    XQ = -ca.solve(M[:nQ, :nQ], bR[:nQ, :])
    # the filter block: constant (the positions' rows do not reach it)
    MFF_inv = _sparse_dm(np.linalg.inv(_constant(M[nQ:, nQ:])))
    XF = -ca.mtimes(MFF_inv, bR[nQ:, :] + ca.mtimes(M[nQ:, :nQ], XQ))
    XR = ca.vertcat(XQ, XF)
    XP = -bP - ca.mtimes(T, XR)
    X = ca.SX.zeros(cK.size1(), B.size2())
    X[P, :] = XP
    X[Rw, :] = XR
    return X


def stage_function(sqp: GaussNewtonSQP) -> ca.Function:
    """One stage linearised, its collocation states eliminated, scaled for the QP (SX)."""
    dm = sqp.dims
    return stage_qp_function(
        sqp,
        "mpc_stage_qp_mixed",
        lambda cK, B: eliminate(cK, B, dm),
        symbol=ca.SX,
        sparse=True,
        options={"cse": True},
    )


def qp_function(sqp: GaussNewtonSQP) -> tuple[ca.Function, ca.Function]:
    """``mpc_qp_data(v) -> (h, g, a, lba, uba, lbx, ubx, k0, S)`` and
    ``mpc_qp_update(v, x, k0, S) -> (W_next, vec K_next, step)`` stacked.

    v = [W; vec K; vec R] (K with stages as columns): one conversion from
    NumPy per step instead of three (each costs some 50 µs).
    """
    dm = sqp.dims
    N, nz, nK, d = dm.N, dm.nz, dm.nK, dm.d
    n_w = N * nz + dm.nxt
    v = ca.MX.sym("v", n_w + nK * N + 4 * N * (d + 1))
    W = v[:n_w]
    K = ca.reshape(v[n_w : n_w + nK * N], nK, N)
    R = ca.reshape(v[n_w + nK * N :], 4, N * (d + 1))
    data = qp_data(sqp, stage_function(sqp), W, K, R)
    names = [*QP_INPUTS, "k0", "S"]
    assemble = ca.Function("mpc_qp_data", [v], [data[n] for n in names], ["v"], names)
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


class MixedSQP:
    """The SQP of :class:`GaussNewtonSQP`: compiled QP assembly, interpreted HPIPM.

    Same interface as :meth:`GaussNewtonSQP.solve`; ``info`` says how the
    library was obtained.

    Raises
    ------
    CompilerNotFound, CompilationFailed
        From :func:`~controllers.mpc.compiled.build_library`.
    """

    def __init__(self, sqp: GaussNewtonSQP, directory: Path | None = None) -> None:
        self.settings, self.dims = sqp.settings, sqp.dims
        flags = [f for f in link_flags("qrqp") if f not in RTI_FLAGS] + list(MIXED_FLAGS)
        self.info: BuildInfo = build_library(
            list(qp_function(sqp)), "mpc_qp_mixed", flags, directory
        )
        path = str(self.info.path)
        self.assemble = ca.external("mpc_qp_data", path)
        self.update = ca.external("mpc_qp_update", path)
        sparsity = {"h": self.assemble.sparsity_out("h"), "a": self.assemble.sparsity_out("a")}
        # called from Python, not from inside one CasADi graph: its stats (success)
        # are only readable so, and a failing conic inside a graph (error_on_fail)
        # writes some 40 kB of its inputs to stderr; the price is about 0.25 ms a step
        self.qp = ca.conic(
            "mpc_qp_solver",
            self.settings.qp_solver,
            sparsity,
            solver_options(self.dims, self.settings),
        )

    def solve(self, it: Iterate, R: np.ndarray) -> int:
        """SQP steps from ``it`` (updated in place); see :meth:`GaussNewtonSQP.solve`."""
        st = self.settings
        iters = 1 if st.mode == "rti" else st.max_iter
        for i in range(iters):
            if self.step(it, R) < st.tol:
                return i + 1
        return iters

    def step(self, it: Iterate, R: np.ndarray) -> float:
        """One SQP step on ``it`` (in place); returns the largest scaled step."""
        n_w = it.W.size
        # it.K is stages × nK: its rows, in order, are vec K with stages as columns
        v = ca.DM(np.concatenate([it.W, it.K.ravel(), np.asarray(R).ravel(order="F")]))
        out = self.assemble.call([v])
        sol = self.qp.call(dict(zip(QP_INPUTS, out[: len(QP_INPUTS)])))
        stats = self.qp.stats()
        if not stats.get("success", False):
            status = stats.get("return_status", "failed")
            raise QPFailure(f"QP solver {self.settings.qp_solver}: {status}")
        (nxt,) = self.update.call([v, sol["x"], *out[len(QP_INPUTS) :]])
        nxt = nxt.full().ravel()
        if not np.all(np.isfinite(nxt)):
            raise QPFailure(f"QP solver {self.settings.qp_solver}: step not finite")
        it.W, it.K = nxt[:n_w], nxt[n_w:-1].reshape(it.K.shape)
        return float(nxt[-1])
