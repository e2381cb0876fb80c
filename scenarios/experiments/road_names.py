"""Roads by short name, as the command line and scenario files spell them.

The road classes themselves are part of the plant's input and live in
:mod:`suspension.roads`; they are re-exported here for convenience.
"""

from __future__ import annotations

from suspension.roads import (
    ISO8608_CLASSES,
    CosineBump,
    FlatRoad,
    FourierRoad,
    ISO8608Road,
    PaperRoad,
    Pothole,
    Road,
)

__all__ = [
    "ISO8608_CLASSES",
    "CosineBump",
    "FlatRoad",
    "FourierRoad",
    "ISO8608Road",
    "PaperRoad",
    "Pothole",
    "Road",
    "make_road",
]


def make_road(spec: str, speed: float | None = None, **options) -> Road:
    """A road from a short name, as the command line takes it.

    ``paper``, ``iso:<class>`` (e.g. ``iso:C``), ``bump``, ``pothole`` or
    ``flat``; ``speed`` defaults to 30 m/s for the paper road and 20 m/s
    otherwise; ``options`` go to the road's constructor.
    """
    name, _, arg = str(spec).strip().partition(":")
    name = name.lower()
    kwargs = dict(options)
    if speed is not None:
        kwargs["speed"] = speed
    if name == "paper" and not arg:
        return PaperRoad(**kwargs)
    if name == "iso" and arg:
        return ISO8608Road(arg, **kwargs)
    if name == "bump" and not arg:
        return CosineBump(**kwargs)
    if name == "pothole" and not arg:
        return Pothole(**kwargs)
    if name == "flat" and not arg:
        return FlatRoad(**kwargs)
    raise ValueError(
        f"unknown road {spec!r}; use 'paper', 'iso:A'..'iso:H', 'bump', 'pothole' or 'flat'"
    )
