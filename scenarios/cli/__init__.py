"""The ``truck-suspension`` command line: :mod:`~scenarios.cli.parser` parses,
:mod:`~scenarios.cli.commands` (and the study and tune commands) do the work."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``truck-suspension``: :func:`scenarios.cli.parser.main`, loaded here
    so that a Ctrl-C while Python loads NumPy, SciPy and CasADi is one line, not a
    traceback."""
    # nothing to keep while the modules load: a Ctrl-C then ends the process at once
    # (a KeyboardInterrupt inside an extension module's import is not always caught)
    if threading.current_thread() is not threading.main_thread():  # no signals there
        from scenarios.cli.parser import main as run

        return run(argv)
    previous = signal.signal(signal.SIGINT, _interrupted_while_loading)
    try:
        from scenarios.cli.parser import main as run
    finally:
        signal.signal(signal.SIGINT, previous)
    return run(argv)


def _interrupted_while_loading(signum, frame) -> None:
    print("interrupted", file=sys.stderr, flush=True)
    os._exit(130)


__all__ = ["main"]
