"""The trucks a design declares it is made for: its payload range and parameter tolerance.

A design made for one truck is good near that truck only: the full truck's
LQG on a 7 000 kg truck saturates half the time, on the empty one it
diverges.  Every design that uses a model of the truck declares a
:class:`DesignRange`; the closed loop warns (:class:`OutsideDesignRangeWarning`)
and records it when its plant lies outside.

The declared ranges are the toolkit's claims, checked by the shipped
``robustness`` study (``scenarios/library/studies/robustness.toml``):

* a design for one payload: that payload ±:data:`PAYLOAD_BAND`;
* the payload-scheduled and payload-robust variants: the whole payload
  range 2 500–11 515 kg;
* every model-based design: each other truck parameter within
  ±:data:`PARAMETER_TOLERANCE` of the designed value.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from suspension.truck.parameters import TruckParameters
from suspension.truck.payload import PAYLOAD_RANGE

#: A design for one payload claims that payload ±20 % (relative).
PAYLOAD_BAND = 0.2
#: A model-based design claims every other parameter within ±20 % (relative): the
#: dampers' spread; tyres (±10 %) and springs (±11 %) lie inside it.
PARAMETER_TOLERANCE = 0.2
#: How a design's range is declared: "any" (it uses no model of the truck), "model" (the
#: truck it was made for), "paper" (the paper's full truck, whatever it is made for),
#: "payload" (the whole payload range).
COVERS = ("any", "model", "paper", "payload")
#: The parameters the payload sets (the range in kg covers them).
_PAYLOAD_FIELDS = ("m7", "I7")


class OutsideDesignRangeWarning(UserWarning):
    """A closed loop whose plant lies outside the range its design declares."""


@dataclass(frozen=True)
class DesignRange:
    """The trucks a design is made for.

    Attributes
    ----------
    payload : (float, float)
        The loading area + load (kg) it claims to work with, low to high.
    parameters : TruckParameters
        The truck it was designed on.
    tolerance : float
        Largest relative error of any other parameter it claims to work with.
    """

    payload: tuple[float, float]
    parameters: TruckParameters
    tolerance: float = PARAMETER_TOLERANCE

    @classmethod
    def declared(cls, covers: str, parameters: TruckParameters) -> DesignRange | None:
        """The range a design declaring ``covers`` (:data:`COVERS`) has on ``parameters``."""
        if covers not in COVERS:
            raise ValueError(f"covers must be one of {COVERS}, got {covers!r}")
        if covers == "any":
            return None
        if covers == "payload":
            return cls(PAYLOAD_RANGE, parameters)
        m7 = TruckParameters().m7 if covers == "paper" else parameters.m7
        return cls((m7 * (1 - PAYLOAD_BAND), m7 * (1 + PAYLOAD_BAND)), parameters)

    def violations(self, plant: TruckParameters) -> list[str]:
        """How ``plant`` lies outside this range, one line each (empty: inside)."""
        out = []
        low, high = self.payload
        if not low - 1e-9 <= plant.m7 <= high + 1e-9:
            out.append(
                f"the plant carries {plant.m7:.0f} kg, outside the design's {low:.0f}–{high:.0f} kg"
            )
        for f in dataclasses.fields(TruckParameters):
            if f.name in _PAYLOAD_FIELDS:
                continue
            designed, actual = getattr(self.parameters, f.name), getattr(plant, f.name)
            if designed == 0:
                continue
            error = actual / designed - 1
            if abs(error) > self.tolerance + 1e-12:
                out.append(
                    f"the plant's {f.name} is {100 * error:+.0f} % off the designed value, "
                    f"beyond the design's ±{100 * self.tolerance:g} %"
                )
        return out
