"""Checks of the files and folders a run will write, made before any computing.

A path that cannot be written is refused up front — its folder missing, a
folder where a file should be (or the reverse), no permission — with a
message that names it, instead of a traceback after minutes of work.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

#: File types a plot can be written as (matplotlib's raster and vector formats).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".tif", ".tiff", ".webp")


class OutputPathError(ValueError):
    """A file or folder that cannot be written, and why."""


def _writable(folder: Path) -> bool:
    """Whether a file can be made in ``folder``: permission bits, then a real try.

    ``os.access`` says yes to root everywhere, on a read-only file system (``/proc``)
    too, where the work would run and only its writing fail; an empty file made and
    removed at once says what the write will meet.
    """
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".truck-write-check-")
    except OSError:
        return False
    os.close(handle)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return True


def check_output_file(
    path: str | Path,
    what: str = "output file",
    suffix: str | None = None,
    suffixes: tuple[str, ...] | None = None,
) -> Path:
    """``path`` as a Path if a file can be written there; else an OutputPathError.

    ``suffix`` (e.g. ``".mat"``), or one of ``suffixes``, is required when given.
    """
    if not str(path).strip():
        raise OutputPathError(f"{what}: an empty path cannot be written")
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise OutputPathError(f"{what} {str(path)!r} must end in {suffix}")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise OutputPathError(f"{what} {str(path)!r} must end in one of {', '.join(suffixes)}")
    if path.is_dir():
        raise OutputPathError(f"{what} {str(path)!r} is a folder, not a file")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        why = "is a file, not a folder" if folder.exists() else "does not exist"
        raise OutputPathError(f"{what} {str(path)!r}: the folder {str(folder)!r} {why}")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(f"{what} {str(path)!r} exists and is not writable")
    if not _writable(folder):
        raise OutputPathError(f"{what} {str(path)!r}: the folder {str(folder)!r} is not writable")
    return path


def check_output_folder(path: str | Path, what: str = "output folder") -> Path:
    """``path`` as a Path if a folder can be written (or created) there; else an error."""
    if not str(path).strip():
        raise OutputPathError(f"{what}: an empty path cannot be written")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{what} {str(path)!r} is a file, not a folder")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputPathError(f"{what} {str(path)!r}: {str(existing)!r} is a file, not a folder")
    if not _writable(existing):
        raise OutputPathError(f"{what} {str(path)!r}: the folder {str(existing)!r} is not writable")
    return path


def check_plot_file(path: str | Path, what: str = "plot file") -> Path:
    """:func:`check_output_file` for a figure: its suffix must be a plot format."""
    return check_output_file(path, what, suffixes=PLOT_SUFFIXES)


@contextlib.contextmanager
def whole_file(path: str | Path) -> Iterator[Path]:
    """The path to write ``path``'s new content to: it holds all of it, or ``path`` is
    left as it was.

    The content goes to a hidden file beside ``path`` and replaces it by an
    atomic rename once written, so a full disk or an interrupt never leaves
    half a file (nor destroys the older one).  A path that exists and is no
    regular file (``/dev/stdout``, a pipe) is written directly.  An OSError
    in the block is raised again naming ``path``.
    """
    path = Path(path)
    direct = path.exists() and not path.is_file()
    partial = path if direct else path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        yield partial
        if not direct:
            os.replace(partial, path)
    except OSError as exc:  # named by the file the user asked for, not the hidden one
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    finally:
        if not direct:
            partial.unlink(missing_ok=True)


def cannot_write(exc: OSError, option: str = "", fallback: str | Path = "") -> str:
    """The one line for a file that could not be written:
    ``cannot write [option] FILE: reason`` (``fallback`` names it if the error does not)."""
    name = exc.filename if exc.filename is not None else fallback
    where = "".join(f" {p}" for p in (option, name) if str(p))
    return f"cannot write{where}: {exc.strerror or exc}"
