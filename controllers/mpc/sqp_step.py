"""The MPC's QP: one Gauss–Newton SQP step on the collocation problem.

Each step linearises every stage (:attr:`OptimalControlProblem.stage_map`),
eliminates the collocation states stage by stage (a Newton step on the
collocation equations for given stage variables, ΔK = k0 + S Δz), and solves
the remaining OCP-structured QP in w = [x̃0 u0 x̃1 u1 … x̃N] with a structure-
exploiting solver (HPIPM's Riccati interior point by default).  The QP is in
scaled variables w = s ⊙ w' (Jacobi scaling from the stage Hessian at rest),
with a fixed sparsity pattern set up once.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers.mpc.equality_qp import EqualityQP
from controllers.mpc.ocp import LINEARISATION_OUTPUTS, OCPDims, OptimalControlProblem
from controllers.mpc.qp_solve import QPSolvers
from controllers.mpc.settings import MPCSettings


@dataclass
class Iterate:
    """The SQP's primal iterate, updated in place by :meth:`GaussNewtonSQP.solve`.

    Attributes
    ----------
    W : ndarray, shape ((N + 1) nxt + N nu,)
        Stage states and inputs, [x̃0 u0 x̃1 u1 … x̃N].
    K : ndarray, shape (N, d nx)
        Collocation states of every stage (lifted: updated by Newton steps).
    """

    W: np.ndarray
    K: np.ndarray

    def forces(self, dims: OCPDims) -> np.ndarray:
        """The forces / force_scale of every stage, shape (N, na)."""
        return np.array(
            [
                self.W[k * dims.nz + dims.nxt : k * dims.nz + dims.nxt + dims.na]
                for k in range(dims.N)
            ]
        )

    @classmethod
    def zeros(cls, dims: OCPDims) -> Iterate:
        n_w = (dims.N + 1) * dims.nxt + dims.N * dims.nu
        return cls(np.zeros(n_w), np.zeros((dims.N, dims.nK)))


class _BlockPattern:
    """A sparse matrix assembled from dense (or diagonal) blocks with a fixed pattern.

    The QP solver is set up once for a sparsity pattern; every sample only
    the values change.  This keeps the map from each block's entries to the
    matrix's nonzeros (column-major, as CasADi stores them).
    """

    def __init__(self, n_rows: int, n_cols: int) -> None:
        self.shape = (n_rows, n_cols)
        self._blocks: dict = {}
        self._positions: dict = {}
        self._sparsity: ca.Sparsity | None = None
        self._nnz = 0

    def add(
        self, key: tuple, row: int, col: int, n_rows: int, n_cols: int, diagonal: bool = False
    ) -> None:
        """A block of ``n_rows × n_cols`` at (row, col), only its diagonal if ``diagonal``."""
        self._blocks[key] = (row, col, n_rows, n_cols, diagonal)

    def sparsity(self) -> ca.Sparsity:
        """Fix the pattern of the blocks added so far and return it."""
        rows, cols = [], []
        for r0, c0, nr, nc, diag in self._blocks.values():
            if diag:
                i = np.arange(nr)
                rr, cc = r0 + i, c0 + i
            else:
                rr, cc = np.meshgrid(r0 + np.arange(nr), c0 + np.arange(nc), indexing="ij")
                rr, cc = rr.ravel(), cc.ravel()
            rows.append(rr)
            cols.append(cc)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((rows, cols))  # column-major
        self._nnz = rows.size
        position = np.empty(rows.size, dtype=int)
        position[order] = np.arange(rows.size)
        start = 0
        for key, (_, _, nr, nc, diag) in self._blocks.items():
            n = nr if diag else nr * nc
            self._positions[key] = position[start : start + n]
            start += n
        self._sparsity = ca.Sparsity.triplet(
            self.shape[0], self.shape[1], rows[order].tolist(), cols[order].tolist()
        )
        return self._sparsity

    def values(self, blocks: dict) -> np.ndarray:
        """The matrix's nonzeros (column-major) with these block values."""
        data = np.empty(self._nnz)
        for key, pos in self._positions.items():
            data[pos] = np.asarray(blocks[key]).ravel()
        return data

    def submatrix(self, rows: list[int], cols: list[int]) -> tuple[ca.Sparsity, np.ndarray]:
        """The sparsity of the matrix's (rows, cols) part, and where its nonzeros are
        among the matrix's (:meth:`values`): the part without indexing a DM each time."""
        where = ca.DM(self._sparsity, np.arange(self._nnz, dtype=float))[rows, cols]
        return where.sparsity(), np.array(where.nonzeros(), dtype=int)


def variable_scaling(problem: OptimalControlProblem) -> tuple[np.ndarray, np.ndarray]:
    """Scales s_x, s_u of the stage state and input (x = s_x ⊙ x', u = s_u ⊙ u').

    Jacobi scaling from the diagonal of the stage Hessian (and the terminal
    cost) at rest, clipped to eight decades around the median; the slacks are
    already in units of the travel limit.
    """
    dm = problem.dims
    zero_r = np.zeros((4, dm.d + 1))
    at_rest = problem.linearisation(np.zeros(dm.nxt), np.zeros(dm.nu), np.zeros(dm.nK), zero_r)
    H0 = np.asarray(at_rest[LINEARISATION_OUTPUTS.index("hessian")])
    diag = np.r_[np.diag(H0)[: dm.nxt] + np.diag(problem.terminal_cost), np.diag(H0)[dm.nxt :]]
    scale = np.where(diag > 1e-12, 1 / np.sqrt(np.maximum(diag, 1e-12)), 1.0)
    scale = np.clip(scale, 1e-4 * np.median(scale), 1e4 * np.median(scale))
    scale[dm.nxt + dm.na :] = 1.0  # the slacks: already per travel limit
    return scale[: dm.nxt], scale[dm.nxt :]


def variable_bounds(dims: OCPDims, settings: MPCSettings) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on w (unscaled): the force limit on the forces, slacks ≥ 0."""
    n_w = (dims.N + 1) * dims.nxt + dims.N * dims.nu
    lbw, ubw = -np.inf * np.ones(n_w), np.inf * np.ones(n_w)
    amax = settings.force_limit / settings.weights.force_scale
    for k in range(dims.N):
        i = k * dims.nz + dims.nxt
        lbw[i : i + dims.na], ubw[i : i + dims.na] = -amax, amax
        lbw[i + dims.na : i + dims.nu], ubw[i + dims.na : i + dims.nu] = 0.0, np.inf
    return lbw, ubw


def constraint_bounds(dims: OCPDims) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the rows [gap0 con0 gap1 con1 …]: gaps = 0, travel ≤ 1, rate in [−1, 1],
    tyre unloading ≤ 1 (where bounded: the rows after the rate's)."""
    n_tyre = dims.ng - 4 - dims.na
    lba, uba = [], []
    for _ in range(dims.N):
        lba += [np.zeros(dims.nxt), -np.inf * np.ones(4), -np.ones(dims.na)]
        uba += [np.zeros(dims.nxt), np.ones(4), np.ones(dims.na)]
        lba.append(-np.inf * np.ones(n_tyre))
        uba.append(np.ones(n_tyre))
    return np.concatenate(lba), np.concatenate(uba)


def solver_options(dims: OCPDims, settings: MPCSettings, equality: bool = False) -> dict:
    """Options of the CasADi ``conic`` for ``settings.qp_solver``: of the whole QP, or
    (``equality``) of the QP without its inequalities (:class:`EqualityQP`)."""
    opts: dict = {"error_on_fail": False}
    if settings.qp_solver == "hpipm":
        # the OCP structure: HPIPM's Riccati recursion runs stage by stage
        structure = {
            "N": dims.N,
            "nx": [dims.nxt] * (dims.N + 1),
            "nu": [dims.nu] * dims.N + [0],
            "ng": [dims.ng] * dims.N + [0],
        }
        opts.update(
            {
                **(EqualityQP.of(dims).solver_structure() if equality else structure),
                # mu0 100 (HPIPM's "speed" default 10): about 1 interior-point
                # iteration fewer per RTI step on the bump and the paper road,
                # 0.5 on ISO D/E (4.4 against 5.5, 3.3 against 4.2, 8.2 against
                # 8.8 on average), forces within 2 N of mu0 10 (5e-5 of the limit);
                # 1000 hit the iteration limit on the bump.  warm_start (1, 2), the
                # modes "balance", "robust", "speed_abs" and looser residuals gave
                # no more gain or larger force changes (README, Benchmarks).
                "hpipm": {
                    "iter_max": 50,
                    "mode": "speed",
                    "mu0": 100.0,
                    "res_g_max": 1e-6,
                    "res_b_max": 1e-6,
                    "res_d_max": 1e-6,
                    "res_m_max": 1e-6,
                },
            }
        )
    elif settings.qp_solver == "osqp":
        opts.update(
            {
                "osqp": {
                    "verbose": False,
                    "eps_abs": 1e-7,
                    "eps_rel": 1e-7,
                    "polish": True,
                    "max_iter": 20000,
                }
            }
        )
    else:
        opts.update({"print_iter": False, "print_header": False})
    return opts


@dataclass
class _Linearisation:
    """The stages linearised with the collocation states eliminated."""

    Hs: np.ndarray  # stage Hessians, nz × N nz
    gs: np.ndarray  # stage gradients, nz × N
    A_gap: np.ndarray  # N × nxt × nz: ∂x̃_{k+1}/∂z_k
    gap: np.ndarray  # nxt × N: x̃_{k+1}(z_k) − x̃_{k+1}
    g: np.ndarray  # ng × N: linear constraints
    gz: np.ndarray  # ng × N nz: their Jacobian
    k0: np.ndarray  # N × nK: ΔK at Δz = 0
    S: np.ndarray  # N × nK × nz: ∂ΔK/∂Δz


def take_steps(step, settings: MPCSettings, it: Iterate, R: np.ndarray) -> int:
    """SQP steps ``step(it, R)`` (each returns its largest scaled step): one in RTI
    mode, else until the step is below ``settings.tol`` or ``max_iter`` are done.
    Returns the steps taken."""
    iters = 1 if settings.mode == "rti" else settings.max_iter
    for i in range(iters):
        if step(it, R) < settings.tol:
            return i + 1
    return iters


class GaussNewtonSQP:
    """Gauss–Newton SQP on the lifted collocation problem with a structured QP.

    Parameters
    ----------
    problem : OptimalControlProblem
        The problem; its ``settings`` choose the QP solver, the mode
        (``"rti"``: one step per solve) and the tolerance.
    """

    def __init__(self, problem: OptimalControlProblem) -> None:
        self.problem = problem
        self.settings = st = problem.settings
        dm = self.dims = problem.dims
        self.sx, self.su = variable_scaling(problem)
        self.lbw, self.ubw = variable_bounds(dm, st)
        self.lba, self.uba = constraint_bounds(dm)
        n_w, n_g = self.lbw.size, self.lba.size
        self._H = _BlockPattern(n_w, n_w)
        self._A = _BlockPattern(n_g, n_w)
        for k in range(dm.N):
            c0, r0 = k * dm.nz, k * (dm.nxt + dm.ng)
            self._H.add(("H", k), c0, c0, dm.nz, dm.nz)
            self._A.add(("gap", k), r0, c0, dm.nxt, dm.nz)
            self._A.add(("I", k), r0, c0 + dm.nz, dm.nxt, dm.nxt, diagonal=True)
            self._A.add(("con", k), r0 + dm.nxt, c0, dm.ng, dm.nz)
        self._H.add(("P",), dm.N * dm.nz, dm.N * dm.nz, dm.nxt, dm.nxt)
        self._sparsity = sparsity = {"h": self._H.sparsity(), "a": self._A.sparsity()}
        self.solvers = QPSolvers(dm, st, sparsity, lambda eq: solver_options(dm, st, eq))
        self.qp, self.equality = self.solvers.whole, self.solvers.map
        self.counts = self.solvers.counts
        v, r = self.equality.variables.tolist(), self.equality.dynamics.tolist()
        self._reduced = {"h": self._H.submatrix(v, v), "a": self._A.submatrix(r, v)}

    def solve(self, it: Iterate, R: np.ndarray) -> int:
        """SQP steps from ``it`` (updated in place) with road parameters ``R``.

        One step in RTI mode, else steps until the scaled step is below
        ``tol`` or ``max_iter`` are done.  The initial state x̃0 = ``it.W[:nxt]``
        is kept fixed.

        Returns
        -------
        int
            Steps taken.

        Raises
        ------
        QPFailure
            If a QP fails; ``it`` then holds the steps before it.
        """
        return take_steps(self.step, self.settings, it, R)

    def step(self, it: Iterate, R: np.ndarray) -> float:
        """One SQP step on ``it`` (in place); returns the largest scaled step."""
        dm = self.dims
        lin = self._linearise(it, R)
        sw = np.r_[np.tile(np.r_[self.sx, self.su], dm.N), self.sx]
        step = sw * self.solve_qp(*self.qp_inputs(lin, it.W, sw, self.problem.terminal_state(R)))
        it.W = it.W + step
        dz = step[: dm.N * dm.nz].reshape(dm.N, dm.nz)
        it.K = it.K + lin.k0 + np.einsum("kij,kj->ki", lin.S, dz)
        return float(np.max(np.abs(step / sw)))

    def _linearise(self, it: Iterate, R: np.ndarray) -> _Linearisation:
        """Every stage linearised at ``it``, the collocation states eliminated."""
        dm, W = self.dims, it.W
        N, nxt, nz = dm.N, dm.nxt, dm.nz
        Xs = np.column_stack([W[k * nz : k * nz + nxt] for k in range(N)])
        Us = np.column_stack([W[k * nz + nxt : (k + 1) * nz] for k in range(N)])
        c, cK, cz, xn, xK, xz, g, gz, Hs, gs = self.problem.stage_map(Xs, Us, it.K.T, R)
        nc = c.shape[0]
        # eliminate the collocation states stage by stage: ΔK = k0 + S Δz
        M = cK.reshape(nc, N, nc).transpose(1, 0, 2)
        rhs = np.concatenate([c.T[:, :, None], cz.reshape(nc, N, nz).transpose(1, 0, 2)], axis=2)
        sol = -np.linalg.solve(M, rhs)
        k0, S = sol[:, :, 0], sol[:, :, 1:]
        XK = xK.reshape(nxt, N, nc).transpose(1, 0, 2)
        A_gap = xz.reshape(nxt, N, nz).transpose(1, 0, 2) + XK @ S
        x_next = np.column_stack([xn[:, k] + XK[k] @ k0[k] for k in range(N)])
        gap = x_next - np.column_stack([W[(k + 1) * nz : (k + 1) * nz + nxt] for k in range(N)])
        return _Linearisation(Hs, gs, A_gap, gap, g, gz, k0, S)

    def qp_inputs(
        self, lin: _Linearisation, W: np.ndarray, sw: np.ndarray, x_ref: np.ndarray
    ) -> tuple[dict, dict | None]:
        """The scaled QP of a step at ``W`` (w = s ⊙ w'; dynamics rows divided by s_x):
        the ``conic`` inputs h, g, a, lba, uba, lbx, ubx; and those of the QP without
        its inequalities (:class:`EqualityQP`), None unless ``settings.equality_first``."""
        dm, P = self.dims, self.problem.terminal_cost
        N, nxt, nz = dm.N, dm.nxt, dm.nz
        sx, sz = self.sx, np.r_[self.sx, self.su]
        blocks: dict = {("P",): sx[:, None] * P * sx[None, :]}
        for k in range(N):
            blocks[("H", k)] = sz[:, None] * lin.Hs[:, k * nz : (k + 1) * nz] * sz[None, :]
            blocks[("gap", k)] = lin.A_gap[k] * sz[None, :] / sx[:, None]
            blocks[("I", k)] = -np.ones(nxt)
            blocks[("con", k)] = lin.gz[:, k * nz : (k + 1) * nz] * sz[None, :]
        grad = sw * np.r_[lin.gs.T.ravel(), P @ (W[N * nz :] - x_ref)]
        gap_scaled = lin.gap / sx[:, None]
        gval = np.concatenate([np.r_[gap_scaled[:, k], lin.g[:, k]] for k in range(N)])
        lbx, ubx = (self.lbw - W) / sw, (self.ubw - W) / sw
        lbx[:nxt] = ubx[:nxt] = 0.0  # the initial state is fixed
        values = {"h": self._H.values(blocks), "a": self._A.values(blocks)}
        qp = {
            "h": ca.DM(self._sparsity["h"], values["h"]),
            "g": grad,
            "a": ca.DM(self._sparsity["a"], values["a"]),
            "lba": self.lba - gval,
            "uba": self.uba - gval,
            "lbx": lbx,
            "ubx": ubx,
        }
        if not self.settings.equality_first:
            return qp, None
        reduced = {k: ca.DM(sp, values[k][where]) for k, (sp, where) in self._reduced.items()}
        v, r = self.equality.variables, self.equality.dynamics
        reduced.update(g=grad[v], lba=qp["lba"][r], uba=qp["uba"][r])
        return qp, reduced

    def solve_qp(self, qp: dict, reduced: dict | None = None) -> np.ndarray:
        """The scaled step w' solving ``qp`` (``reduced``: the QP without its inequalities;
        both from :meth:`qp_inputs`; see :class:`QPSolvers`)."""
        return self.solvers.solve(qp, reduced)
