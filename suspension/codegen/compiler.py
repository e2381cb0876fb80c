"""Finding and running the system C compiler.

The compiler is looked for as ``$CC``, then ``cc``, ``gcc`` and ``clang`` on
the PATH.  Not finding one, or a compilation that fails, is a one-line error
(:class:`CompilerNotFound`, :class:`CompilationFailed`), never a traceback of
a subprocess call.
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
from collections.abc import Sequence
from pathlib import Path

#: Compilers tried after ``$CC``, in order.
CANDIDATES = ("cc", "gcc", "clang")
#: Flags of every compilation: optimised, strict IEEE arithmetic (no fused
#: multiply-add contraction), so the C agrees with CasADi's own evaluation.
CFLAGS = ("-O2", "-ffp-contract=off", "-std=c99", "-Wall")


class CompilerNotFound(RuntimeError):
    """No C compiler on this machine."""

    def __str__(self) -> str:
        return f"CompilerNotFound: {self.args[0]}"


class CompilationFailed(RuntimeError):
    """The C compiler refused the sources (the first lines of its messages are kept)."""

    def __str__(self) -> str:
        return f"CompilationFailed: {self.args[0]}"


def find_compiler() -> list[str]:
    """The command of the C compiler to use (``$CC`` split into words, or the first found).

    Raises
    ------
    CompilerNotFound
        When ``$CC`` is set but not an executable, or, without ``$CC``, when
        none of :data:`CANDIDATES` is.
    """
    tried = []
    cc = os.environ.get("CC", "").strip()
    if cc:
        words = shlex.split(cc)
        if shutil.which(words[0]):
            return words
        # a compiler asked for by name is not silently replaced by another
        raise CompilerNotFound(
            f"no C compiler found: $CC={cc} is not an executable; set CC to a C "
            f"compiler's path, or unset it to use the first of {', '.join(CANDIDATES)}"
        )
    tried.append("$CC (unset)")
    for name in CANDIDATES:
        tried.append(name)
        if shutil.which(name):
            return [name]
    raise CompilerNotFound(
        f"no C compiler found (looked for {', '.join(tried)}); install one "
        "(e.g. 'apt install gcc') or set CC to its path"
    )


def compile_c(
    sources: Sequence[str | Path],
    output: str | Path,
    *,
    shared: bool = False,
    include_dirs: Sequence[str | Path] = (),
    extra_flags: Sequence[str] = (),
    timeout: float = 300.0,
) -> list[str]:
    """Compile and link C ``sources`` into ``output`` (an executable or a shared library).

    Returns the command that ran (for documentation and error messages).

    Raises
    ------
    CompilerNotFound
        See :func:`find_compiler`.
    CompilationFailed
        When the compiler exits with an error; the message holds its first lines.
    KeyboardInterrupt
        When Ctrl-C stopped the compiler: an interrupt, not a failed compilation.
    """
    command = [*find_compiler(), *CFLAGS]
    if shared:
        command += ["-shared", "-fPIC"]
    command += [f"-I{d}" for d in include_dirs]
    command += [*extra_flags, *(str(s) for s in sources), "-o", str(output), "-lm"]
    try:
        proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CompilationFailed(f"{shlex.join(command)}: {exc}") from None
    if proc.returncode == -signal.SIGINT:  # Ctrl-C reached the compiler: an interrupt
        raise KeyboardInterrupt(f"{command[0]} interrupted while compiling {Path(sources[0]).name}")
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        detail = " | ".join(lines[:3]) if lines else f"exit status {proc.returncode}"
        raise CompilationFailed(f"{command[0]} failed on {Path(sources[0]).name}: {detail}")
    return command
