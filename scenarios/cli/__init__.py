"""The ``truck-suspension`` command line: :mod:`~scenarios.cli.parser` parses,
:mod:`~scenarios.cli.commands` (and the study and tune commands) do the work."""

from scenarios.cli.parser import main

__all__ = ["main"]
