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
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None and not _whole_seconds(epoch):
        # NumPy reads it as it is imported and fails with a traceback on anything else
        print(
            "truck-suspension: error: SOURCE_DATE_EPOCH must be whole seconds since 1970 "
            f"(digits only), got {epoch!r}; unset it or give a number",
            file=sys.stderr,
        )
        return 2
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


def _whole_seconds(text: str) -> bool:
    """Whether ``text`` is what NumPy's import reads as SOURCE_DATE_EPOCH: an int."""
    try:
        int(text)
    except ValueError:
        return False
    return True


def _interrupted_while_loading(signum, frame) -> None:
    print("interrupted", file=sys.stderr, flush=True)
    os._exit(130)


__all__ = ["main"]
