"""Repeated evaluation of one CasADi function without per-call conversions."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np


class BufferedFunction:
    """Evaluate a CasADi function through its buffer interface (no DM conversions).

    Inputs are copied into preallocated arrays; outputs come back as NumPy
    arrays (copies) shaped like the function's outputs, column-major.  Inputs
    must be dense; a sparse output comes back dense.  For functions called thousands of times per
    run (a closed loop's sample step, the MPC's stage linearisation) this
    saves most of the cost of a regular call.

    Parameters
    ----------
    fn : casadi.Function
        The function; ``fn`` stays available for direct (unbuffered) calls.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        if not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
            # a structurally sparse output (a law whose command is structurally zero, a
            # Jacobian) is written by its nonzeros only: evaluate a densified wrapper
            args = fn.mx_in()
            outs = fn.call(args)
            fn = ca.Function(f"{fn.name()}_dense", args, [ca.densify(o) for o in outs])
        self._buf, self._trigger = fn.buffer()
        self._in = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._out = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._shapes = [fn.sparsity_out(i).shape for i in range(fn.n_out())]
        # the buffer reads and writes these arrays in place: they must live as long as it
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._out):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args: np.ndarray | Sequence[float]) -> list[np.ndarray]:
        """All outputs of ``fn`` at ``args`` (dense arrays, copies)."""
        for buf, a in zip(self._in, args):
            buf[:] = np.asarray(a, dtype=float).ravel(order="F")
        self._trigger()
        return [out.reshape(shape, order="F").copy() for out, shape in zip(self._out, self._shapes)]
