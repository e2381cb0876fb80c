"""The ``truck-suspension`` command line: :mod:`~scenarios.cli.parser` parses,
:mod:`~scenarios.cli.commands` (and the study and tune commands) do the work."""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``truck-suspension``: :func:`scenarios.cli.parser.main`, loaded here
    so that a Ctrl-C while Python loads NumPy, SciPy and CasADi is one line, not a
    traceback."""
    try:
        from scenarios.cli.parser import main as run
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return run(argv)


__all__ = ["main"]
