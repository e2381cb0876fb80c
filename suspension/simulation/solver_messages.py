"""Around each SUNDIALS call: its printed messages captured, Ctrl-C told apart from failure.

SUNDIALS prints why it failed (at what time, with what step) to the C
streams; :func:`captured_output` keeps that text for the error message
instead of spraying it over the terminal.  :class:`InterruptMark` notes a
Ctrl-C that lands inside the integrator, so that the failure it causes is
reported as the interrupt it was.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import sys
import tempfile
import threading


@contextlib.contextmanager
def captured_output(log: io.StringIO):
    """Collect what SUNDIALS prints (C stderr/stdout) and CasADi prints (Python stdout).

    The integrator's own messages say at what time and step size it failed;
    they are kept for the error instead of being sprayed over the terminal.
    """
    if threading.current_thread() is not threading.main_thread():
        # the descriptors are the process's: swapping them from a thread would take
        # other threads' output; SUNDIALS' messages then go where they always go
        yield
        return
    saved = []
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(tmp.fileno(), fd)
                except OSError:  # no such descriptor (embedded interpreters)
                    pass
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                yield
        finally:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            tmp.seek(0)
            log.write(tmp.read().decode(errors="replace"))


class InterruptMark:
    """Notes a Ctrl-C while SUNDIALS runs (then interrupts as Python would).

    A KeyboardInterrupt raised inside CasADi's callbacks makes the integrator
    fail with IDA_RES_FAIL or similar; the mark lets the caller report it as
    the interrupt it was.
    """

    def __init__(self) -> None:
        self.seen = False
        self._previous = None

    def __enter__(self) -> InterruptMark:
        if threading.current_thread() is threading.main_thread():
            current = signal.getsignal(signal.SIGINT)
            if current is signal.default_int_handler:  # leave custom handlers alone
                self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)

    def _handle(self, signum, frame) -> None:
        self.seen = True
        raise KeyboardInterrupt
