"""The one check of a number argument, with the error every module gives.

Every physical number the toolkit takes — a bandwidth, a latency, a noise
level, a look-ahead — is refused the same way when it is not a finite real
number in its range: a ValueError naming the parameter, the range and the
unit.  Booleans are not numbers here.
"""

from __future__ import annotations

import math
import numbers


def is_number(value) -> bool:
    """Whether ``value`` is a finite real number (and not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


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

    ``None`` passes through with ``allow_none``.  Otherwise a ValueError such
    as ``latency must be a finite number >= 0 s, got -1``.
    """
    if value is None and allow_none:
        return None
    ok = is_number(value) and (low is None or (value > low if open_low else value >= low))
    if not ok:
        relation = "" if low is None else f" {'>' if open_low else '>='} {low:g}"
        unit = f" {unit}" if unit else ""
        extra = " or None" if allow_none else ""
        raise ValueError(f"{name} must be a finite number{relation}{unit}{extra}, got {value!r}")
    return float(value)


def check_sample_time(sample_time, name: str = "sample_time") -> float:
    """``sample_time`` as a float if it is a finite number > 0 s, else a ValueError."""
    return check_number(name, sample_time, "s", low=0.0, open_low=True)


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int if it is an integer >= 0 (not a bool), else a ValueError."""
    if not (isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0):
        raise ValueError(f"{name} must be an integer >= 0, got {seed!r}")
    return int(seed)
