"""Small study files for the tests: a header, then [run], [axes] and [sampling] tables."""

from __future__ import annotations

from pathlib import Path

#: The tables every tiny study starts with.
STUDY_HEAD = 'scenario = "iso-c-20"\ncontrollers = ["passive"]\n'


def study_text(
    axes: str | None = '"road.seed" = [0]',
    run: str | None = "duration = 1.0",
    sampling: str | None = None,
    head: str = STUDY_HEAD,
) -> str:
    """A tiny study file: ``head``, then [run], [axes] and [sampling] with these lines."""
    text = head
    if run is not None:
        text += f"[run]\n{run}\n"
    if axes is not None:
        text += f"[axes]\n{axes}\n"
    if sampling is not None:
        text += f"[sampling]\n{sampling}\n"
    return text


def write_study(tmp_path: Path, contents: str | bytes) -> Path:
    """``contents`` as ``bad.toml`` in ``tmp_path`` ("{tmp}" replaced by that folder)."""
    path = tmp_path / "bad.toml"
    if isinstance(contents, bytes):
        path.write_bytes(contents)
    else:
        path.write_text(contents.replace("{tmp}", str(tmp_path)), encoding="utf-8")
    return path
