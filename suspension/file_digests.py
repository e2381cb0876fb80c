"""Size and SHA-256 of a file kept for later use, recorded when written, checked before use.

A cache entry or a kept result is only as good as its bytes: a truncated
shared library loaded with ``dlopen`` ends the process with a bus error, a
truncated Parquet file fails with the reader's own message, and a flipped
byte in one may go unnoticed.  Whoever writes such a file records its
:class:`Digest`; whoever reads it checks it first (:func:`problem`) and makes
the file again if it is damaged, saying so once (:class:`DamagedFileWarning`).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

#: Why a file without a recorded digest is not used.
NO_RECORD = "no record of its size and checksum: an older version's, or cut short"


class DamagedFileWarning(UserWarning):
    """A kept file failed its size or checksum check and is made again."""


@dataclass(frozen=True)
class Digest:
    """A file's size (bytes) and SHA-256 (hex)."""

    size: int
    sha256: str

    @classmethod
    def of_bytes(cls, data: bytes) -> Digest:
        return cls(len(data), hashlib.sha256(data).hexdigest())

    @classmethod
    def of_file(cls, path: str | Path) -> Digest:
        return cls.of_bytes(Path(path).read_bytes())

    def problem_with(self, data: bytes) -> str | None:
        """Why ``data`` is not the recorded file, or None if it is."""
        if len(data) != self.size:
            return f"{len(data)} bytes where {self.size} were written"
        if hashlib.sha256(data).hexdigest() != self.sha256:
            return "its checksum differs from the one recorded when it was written"
        return None


def record_path(path: str | Path) -> Path:
    """The file beside ``path`` that holds its digest: ``<name>.sha256``."""
    path = Path(path)
    return path.with_name(path.name + ".sha256")


def write_record(path: str | Path, digest: Digest | None = None) -> Digest:
    """Record ``path``'s digest (measured if not given) beside it, atomically."""
    digest = Digest.of_file(path) if digest is None else digest
    record = record_path(path)
    partial = record.with_name(f".{record.name}.{os.getpid()}")
    partial.write_text(json.dumps({"size": digest.size, "sha256": digest.sha256}) + "\n")
    os.replace(partial, record)
    return digest


def read_record(path: str | Path) -> Digest | None:
    """The digest recorded beside ``path``, or None if there is none readable."""
    try:
        data = json.loads(record_path(path).read_text())
        return Digest(int(data["size"]), str(data["sha256"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def problem(path: str | Path) -> str | None:
    """Why the file at ``path`` is not the one recorded beside it, or None if it is.

    A file without a readable record counts as damaged: it was not finished
    (the record is written after the file).
    """
    recorded = read_record(path)
    if recorded is None:
        return NO_RECORD
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        return f"it cannot be read ({exc.strerror or exc})"
    return recorded.problem_with(data)


def remove_with_record(path: str | Path) -> None:
    """Remove ``path`` and its record, whichever exist."""
    Path(path).unlink(missing_ok=True)
    record_path(path).unlink(missing_ok=True)
