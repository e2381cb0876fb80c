"""The MPC's QP solvers: the whole QP, and the QP without its inequalities tried first.

See :mod:`~controllers.mpc.equality_qp` for why the second's solution, where it
satisfies the inequalities, is the whole QP's.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers.mpc.equality_qp import EqualityQP
from controllers.mpc.ocp import OCPDims


class QPFailure(RuntimeError):
    """The QP solver failed or returned a step that is not finite."""


@dataclass
class QPCounts:
    """QPs an SQP solved so far, and how many of them the QP without its inequalities
    solved alone."""

    qps: int = 0
    equality: int = 0


class QPSolvers:
    """The whole QP's ``conic`` and, with ``settings.equality_first``, the QP without
    its inequalities tried before it; what the Python and mixed SQP steps call.

    Parameters
    ----------
    dims : OCPDims
        The problem's sizes.
    settings : MPCSettings
        Its ``qp_solver`` and ``equality_first``.
    sparsity : dict
        The whole QP's ``"h"`` and ``"a"`` sparsity.
    options : callable
        ``options(equality)``: the ``conic`` options of the whole QP (False) or
        of the QP without its inequalities (True).

    Attributes
    ----------
    whole, equality : casadi.Function
        The two ``conic`` solvers.
    counts : QPCounts
        QPs solved so far, and how many by the QP without its inequalities alone.
    """

    def __init__(self, dims: OCPDims, settings, sparsity: dict, options) -> None:
        self.settings, self.map = settings, EqualityQP.of(dims)
        solver = settings.qp_solver
        self.whole = ca.conic("mpc_qp_solver", solver, sparsity, options(False))
        reduced = self.map.sparsity(sparsity["h"], sparsity["a"])
        self.equality = ca.conic("mpc_qp_equality", solver, reduced, options(True))
        self._candidate = self.map.candidate(sparsity["a"])
        self.counts = QPCounts()

    def solve(self, qp: dict, reduced: dict | None = None) -> np.ndarray:
        """The solution of ``qp`` (the ``conic`` inputs h, g, a, lba, uba, lbx, ubx);
        ``reduced``: the QP without its inequalities where the caller has it
        (:meth:`EqualityQP.problem`), else it is taken from ``qp``.

        Raises
        ------
        QPFailure
            If a solver fails or returns a solution that is not finite.
        """
        self.counts.qps += 1
        if self.settings.equality_first:
            x_r = self._checked(self.equality, reduced or self.map.problem(qp))
            x, ok = self._candidate(x_r, *(qp[k] for k in ("a", "lba", "uba", "lbx", "ubx")))
            if bool(ok):
                self.counts.equality += 1
                return np.array(x).ravel()
        # (a regular call: through the buffer interface HPIPM returned stale results)
        return self._checked(self.whole, qp)

    def _checked(self, solver: ca.Function, qp: dict) -> np.ndarray:
        """``solver``'s solution of ``qp``, if it succeeded and is finite."""
        x = np.array(solver(**qp)["x"]).ravel()
        stats = solver.stats()
        if not stats.get("success", False) or not np.all(np.isfinite(x)):
            status = stats.get("return_status", "failed")
            raise QPFailure(f"QP solver {self.settings.qp_solver}: {status}")
        return x
