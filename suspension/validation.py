"""The one validation module: every argument checked the same way, with the same error.

Every physical number the toolkit takes — a bandwidth, a latency, a noise
level, a look-ahead — is refused the same way when it is not a finite real
number in its range: a ValueError (:class:`InvalidValue`) naming the
parameter, the range and the unit, e.g. ``latency must be a finite number
>= 0 s, got -1``.  Integers and flags are checked the same way.  Booleans
are not numbers here.
"""

from __future__ import annotations

import math
import numbers


class InvalidValue(ValueError):
    """A value a check refused: ``<name> must be <rule>, got <value>``.

    Parameters
    ----------
    name : str
        The parameter, as the caller knows it.
    rule : str
        What the value must be, e.g. ``"a finite number > 0 s"``.
    value : object
        The value refused.
    """

    def __init__(self, name: str, rule: str, value: object) -> None:
        super().__init__(f"{name} must be {rule}, got {value!r}")
        self.name, self.rule, self.value = name, rule, value

    def __reduce__(self):
        return type(self), (self.name, self.rule, self.value)


def is_number(value) -> bool:
    """Whether ``value`` is a finite real number (and not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def is_integer(value) -> bool:
    """Whether ``value`` is an integer (a Python or NumPy one, not a bool)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_number(
    name: str,
    value,
    unit: str = "",
    *,
    low: float | None = None,
    open_low: bool = False,
    allow_none: bool = False,
) -> float | None:
    """``value`` as a float if it is a finite number (>= ``low``, or > with ``open_low``).

    Parameters
    ----------
    name : str
        The parameter, named in the error.
    value : object
        The value to check.
    unit : str
        Unit shown after the range, e.g. ``"s"``.
    low : float, optional
        Least value allowed; None: any finite number.
    open_low : bool
        Refuse ``low`` itself (``> low`` instead of ``>= low``).
    allow_none : bool
        Let ``None`` pass through (and return None).

    Returns
    -------
    float or None

    Raises
    ------
    InvalidValue
        A ValueError such as ``latency must be a finite number >= 0 s, got -1``.
    """
    if value is None and allow_none:
        return None
    ok = is_number(value) and (low is None or (value > low if open_low else value >= low))
    if not ok:
        relation = "" if low is None else f" {'>' if open_low else '>='} {low:g}"
        unit = f" {unit}" if unit else ""
        extra = " or None" if allow_none else ""
        raise InvalidValue(name, f"a finite number{relation}{unit}{extra}", value)
    return float(value)


def check_positive(
    name: str, value, unit: str = "", *, allow_zero: bool = False, allow_none: bool = False
) -> float | None:
    """``value`` as a float if it is a finite number > 0 (>= 0 with ``allow_zero``).

    Parameters
    ----------
    name, value, unit, allow_none
        As for :func:`check_number`.
    allow_zero : bool
        Accept 0 as well.

    Returns
    -------
    float or None

    Raises
    ------
    InvalidValue
        E.g. ``speed must be a finite number > 0 m/s, got -5``.
    """
    return check_number(name, value, unit, low=0.0, open_low=not allow_zero, allow_none=allow_none)


def check_integer(name: str, value, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int if it is an integer (not a bool) in ``[low, high]``.

    Parameters
    ----------
    name : str
        The parameter, named in the error.
    value : object
        The value to check (a Python or NumPy integer).
    low, high : int, optional
        Least and greatest values allowed; None: no bound.

    Returns
    -------
    int

    Raises
    ------
    InvalidValue
        E.g. ``horizon must be an integer >= 2, got 1`` or ``degree must be an
        integer from 1 to 4, got 5``.
    """
    if not (
        is_integer(value) and (low is None or value >= low) and (high is None or value <= high)
    ):
        if low is not None and high is not None:
            rule = f"an integer from {low} to {high}"
        elif low is not None or high is not None:
            rule = f"an integer >= {low}" if high is None else f"an integer <= {high}"
        else:
            rule = "an integer"
        raise InvalidValue(name, rule, value)
    return int(value)


def check_bool(name: str, value) -> bool:
    """``value`` if it is True or False, else an :class:`InvalidValue` naming ``name``."""
    if not isinstance(value, bool):
        raise InvalidValue(name, "True or False", value)
    return value


def check_sample_time(sample_time, name: str = "sample_time") -> float:
    """``sample_time`` as a float if it is a finite number > 0 s, else a ValueError."""
    return check_positive(name, sample_time, "s")


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int if it is an integer >= 0 (not a bool), else a ValueError."""
    return check_integer(name, seed, low=0)
