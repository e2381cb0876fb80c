"""The one check of a refusal: bad input is refused at once, in one line that says why.

Every bad-input table of the suite runs its rows through these two:

* :func:`assert_refuses` for the Python API: the call raises the exception type of the
  row, with a one-line message naming every fragment;
* :func:`assert_cli_refuses` for the command line: ``main(argv)`` ends with exit status 2
  (not a traceback), and stderr holds one error line, besides argparse's usage block,
  naming every fragment.

Both fail a refusal that comes only after a long computation (``FAST`` seconds).
``fragments`` is a string or a tuple of strings; ``{tmp}`` in a fragment or an argument
stands for the test's temporary folder, where :func:`make_paths` puts what the path
cases point at.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
from cli_run import error_lines, run_cli

#: Seconds within which a bad input must be refused (no long computation first).
FAST = 5.0
#: The tighter bound of the study and closed-loop-engine tables: arithmetic, no runs.
FAST_STUDY = 3.0

#: A tiny valid study (one controller, one point, 1 s), for the options of ``study``.
OK_STUDY = (
    'scenario = "iso-c-20"\ncontrollers = ["passive"]\n'
    '[run]\nduration = 1.0\n[axes]\n"road.seed" = [0]\n'
)


def fragments_of(fragments, tmp: Path | None = None) -> tuple[str, ...]:
    """``fragments`` as a tuple of strings, ``{tmp}`` replaced by the folder ``tmp``."""
    items = (fragments,) if isinstance(fragments, str) else tuple(fragments)
    return items if tmp is None else tuple(f.replace("{tmp}", str(tmp)) for f in items)


def assert_refuses(
    call: Callable[[], object], error, fragments, *, tmp: Path | None = None, within=FAST
) -> str:
    """``call()`` raises ``error`` within ``within`` s, in one line naming every fragment.

    Returns the message.
    """
    start = time.perf_counter()
    with pytest.raises(error) as exc:
        call()
    seconds = time.perf_counter() - start
    message = str(exc.value)
    assert "\n" not in message, f"more than one line: {message!r}"
    for fragment in fragments_of(fragments, tmp):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert seconds < within, f"refused only after {seconds:.1f} s"
    return message


def assert_cli_refuses(
    argv: Sequence[str], fragments, capsys, tmp: Path | None = None, *, within=FAST
) -> str:
    """``main(argv)`` exits with status 2 within ``within`` s, one error line naming them.

    Returns the error line.
    """
    if tmp is not None:
        argv = [a.replace("{tmp}", str(tmp)) for a in argv]
    code, raised, seconds = run_cli(list(argv))
    err = capsys.readouterr().err
    assert not raised, f"traceback instead of exit 2: {raised}\nstderr: {err!r}"
    assert code == 2, f"exit status {code!r}, stderr: {err!r}"
    assert "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1, f"expected one error line on stderr, got {lines!r}"
    for fragment in fragments_of(fragments, tmp):
        assert fragment in lines[0], f"{fragment!r} not named in {lines[0]!r}"
    assert seconds < within, f"refused only after {seconds:.1f} s"
    return lines[0]


def make_paths(tmp: Path) -> None:
    """What the path cases point at: a file, folders (some with file-like names), a study."""
    (tmp / "a_file").write_text("not a folder\n")
    for name in ("a_folder", "folder.mat", "folder.png", "folder.csv"):
        (tmp / name).mkdir()
    (tmp / "ok.toml").write_text(OK_STUDY, encoding="utf-8")
