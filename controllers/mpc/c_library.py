"""Generated C for the MPC's CasADi functions, compiled once and cached on disk.

:func:`build_library` writes C for a set of CasADi functions with CasADi's
``CodeGenerator``, compiles it into a shared library with the system C
compiler (:mod:`suspension.codegen.compiler`) and keeps it under
:func:`cache_dir`, named by the SHA-256 of the generated source, CasADi's
version, the compiler command and its flags.  The source holds every number
of the model, the settings and the scaling, so a changed model or setting is
a new build and the same ones reuse it.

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

import hashlib
import os
import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from suspension import file_digests
from suspension.codegen.compiler import CompilationFailed, compile_c, find_compiler

#: Environment variable that overrides the cache folder of compiled MPCs.
CACHE_ENV = "TRUCK_SUSPENSION_CACHE"
#: Builds (compilations) done by this process: a cached construction adds none.
BUILDS = {"count": 0}
#: The shared libraries of the QP solvers in the casadi wheel, by ``conic`` plugin.
SOLVER_LIBRARIES = {"hpipm": ["-lhpipm", "-lblasfeo"], "osqp": ["-losqp"], "qrqp": []}

_CASADI_DIR = Path(ca.__file__).parent
#: The first option CasADi assigns in each generated HPIPM block, and the mode it sets.
_HPIPM_FIRST = re.compile(r"^(?P<indent>[ \t]*)(?P<var>[\w.>-]+)\.hpipm_options\.mu0 = ", re.M)
_HPIPM_MODE = r"{var}\.hpipm_options\.mode = (\d+);"


class CacheUnavailable(OSError):
    """The cache folder cannot be made or written (the caller falls back to the Python path)."""


def cache_dir() -> Path:
    """The folder of compiled MPC libraries.

    ``$TRUCK_SUSPENSION_CACHE`` if set, else ``$XDG_CACHE_HOME/truck-suspension/mpc``,
    else ``~/.cache/truck-suspension/mpc``.
    """
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or str(Path.home() / ".cache")
    return Path(base).expanduser() / "truck-suspension" / "mpc"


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


@dataclass(frozen=True)
class BuildInfo:
    """How a compiled MPC library came to be.

    Attributes
    ----------
    path : Path
        The shared library.
    cached : bool
        True if it was found in the cache (no compilation in this construction).
    build_s : float
        Seconds to generate the C and compile it (0 when cached: see ``codegen_s``).
    codegen_s : float
        Seconds to build the graph and generate its C (every construction).
    """

    path: Path
    cached: bool
    build_s: float
    codegen_s: float


def build_library(
    functions: list[ca.Function], stem: str, flags: list[str], directory: Path | None = None
) -> BuildInfo:
    """Generate C for ``functions``, compile it into a cached shared library; how it went.

    The library is ``{stem}_{key}.so`` under ``directory`` (default
    :func:`cache_dir`), ``key`` the SHA-256 of the source, CasADi's version,
    the compiler and ``flags``: an existing one is reused, not rebuilt, if its
    size and SHA-256 are the ones recorded beside it when it was built
    (``.so.sha256``).  One that does not match (truncated, corrupted, or never
    finished) is built again with a
    :class:`~suspension.file_digests.DamagedFileWarning`: loading a truncated
    library would end the process with a bus error.

    Raises
    ------
    CompilerNotFound
        Without a C compiler (the caller falls back to the Python path).
    CompilationFailed
        When the compiler refuses the generated source.
    """
    compiler = find_compiler()
    tic = time.perf_counter()
    gen = ca.CodeGenerator(f"{stem}_src.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    source = with_hpipm_defaults(gen.dump())
    key_text = "\n".join([source, ca.__version__, " ".join(compiler), *flags])
    key = hashlib.sha256(key_text.encode()).hexdigest()[:20]
    folder = Path(directory) if directory is not None else cache_dir()
    library = folder / f"{stem}_{key}.so"
    codegen_s = time.perf_counter() - tic
    cached = library.exists()
    if cached and (why := file_digests.problem(library)) is not None:
        warnings.warn(
            f"compiled-MPC cache entry {library} failed its check ({why}): building it again",
            file_digests.DamagedFileWarning,
            stacklevel=2,
        )
        file_digests.remove_with_record(library)
        cached = False
    if not cached:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _compile(source, folder, f"{stem}_{key}.{os.getpid()}", library, flags)
        except OSError as exc:
            raise CacheUnavailable(
                f"cannot write the compiled-MPC cache {folder} ({exc.strerror or exc}); "
                f"set ${CACHE_ENV} to a writable folder"
            ) from None
        BUILDS["count"] += 1
    build_s = 0.0 if cached else time.perf_counter() - tic
    return BuildInfo(library, cached, build_s, codegen_s)


def build_and_load(
    functions: list[ca.Function], stem: str, flags: list[str], directory: Path | None = None
) -> tuple[BuildInfo, list[ca.Function]]:
    """:func:`build_library`, then the compiled ``functions`` loaded from it.

    A cached library that does not load (a damaged or truncated file) is
    removed and built again, once.
    """
    info = build_library(functions, stem, flags, directory)
    try:
        return info, [ca.external(f.name(), str(info.path)) for f in functions]
    except RuntimeError:
        if not info.cached:
            raise
    info.path.unlink(missing_ok=True)
    info = build_library(functions, stem, flags, directory)
    return info, [ca.external(f.name(), str(info.path)) for f in functions]


def _compile(source: str, folder: Path, stem: str, library: Path, flags: list[str]) -> None:
    """Compile ``source`` into ``library`` through a file no other process sees half-written."""
    c_file, partial = folder / f"{stem}.c", folder / f"{stem}.so"
    c_file.write_text(source)
    try:
        compile_c(
            [c_file],
            partial,
            shared=True,
            include_dirs=[_CASADI_DIR / "include"],
            extra_flags=flags,
        )
        digest = file_digests.Digest.of_file(partial)
        os.replace(partial, library)  # atomic: a concurrent build never sees half a file
        file_digests.write_record(library, digest)  # after the file: no record, not finished
    finally:
        c_file.unlink(missing_ok=True)
        partial.unlink(missing_ok=True)
