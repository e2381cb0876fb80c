"""Argument types the command line's parsers share.

Each parses the text of an option and checks the value with
:mod:`suspension.validation`; argparse puts the option's name before the
one-line error, e.g. ``argument --speed: must be a finite number > 0, got -3``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from suspension.validation import InvalidValue, check_integer, check_positive


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0, else a one-line error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    try:
        return check_positive("value", value)
    except InvalidValue as exc:
        raise argparse.ArgumentTypeError(f"must be {exc.rule}, got {text}") from None


def integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum``, else a one-line error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None  # refused below, the text quoted
        try:
            return check_integer("value", value, low=minimum)
        except InvalidValue as exc:
            shown = repr(text) if value is None else text
            raise argparse.ArgumentTypeError(f"must be {exc.rule}, got {shown}") from None

    return parse
