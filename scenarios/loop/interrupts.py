"""Ctrl-C during long work: stop at the next safe point, keep what is finished.

While an :class:`InterruptGuard` is active, the first SIGINT only sets a
flag; the closed-loop runner looks at it once per controller sample (never
inside CasADi or SUNDIALS, whose C code must not be torn apart) and stops
there with a KeyboardInterrupt.  A second Ctrl-C interrupts at once.
"""

from __future__ import annotations

import signal
import threading


class InterruptGuard:
    """Defer SIGINT to safe points (see the module docstring)."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = None

    def __enter__(self) -> InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def _handle(self, signum, frame) -> None:
        if self.requested:  # the second Ctrl-C: no more waiting
            raise KeyboardInterrupt
        self.requested = True

    def check(self) -> None:
        """Raise KeyboardInterrupt here if Ctrl-C was pressed."""
        if self.requested:
            raise KeyboardInterrupt
