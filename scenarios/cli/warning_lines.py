"""A command's warnings as its own lines: said once each, in its notes and ``--json``."""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator


@contextlib.contextmanager
def said_warnings(*told_elsewhere: type[Warning]) -> Iterator[list[str]]:
    """The warnings the work inside gives, each once as one line (a list filled on leaving):
    a command says them in its notes and in ``--json``'s warnings, not as Python's
    warning lines.  ``told_elsewhere``: kinds the command reports its own way."""
    said: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", DeprecationWarning)
        for kind in told_elsewhere:
            warnings.simplefilter("ignore", kind)
        yield said
    said.extend(dict.fromkeys(" ".join(str(w.message).split()) for w in caught))
