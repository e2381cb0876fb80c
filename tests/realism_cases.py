"""What the refusal tests of the realistic loop share: one truck, a flat road, and the
conditions the old per-call realism keywords meant."""

from __future__ import annotations

import functools

from controllers import make_controller
from suspension import Conditions, FlatRoad, PreviewSpec, Road, TruckModel
from suspension.hardware.actuator import IDEAL_ACTUATION


@functools.cache
def truck() -> TruckModel:
    """The paper's truck, built once."""
    return TruckModel()


def flat_road() -> Road:
    return FlatRoad(20.0)


def realism(sensors=None, preview_m=None, actuation=None, preview=None) -> Conditions:
    """Ideal conditions but for what is given.

    ``preview_m`` is a preview sensor of that range (``preview`` one given
    whole); the tyres are ``TruckModel()``'s own two-way linear ones, and
    every design keeps its own sample time (the calls pass 0.02 s).
    """
    if preview_m is not None:
        preview = PreviewSpec(look_ahead=preview_m)
    return Conditions(
        sensors=sensors,
        preview=preview,
        actuation=IDEAL_ACTUATION if actuation is None else actuation,
        tyre_contact="linear",
        sample_time=None,
    )


def design_on_flat(name: str, **keywords):
    """``name`` designed at 0.02 s for the flat road under ``realism(**keywords)``."""
    return make_controller(
        name, truck(), flat_road(), conditions=realism(**keywords), sample_time=0.02
    )
