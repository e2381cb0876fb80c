"""Generated C for the MPC's CasADi functions, compiled once and cached on disk.

:func:`build_library` writes C for a set of CasADi functions with CasADi's
``CodeGenerator``, fixes CasADi's HPIPM call (below) and compiles and caches
it through :mod:`suspension.codegen.library_cache`, under
:func:`cache_dir` (``~/.cache/truck-suspension/mpc``).

CasADi 3.8.2's generated HPIPM call leaves five fields of HPIPM's
``d_ocp_qp_ipm_arg`` unset (``dual_gap_max``, ``lam0_min``, ``t0_min``,
``t0_init``, ``update_fact_exit``): a stack struct, so they hold whatever the
stack held, and the solve converges, fails or stops at the iteration limit
by chance.  :func:`with_hpipm_defaults` fills the struct with HPIPM's own
defaults for the mode first (``d_ocp_qp_ipm_arg_set_default``, what the
interpreted plugin does) and lets the generated assignments override them:
the generated solver then returns the interpreted one's solution to the
last bit (tested).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import casadi as ca

from suspension.codegen import library_cache
from suspension.codegen.compiler import CompilationFailed
from suspension.codegen.library_cache import BuildInfo

# the cache's names, as the MPC's modules and their tests have always read them
BUILDS, CACHE_ENV, CacheUnavailable = (
    library_cache.BUILDS,
    library_cache.CACHE_ENV,
    library_cache.CacheUnavailable,
)

#: The shared libraries of the QP solvers in the casadi wheel, by ``conic`` plugin.
SOLVER_LIBRARIES = {"hpipm": ["-lhpipm", "-lblasfeo"], "osqp": ["-losqp"], "qrqp": []}

_CASADI_DIR = library_cache.CASADI_DIR
#: The first option CasADi assigns in each generated HPIPM block, and the mode it sets.
_HPIPM_FIRST = re.compile(r"^(?P<indent>[ \t]*)(?P<var>[\w.>-]+)\.hpipm_options\.mu0 = ", re.M)
_HPIPM_MODE = r"{var}\.hpipm_options\.mode = (\d+);"


def cache_dir() -> Path:
    """The folder of compiled MPC libraries (:func:`suspension.codegen.library_cache.cache_dir`)."""
    return library_cache.cache_dir("mpc")


def link_flags(qp_solver: str | None, optimisation: str = "-O2") -> list[str]:
    """Compiler flags of a library: ``qp_solver``'s library from the casadi wheel, if any."""
    libs = [] if qp_solver is None else SOLVER_LIBRARIES[qp_solver]
    return [
        "-Wl,--no-as-needed",
        f"-L{_CASADI_DIR}",
        f"-Wl,-rpath,{_CASADI_DIR}",
        *libs,
        optimisation,
        "-Wno-unused-variable",
        "-Wno-unused-but-set-variable",
    ]


def with_hpipm_defaults(source: str) -> str:
    """``source`` with HPIPM's defaults set before each generated option block.

    Raises
    ------
    CompilationFailed
        If the source calls HPIPM but its option blocks are not where CasADi
        3.8 writes them (another CasADi: the fix would not apply).
    """
    if "d_ocp_qp_ipm_solve" not in source:
        return source
    out, last = [], 0
    for match in _HPIPM_FIRST.finditer(source):
        var = match["var"]
        mode = re.compile(_HPIPM_MODE.format(var=re.escape(var))).search(source, match.end())
        if mode is None:
            break
        indent = match["indent"]
        out += [
            source[last : match.start()],
            f"{indent}/* HPIPM's defaults first: CasADi leaves some fields unset */\n",
            f"{indent}d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) {mode[1]}, "
            f"&{var}.hpipm_options);\n",
        ]
        last = match.start()
    if not out:
        raise CompilationFailed(
            "generated HPIPM code without the option block CasADi 3.8 writes: "
            f"cannot set HPIPM's defaults (CasADi {ca.__version__})"
        )
    return "".join(out) + source[last:]


def build_library(
    functions: list[ca.Function], stem: str, flags: list[str], directory: Path | None = None
) -> BuildInfo:
    """Generate C for ``functions`` (HPIPM's defaults set), compile it into a cached library.

    See :func:`suspension.codegen.library_cache.build_library` for the cache
    and what it raises.
    """
    tic = time.perf_counter()
    source = with_hpipm_defaults(library_cache.generated_source(functions, stem))
    return library_cache.build_library(source, stem, flags, directory, kind="mpc", started=tic)


def build_and_load(
    functions: list[ca.Function], stem: str, flags: list[str], directory: Path | None = None
) -> tuple[BuildInfo, list[ca.Function]]:
    """:func:`build_library`, then the compiled ``functions`` loaded from it.

    A cached library that does not load (a damaged or truncated file) is
    removed and built again, once.
    """
    return library_cache.build_and_load(
        lambda: build_library(functions, stem, flags, directory),
        lambda path: [ca.external(f.name(), str(path)) for f in functions],
    )
