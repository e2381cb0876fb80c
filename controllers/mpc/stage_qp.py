"""The QP of one SQP step of the MPC as one CasADi graph, for generated C.

:func:`stage_function` linearises one stage at (x̃, u, K, r) and eliminates
its collocation states; :func:`qp_data` maps it over the horizon and
assembles the scaled, block-structured QP in the sparsity HPIPM's ``conic``
is set up with; :func:`iterate_update` applies the QP's step.  The compiled
backends (:mod:`~controllers.mpc.compiled_step`, :mod:`~controllers.mpc.compiled_assembly`)
generate C for these graphs.

The elimination is the Newton step on the collocation equations,
ΔK = k0 + S Δz, solved by blocks (:func:`eliminate`): the position rows
(q̇ = q̇) are linear with constant coefficients and the W_k filter rows are
linear in the filter states, which the truck rows do not depend on, so only
the velocity block, nq · d unknowns, needs a factorisation (symbolic QR, in
the generated code); the rest are products with constant matrices.  Where
the structure is not there (another model) the whole block is solved.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.mpc.ocp import OCPDims
from controllers.mpc.qp_solve import QPFailure
from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate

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
    """One stage linearised at (x̃, u, K, r), collocation states eliminated, scaled for the QP.

    SX, with the structural zeros of the linearisation dropped first: the
    generated C has only the nonzero products.  The elimination
    (:func:`eliminate`) gives the Newton step on the collocation equations,
    ΔK = k0 + S Δz.
    """
    p, dm = sqp.problem, sqp.dims
    xt, u = ca.SX.sym("xt", dm.nxt), ca.SX.sym("u", dm.nu)
    K, r = ca.SX.sym("K", dm.nK), ca.SX.sym("r", 4, dm.d + 1)
    x_ref = ca.SX.sym("x_next", dm.nxt)
    parts = p.linearisation(xt, u, K, r)
    c, cK, cz, xn, xK, xz, g, gz, H, grad = (ca.sparsify(o) for o in parts)
    X = eliminate(cK, ca.horzcat(c, cz), dm)
    k0, S = X[:, 0], X[:, 1:]
    sx, sz = ca.DM(sqp.sx), ca.DM(np.r_[sqp.sx, sqp.su])
    A_gap = ca.mtimes(ca.diag(1 / sx), ca.mtimes(xz + ca.mtimes(xK, S), ca.diag(sz)))
    gap = (xn + ca.mtimes(xK, k0) - x_ref) / sx
    outputs = [
        ca.mtimes(ca.diag(sz), ca.mtimes(H, ca.diag(sz))),
        grad,
        A_gap,
        gap,
        g,
        ca.mtimes(gz, ca.diag(sz)),
        k0,
        S,
    ]
    return ca.Function(
        "mpc_stage_qp",
        [xt, u, K, r, x_ref],
        [ca.densify(o) for o in outputs],
        ["xt", "u", "K", "r", "x_next"],
        ["H", "g", "A_gap", "gap", "lincon", "lincon_z", "k0", "S"],
        {"cse": True},
    )


def _qp_matrices(sqp: GaussNewtonSQP, H, A_gap, gz) -> tuple[ca.MX, ca.MX]:
    """The QP's Hessian and constraint matrix from the stage blocks, in HPIPM's pattern."""
    dm = sqp.dims
    N, nxt, nz, ng = dm.N, dm.nxt, dm.nz, dm.ng
    sx = sqp.sx
    P = ca.DM(sx[:, None] * sqp.problem.terminal_cost * sx[None, :])
    hs = ca.horzsplit(H, nz)
    Hqp = ca.diagcat(*hs, P)
    minus_i = ca.MX(-ca.DM.eye(nxt))
    n_w = N * nz + nxt
    rows = []
    for k in range(N):
        blk = ca.vertcat(A_gap[:, k * nz : (k + 1) * nz], gz[:, k * nz : (k + 1) * nz])
        nxt_blk = ca.vertcat(minus_i, ca.MX(ng, nxt))
        right = n_w - (k + 1) * nz - nxt
        rows.append(ca.horzcat(ca.MX(nxt + ng, k * nz), blk, nxt_blk, ca.MX(nxt + ng, right)))
    return Hqp, ca.vertcat(*rows)


def qp_data(sqp: GaussNewtonSQP, W: ca.MX, K: ca.MX, R: ca.MX) -> dict:
    """The scaled, block-structured QP of one SQP step at (W, K, R), as MX.

    :func:`stage_function` mapped over the horizon.  Returns the ``conic``
    inputs h, g, a, lba, uba, lbx, ubx and the elimination k0, S
    (ΔK = k0 + S Δz, stages as columns).
    """
    dm = sqp.dims
    N, nxt, nz = dm.N, dm.nxt, dm.nz
    Ws = ca.reshape(W[: N * nz], nz, N)
    Xs, Us = Ws[:nxt, :], Ws[nxt:, :]
    X_next = ca.horzcat(Xs[:, 1:], W[N * nz :])
    stage = stage_function(sqp).map(N, "serial")
    H, g, A_gap, gap, lincon, gz, k0, S = stage(Xs, Us, K, R, X_next)
    Hqp, Aqp = _qp_matrices(sqp, H, A_gap, gz)
    sw = ca.DM(np.r_[np.tile(np.r_[sqp.sx, sqp.su], N), sqp.sx])
    P = ca.DM(sqp.problem.terminal_cost)
    # the last state priced against the truck at rest on the last road heights
    x_ref = ca.mtimes(ca.DM(sqp.problem.terminal_reference), R[:2, -1])
    gval = ca.vec(ca.vertcat(gap, lincon))
    return {
        "h": Hqp,
        "g": sw * ca.vertcat(ca.vec(g), ca.mtimes(P, W[N * nz :] - x_ref)),
        "a": Aqp,
        "lba": sqp.lba - gval,
        "uba": sqp.uba - gval,
        "lbx": ca.vertcat(ca.DM.zeros(nxt), ((ca.DM(sqp.lbw) - W) / sw)[nxt:]),
        "ubx": ca.vertcat(ca.DM.zeros(nxt), ((ca.DM(sqp.ubw) - W) / sw)[nxt:]),
        "k0": k0,
        "S": S,
    }


def iterate_update(sqp: GaussNewtonSQP, W: ca.MX, K: ca.MX, x: ca.MX, k0, S) -> list[ca.MX]:
    """(W_next, K_next, largest scaled step) from the QP's scaled step ``x``."""
    dm = sqp.dims
    N, nz = dm.N, dm.nz
    sw = ca.DM(np.r_[np.tile(np.r_[sqp.sx, sqp.su], N), sqp.sx])
    step = sw * x
    dZ = ca.reshape(step[: N * nz], nz, N)
    dK = ca.horzcat(*[ca.mtimes(S[:, k * nz : (k + 1) * nz], dZ[:, k]) for k in range(N)])
    return [W + step, K + k0 + dK, ca.mmax(ca.fabs(x))]


def stacked_input(dims: OCPDims) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
    """(v, W, K, R): the one input v = [W; vec K; vec R] of the compiled functions.

    K has the stages as columns, R is the road parameters: one array from
    NumPy per step instead of three (see :func:`pack`).
    """
    N, nz, nK, d = dims.N, dims.nz, dims.nK, dims.d
    n_w = N * nz + dims.nxt
    v = ca.MX.sym("v", n_w + nK * N + 4 * N * (d + 1))
    W = v[:n_w]
    K = ca.reshape(v[n_w : n_w + nK * N], nK, N)
    R = ca.reshape(v[n_w + nK * N :], 4, N * (d + 1))
    return v, W, K, R


def pack(it: Iterate, R: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`stacked_input`'s v from the iterate and the road, written into ``out``."""
    n_w, n_k = it.W.size, it.K.size
    out[:n_w] = it.W
    # it.K is stages × nK: its rows, in order, are vec K with stages as columns
    out[n_w : n_w + n_k] = it.K.ravel()
    out[n_w + n_k :] = np.asarray(R).ravel(order="F")
    return out


def unpack(next_: np.ndarray, it: Iterate, solver: str) -> float:
    """Take [W_next; vec K_next; step] into ``it``; return the step.

    Raises
    ------
    QPFailure
        If any of it is not finite (``solver`` names who produced it).
    """
    if not np.all(np.isfinite(next_)):
        raise QPFailure(f"{solver}: step not finite")
    n_w = it.W.size
    # copies: ``next_`` may be a buffer the next step overwrites
    it.W, it.K = next_[:n_w].copy(), next_[n_w:-1].reshape(it.K.shape).copy()
    return float(next_[-1])
