"""The MPC's whole RTI update as one generated, compiled C function, cached on disk.

:func:`step_function` writes one step of :class:`~controllers.mpc.sqp_step.GaussNewtonSQP`
as one CasADi graph: every stage's linearisation with its collocation states
eliminated (:mod:`~controllers.mpc.stage_qp`, SX, mapped over the horizon),
the scaled, block-structured QP, its solve by HPIPM (``conic`` called from
inside the graph) and the update of the iterate.  :class:`CompiledSQP`
generates C for it, compiles it once into a shared library that is cached
on disk (:mod:`~controllers.mpc.c_library`) and calls it once per SQP step:
no per-stage Python, no QP matrices through NumPy.

Why HPIPM: its Riccati recursion works stage by stage on the OCP structure
the QP has (25 stages of 32 variables), CasADi generates C that calls the
HPIPM library shipped in the casadi wheel (no source build), and it is the
solver the Python path uses, so both paths give the same forces.  OSQP's
generated C sets up and factorises its KKT matrix on every call (about 36 ms
a step) and ``qrqp`` is a dense-ish active-set method; both still work here.
qpOASES, proxqp and fatrop generate no C.  The generated HPIPM call needs one
fix of CasADi's code (:func:`~controllers.mpc.c_library.with_hpipm_defaults`).
"""

from __future__ import annotations

from collections.abc import Hashable
from pathlib import Path

import casadi as ca
import numpy as np

from controllers.mpc.c_library import BuildInfo, build_and_load, link_flags
from controllers.mpc.qp_solve import QPCounts, QPFailure
from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate, solver_options, take_steps
from controllers.mpc.stage_qp import iterate_update, pack, qp_data, stacked_input, unpack
from suspension.codegen import library_cache

#: Optimisation of the library: -O1 builds in about 7 s against 15–20 s for -O2/-O3,
#: for about 0.06 ms more per step.
COMPILED_FLAG = "-O1"
#: The ``conic`` inputs of the QP, in order.
QP_INPUTS = ("h", "g", "a", "lba", "uba", "lbx", "ubx")


def step_function(sqp: GaussNewtonSQP) -> ca.Function:
    """``mpc_step(v) -> (next, unused, equality)``: one Gauss–Newton step of ``sqp``.

    v is :func:`~controllers.mpc.stage_qp.stacked_input`'s and
    next = [W_next; vec K_next; step].  ``step`` is the largest scaled step;
    ``equality`` is 1 where the QP without its inequalities gave the step
    (``settings.equality_first``), else 0.  A failed QP makes the call fail
    (``error_on_fail``).
    """
    dm, st = sqp.dims, sqp.settings
    v, W, K, R = stacked_input(dm)
    data = qp_data(sqp, W, K, R)
    qp_in = {k: data[k] for k in QP_INPUTS}
    sparsity = {"h": data["h"].sparsity(), "a": data["a"].sparsity()}
    whole = _solve_function(
        "mpc_qp_whole", ca.conic("mpc_qp", st.qp_solver, sparsity, _options(sqp)), qp_in
    )
    if st.equality_first:
        eq = sqp.equality
        reduced = eq.problem(qp_in)
        opts = _options(sqp, equality=True)
        solver = ca.conic("mpc_qp_eq", st.qp_solver, eq.sparsity(**sparsity), opts)
        x_r, unused_r = _solve_function("mpc_qp_equality", solver, reduced)(*reduced.values())
        x_eq, ok = eq.candidate(sparsity["a"])(
            x_r, qp_in["a"], qp_in["lba"], qp_in["uba"], qp_in["lbx"], qp_in["ubx"]
        )
        # a switch: the whole QP is solved only where the candidate fails (then after it)
        args, cand = whole.mx_in(), ca.MX.sym("x", x_eq.sparsity())
        keep = ca.Function("mpc_qp_keep", [*args, cand], [cand, ca.MX.zeros(1, 1)])
        fallback = ca.Function("mpc_qp_fallback", [*args, cand], whole.call(args))
        x, unused = ca.Function.if_else("mpc_qp_choose", keep, fallback)(ok, *qp_in.values(), x_eq)
        unused, equality = unused + unused_r, ok
    else:
        x, unused = whole(*qp_in.values())
        equality = ca.MX(0)
    W_next, K_next, step = iterate_update(sqp, W, K, x, data["k0"], data["S"])
    return ca.Function(
        "mpc_step",
        [v],
        [ca.vertcat(W_next, ca.vec(K_next), step), unused, equality],
        ["v"],
        ["next", "unused", "equality"],
    )


def _options(sqp: GaussNewtonSQP, equality: bool = False) -> dict:
    """The ``conic`` options inside the graph: a failed QP fails the call."""
    return {**solver_options(sqp.dims, sqp.settings, equality), "error_on_fail": True}


def _solve_function(name: str, solver: ca.Function, qp_in: dict) -> ca.Function:
    """``name(*qp_in) -> (x, unused)``: ``solver`` on ``qp_in``'s inputs.

    Every QP output is used (``unused``): the generated conic writes them all,
    and a null pointer for an unused one crashes HPIPM's.
    """
    args = [ca.MX.sym(k, v.sparsity()) for k, v in qp_in.items()]
    sol = solver(**dict(zip(qp_in, args)))
    unused = ca.sum1(sol["lam_x"]) + ca.sum1(sol["lam_a"]) + sol["cost"]
    return ca.Function(name, args, [sol["x"], unused], list(qp_in), ["x", "unused"])


class CompiledSQP:
    """The SQP of :class:`GaussNewtonSQP` with every step one call of compiled C.

    Same interface as :meth:`GaussNewtonSQP.solve`; ``info`` says how the
    library was obtained.  ``key``, if given, names everything ``sqp``'s problem
    is made from (the MPC's: its truck's definition, settings and sample time):
    a second construction with the same key in this process reuses the loaded
    library without generating the step again
    (:func:`~suspension.codegen.library_cache.kept`).

    Raises
    ------
    CompilerNotFound, CompilationFailed, CacheUnavailable
        From :func:`~controllers.mpc.c_library.build_library`.
    """

    def __init__(
        self, sqp: GaussNewtonSQP, directory: Path | None = None, key: Hashable | None = None
    ) -> None:
        self.settings, self.dims = sqp.settings, sqp.dims
        flags = link_flags(self.settings.qp_solver, COMPILED_FLAG)
        self.info: BuildInfo
        self.info, (self.function,) = library_cache.kept(
            None if key is None else ("mpc_step", key, tuple(flags)),
            lambda: build_and_load([step_function(sqp)], "mpc_step", flags, directory),
            kind="mpc",
            directory=directory,
        )
        # CasADi's function buffer reads and writes these arrays in place: no
        # conversion to and from DM (about 0.2 ms a step)
        self._v = np.zeros(self.function.nnz_in(0))
        self._next = np.zeros(self.function.nnz_out(0))
        self._unused, self._equality = np.zeros(1), np.zeros(1)
        self._buffer, self._evaluate = self.function.buffer()
        self._buffer.set_arg(0, memoryview(self._v))
        self._buffer.set_res(0, memoryview(self._next))
        self._buffer.set_res(1, memoryview(self._unused))
        self._buffer.set_res(2, memoryview(self._equality))
        #: QPs solved so far, and how many by the QP without its inequalities alone.
        self.counts = QPCounts()

    def solve(self, it: Iterate, R: np.ndarray) -> int:
        """SQP steps from ``it`` (updated in place); see :meth:`GaussNewtonSQP.solve`."""
        return take_steps(self.step, self.settings, it, R)

    def step(self, it: Iterate, R: np.ndarray) -> float:
        """One SQP step on ``it`` (in place); returns the largest scaled step."""
        solver = f"QP solver {self.settings.qp_solver} (compiled)"
        pack(it, R, self._v)
        try:
            self._evaluate()
            failed = self._buffer.ret() != 0
        except RuntimeError:
            failed = True
        if failed:
            raise QPFailure(f"{solver}: failed")
        self.counts.qps += 1
        self.counts.equality += int(self._equality[0] > 0.5)
        return unpack(self._next, it, solver)
