"""The MPC's QP without its inequalities: tried first, kept where it is the answer.

A Gauss–Newton SQP step's QP (:mod:`~controllers.mpc.sqp_step`) has the
dynamics as equalities and, as inequalities, the force limits, the slacks'
signs and the soft travel, force-rate and tyre-unloading rows.  On most roads
most steps have none of the inequalities active.  The QP restricted to the
forces and the states after the first, the slacks held at zero and the
inequalities left out, is then solved by one Riccati pass of the same solver
(HPIPM: one interior-point iteration, against 3–5 for the whole QP).  If its
solution satisfies every inequality it is the whole QP's solution, exactly:
the KKT conditions hold with every inequality multiplier zero but the slacks'
sign bounds, whose multipliers are the slack weight (the slacks appear in the
cost only linearly).  Otherwise the whole QP is solved.  Both are exact
solutions of the same QP, so the choice does not change the forces beyond the
interior point's tolerance.

:class:`EqualityQP` maps between the two problems; its :meth:`~EqualityQP.candidate`
function (CasADi, so the Python and the compiled steps share it) places the
reduced solution in the whole QP's variables and checks it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers.mpc.ocp import OCPDims

#: Violation of an inequality (in the QP's scaled units: rows per limit, forces per
#: scale) still taken as satisfied: far below the interior point's 1e-6 residuals.
FEASIBILITY_TOLERANCE = 1e-9


@dataclass(frozen=True)
class EqualityQP:
    """Where the QP without its inequalities sits in the whole QP.

    Attributes
    ----------
    variables : ndarray of int
        The whole QP's variables it keeps: every stage's forces, and the
        stage states after the first (the first is fixed).
    dynamics : ndarray of int
        The whole QP's rows it keeps: the dynamics.
    slacks : ndarray of int
        The slack variables, held at zero.
    n_w, n_rows : int
        The whole QP's variables and rows.
    dims : OCPDims
        The problem's sizes.
    """

    variables: np.ndarray
    dynamics: np.ndarray
    slacks: np.ndarray
    n_w: int
    n_rows: int
    dims: OCPDims

    @classmethod
    def of(cls, dims: OCPDims) -> EqualityQP:
        """The map for the OCP of ``dims`` (w = [x̃0 u0 x̃1 u1 … x̃N], u = forces, slacks)."""
        N, nxt, nz, na, ng = dims.N, dims.nxt, dims.nz, dims.na, dims.ng
        forces = [k * nz + nxt + np.arange(na) for k in range(N)]
        states = [k * nz + np.arange(nxt) for k in range(1, N + 1)]
        variables = np.sort(np.concatenate(forces + states))
        slacks = np.concatenate([k * nz + nxt + np.arange(na, dims.nu) for k in range(N)])
        dynamics = np.concatenate([k * (nxt + ng) + np.arange(nxt) for k in range(N)])
        return cls(variables, dynamics, slacks, N * nz + nxt, N * (nxt + ng), dims)

    def solver_structure(self) -> dict:
        """HPIPM's stage sizes of the reduced QP: no first state, forces only, no rows."""
        dm = self.dims
        return {
            "N": dm.N,
            "nx": [0] + [dm.nxt] * dm.N,
            "nu": [dm.na] * dm.N + [0],
            "ng": [0] * (dm.N + 1),
        }

    def sparsity(self, h: ca.Sparsity, a: ca.Sparsity) -> dict:
        """The reduced QP's Hessian and constraint sparsity from the whole QP's."""
        v, r = self.variables.tolist(), self.dynamics.tolist()
        return {"h": ca.DM(h, 1.0)[v, v].sparsity(), "a": ca.DM(a, 1.0)[r, v].sparsity()}

    def problem(self, qp: dict) -> dict:
        """The reduced QP's ``conic`` inputs from the whole QP's (DM, MX or arrays)."""
        v, r = self.variables.tolist(), self.dynamics.tolist()
        return {
            "h": qp["h"][v, v],
            "g": qp["g"][v],
            "a": qp["a"][r, v],
            "lba": qp["lba"][r],
            "uba": qp["uba"][r],
        }

    def candidate(self, a: ca.Sparsity) -> ca.Function:
        """``(x_reduced, a, lba, uba, lbx, ubx) -> (x, ok)``.

        x is the reduced solution in the whole QP's variables (the first
        state's step zero, each slack at its bound zero); ok is 1 if x
        satisfies every inequality of the whole QP to
        :data:`FEASIBILITY_TOLERANCE`, else 0.
        """
        x_r = ca.MX.sym("x_reduced", self.variables.size)
        A = ca.MX.sym("a", a)
        lba, uba = ca.MX.sym("lba", self.n_rows), ca.MX.sym("uba", self.n_rows)
        lbx, ubx = ca.MX.sym("lbx", self.n_w), ca.MX.sym("ubx", self.n_w)
        place = ca.DM(
            ca.Sparsity.triplet(
                self.n_w, self.variables.size, self.variables.tolist(), list(range(x_r.numel()))
            ),
            1.0,
        )
        at_zero = ca.DM(
            ca.Sparsity.triplet(self.n_w, self.n_w, self.slacks.tolist(), self.slacks.tolist()), 1.0
        )
        # a slack's lower bound is its step to zero
        x = ca.mtimes(place, x_r) + ca.mtimes(at_zero, lbx)
        rows = np.setdiff1d(np.arange(self.n_rows), self.dynamics).tolist()  # inequalities
        Ax = ca.mtimes(A, x)[rows]
        margins = ca.vertcat(x - lbx, ubx - x, Ax - lba[rows], uba[rows] - Ax)
        ok = ca.mmin(margins) >= -FEASIBILITY_TOLERANCE
        return ca.Function(
            "mpc_qp_candidate",
            [x_r, A, lba, uba, lbx, ubx],
            [x, ok],
            ["x_reduced", "a", "lba", "uba", "lbx", "ubx"],
            ["x", "ok"],
        )
