"""Generated C compiled once into a shared library and cached on disk.

:func:`build_library` compiles a C source (CasADi's ``CodeGenerator`` output,
with whatever the caller adds) into a shared library with the system C
compiler (:mod:`suspension.codegen.compiler`) and keeps it under
:func:`cache_dir`, named by the SHA-256 of the source, CasADi's version,
the compiler command and its flags.  The source holds every number it was
generated with, so a changed model or setting is a new build and the same
ones reuse it.  The MPC (:mod:`controllers.mpc.c_library`) and the compiled
closed loop (:mod:`suspension.simulation.linear_loop`) keep their libraries
here.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import threading
import time
import warnings
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import casadi as ca

from suspension import file_digests
from suspension.codegen.compiler import compile_c, find_compiler
from suspension.lru import LeastRecentlyUsed

#: Environment variable that overrides the folder of every compiled library.
CACHE_ENV = "TRUCK_SUSPENSION_CACHE"
#: Builds (compilations) done by this process: a cached construction adds none.
BUILDS = {"count": 0}
#: The casadi wheel's folder: its headers and the solver libraries it ships.
CASADI_DIR = Path(ca.__file__).parent


class CacheUnavailable(OSError):
    """The cache folder cannot be made or written (the caller falls back to another path)."""


def cache_dir(kind: str = "mpc") -> Path:
    """The folder of compiled libraries of one ``kind`` (``"mpc"``, ``"loops"``).

    ``$TRUCK_SUSPENSION_CACHE`` if set (every kind in it), else
    ``$XDG_CACHE_HOME/truck-suspension/<kind>``, else
    ``~/.cache/truck-suspension/<kind>``.
    """
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or str(Path.home() / ".cache")
    return Path(base).expanduser() / "truck-suspension" / kind


@dataclass(frozen=True)
class BuildInfo:
    """How a compiled library came to be.

    Attributes
    ----------
    path : Path
        The shared library.
    cached : bool
        True if it was found in the cache (no compilation in this construction).
    build_s : float
        Seconds to generate the C and compile it (0 when cached: see ``codegen_s``).
    codegen_s : float
        Seconds to build the graph and generate its C (0 when the library was kept
        loaded in this process: :func:`kept`).
    """

    path: Path
    cached: bool
    build_s: float
    codegen_s: float


#: Flags of a library of plain CasADi functions (no solver linked): -O1 compiles in
#: half the time of -O2 and runs as fast.
PLAIN_FLAGS = ["-O1", "-Wno-unused-variable", "-Wno-unused-but-set-variable"]


#: What could not be compiled, and why, as said once a process: {(what, reason)}.
_SAID: set[tuple[str, str]] = set()


def say_not_compiled(what: str, exc: Exception, stacklevel: int = 2) -> None:
    """Warn, once a process for each ``what`` and reason, that ``what`` runs in CasADi's
    virtual machine because its library could not be had (``exc``, first line)."""
    reason = (str(exc).splitlines() or [type(exc).__name__])[0]
    if (what, reason) in _SAID:  # every run or design would say the same
        return
    _SAID.add((what, reason))
    warnings.warn(
        f"{what} runs in CasADi's virtual machine, not compiled ({reason})",
        RuntimeWarning,
        stacklevel=stacklevel + 1,
    )


def generated_source(functions: list[ca.Function], stem: str) -> str:
    """CasADi's C for ``functions``, one translation unit without a header."""
    gen = ca.CodeGenerator(f"{stem}_src.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    return gen.dump()


def build_library(
    source: str,
    stem: str,
    flags: list[str],
    directory: Path | None = None,
    *,
    kind: str = "mpc",
    started: float | None = None,
) -> BuildInfo:
    """Compile C ``source`` into a cached shared library; how it went.

    The library is ``{stem}_{key}.so`` under ``directory`` (default
    :func:`cache_dir` of ``kind``), ``key`` the SHA-256 of the source,
    CasADi's version, the compiler and ``flags``: an existing one is reused,
    not rebuilt, if its size and SHA-256 are the ones recorded beside it when
    it was built (``.so.sha256``).  One that does not match (truncated,
    corrupted, or never finished) is built again with a
    :class:`~suspension.file_digests.DamagedFileWarning`: loading a truncated
    library would end the process with a bus error.  ``started`` is the
    ``perf_counter`` at which the caller began generating the source.

    Raises
    ------
    CompilerNotFound
        Without a C compiler (the caller falls back to another path).
    CompilationFailed
        When the compiler refuses the source.
    CacheUnavailable
        When the cache folder cannot be written.
    """
    compiler = find_compiler()
    tic = time.perf_counter() if started is None else started
    key_text = "\n".join([source, ca.__version__, " ".join(compiler), *flags])
    key = hashlib.sha256(key_text.encode()).hexdigest()[:20]
    folder = Path(directory) if directory is not None else cache_dir(kind)
    library = folder / f"{stem}_{key}.so"
    codegen_s = time.perf_counter() - tic
    cached = library.exists()
    if cached and (why := file_digests.problem(library)) is not None:
        warnings.warn(
            f"compiled-library cache entry {library} failed its check ({why}): building it again",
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
                f"cannot write the compiled-library cache {folder} ({exc.strerror or exc}); "
                f"set ${CACHE_ENV} to a writable folder"
            ) from None
        BUILDS["count"] += 1
    build_s = 0.0 if cached else time.perf_counter() - tic
    return BuildInfo(library, cached, build_s, codegen_s)


def build_and_load(build, load):
    """``build()`` (a :class:`BuildInfo`), then ``load(path)``: (info, what it loaded).

    A cached library that does not load (a damaged or truncated file) is
    removed and built again, once.
    """
    info = build()
    try:
        return info, load(info.path)
    except (RuntimeError, OSError):
        if not info.cached:
            raise
    info.path.unlink(missing_ok=True)
    info = build()
    return info, load(info.path)


T = TypeVar("T")
#: Libraries loaded by this process (:func:`kept`), by what their functions were made from.
_KEPT: LeastRecentlyUsed[tuple[tuple, tuple[BuildInfo, object]]] = LeastRecentlyUsed(32)
_KEPT_LOCK = threading.Lock()  # a worker's threads may build designs side by side


def kept(
    key: Hashable | None,
    load: Callable[[], tuple[BuildInfo, T]],
    *,
    kind: str,
    directory: Path | None = None,
) -> tuple[BuildInfo, T]:
    """``load()``, or what it gave before in this process for the same ``key``
    (its :class:`BuildInfo` then says cached, no time spent).

    ``load`` generates a library's source, builds or finds it and loads it
    (:func:`build_and_load`).  Generating the graph and the C only to hash them and
    find the library built already is most of a construction's cost (an MPC's step:
    0.45 s of 0.7 s); a ``key`` of everything the functions are made from (a
    truck's :attr:`~suspension.TruckModel.definition`, the settings) skips it.  The
    key is taken together with the compiler and the cache folder in use, and an
    entry whose file has changed on disk since it was loaded is loaded again.
    None: no key, ``load()`` every time.
    """
    if key is None:
        return load()
    folder = Path(directory) if directory is not None else cache_dir(kind)
    full = (key, tuple(find_compiler()), str(folder))
    with _KEPT_LOCK:
        stamp, result = _KEPT.get(full, (None, None))
        if result is not None and _stamp(result[0].path) == stamp:
            info, loaded = result
            return dataclasses.replace(info, cached=True, build_s=0.0, codegen_s=0.0), loaded
        _KEPT.pop(full)
    result = load()  # outside the lock: a build takes seconds
    with _KEPT_LOCK:
        _KEPT.put(full, (_stamp(result[0].path), result))
    return result


def _stamp(path: Path) -> tuple | None:
    """The file's identity on disk (None: gone)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def _compile(source: str, folder: Path, stem: str, library: Path, flags: list[str]) -> None:
    """Compile ``source`` into ``library`` through a file no other process sees half-written."""
    c_file, partial = folder / f"{stem}.c", folder / f"{stem}.so"
    c_file.write_text(source)
    try:
        compile_c(
            [c_file], partial, shared=True, include_dirs=[CASADI_DIR / "include"], extra_flags=flags
        )
        digest = file_digests.Digest.of_file(partial)
        os.replace(partial, library)  # atomic: a concurrent build never sees half a file
        file_digests.write_record(library, digest)  # after the file: no record, not finished
    finally:
        c_file.unlink(missing_ok=True)
        partial.unlink(missing_ok=True)
