"""The compiled linear loop's shared library: CasADi's C of the sample function and a driver.

The driver calls the sample function
(:func:`suspension.simulation.linear_loop.sample_function`) once per sample
from the state the last one left, and stops at a command that is not
finite.  The library is built and cached by
:mod:`suspension.codegen.library_cache` (kind ``"loops"``) and loaded with
ctypes; without a C compiler :func:`load` says so once and returns None.
"""

from __future__ import annotations

import ctypes

import casadi as ca

from suspension.codegen import library_cache
from suspension.codegen.compiler import CompilationFailed, CompilerNotFound
from suspension.truck.model import TruckModel

#: The library's flags (:data:`~suspension.codegen.library_cache.PLAIN_FLAGS`).
FLAGS = library_cache.PLAIN_FLAGS
#: Loaded libraries: {(model id, layout): (the run function, the sample function)}.
_LIBRARIES: dict = {}

#: The driver: every sample from the state the last one left, stopping at a command
#: that is not finite.  Sizes are filled in per layout.
_DRIVER = """
/* n samples of closed_loop_sample; 0, or k + 1 when sample k's command is not finite,
   or -(k + 1) when the function failed at sample k */
int closed_loop_run(casadi_int n, casadi_real* s, const casadi_real* U, const casadi_real* z,
                    const casadi_real* P, casadi_real* X, casadi_real* command, casadi_real* y,
                    casadi_real* law_states, casadi_real* signals, casadi_real* s_next,
                    casadi_real* w, casadi_int* iw) {{
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_int k, i;
  for (k = 0; k < n; ++k) {{
    for (i = 0; i < {n_c}; ++i) law_states[k * {n_c} + i] = s[{n_x} + i];
    arg[0] = s; arg[1] = U + k * {u_stride}; arg[2] = z + k * {ny}; arg[3] = P;
    res[0] = s_next; res[1] = X + k * {x_stride}; res[2] = command + k * {n_a};
    res[3] = y + k * {ny}; res[4] = signals + k * {k_stride};
    if (closed_loop_sample(arg, res, iw, w, 0)) return -(int) (k + 1);
    for (i = 0; i < {n_s}; ++i) s[i] = s_next[i];
    for (i = 0; i < {n_a}; ++i) if (!isfinite(command[k * {n_a} + i])) return (int) (k + 1);
  }}
  return 0;
}}
"""


def _source(fn: ca.Function, model: TruckModel, layout) -> str:
    nq, n_a, ny = len(model.state_space_indices), model.n_a, len(layout.measurements)
    n_x = 2 * nq + (n_a if layout.actuator is not None else 0)
    driver = _DRIVER.format(
        sz_arg=fn.sz_arg(),
        sz_res=fn.sz_res(),
        n_c=layout.n_c,
        n_x=n_x,
        u_stride=model.n_road * 2 * layout.hold * layout.substeps,
        ny=ny,
        x_stride=n_x * layout.hold,
        n_a=n_a,
        n_s=fn.nnz_in(0),
        k_stride=fn.nnz_out(4),
    )
    return library_cache.generated_source([fn], "closed_loop") + driver


def load(model: TruckModel, layout, fn: ca.Function):
    """The loaded library of ``layout``'s run, or None (no compiler, a failed build)."""
    key = (id(model), layout)
    if key in _LIBRARIES and _LIBRARIES[key][1] is fn:
        return _LIBRARIES[key][0]
    try:
        _, lib = library_cache.build_and_load(
            lambda: library_cache.build_library(
                _source(fn, model, layout), "closed_loop", FLAGS, kind="loops"
            ),
            lambda path: ctypes.CDLL(str(path)),
        )
    except (CompilerNotFound, CompilationFailed, library_cache.CacheUnavailable) as exc:
        library_cache.say_not_compiled("the linear closed loop", exc, stacklevel=4)
        return None
    run = lib.closed_loop_run
    run.restype = ctypes.c_int
    _LIBRARIES[key] = (run, fn)
    return run
