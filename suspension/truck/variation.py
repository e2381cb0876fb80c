"""How a plant differs from the truck its designs are told of.

A design team knows its truck's nominal parameters; the truck on the road
is never exactly that one: its dampers are ±20 % off, its tyres ±10 %, it
carries another load than the one declared.  A :class:`PlantVariation` is
that difference as data — relative errors of any
:class:`~suspension.TruckParameters` field and, optionally, the payload the
plant really carries — and :meth:`PlantVariation.apply` turns the truck
the designs know into the plant the loop runs.  The closed loop
(:class:`~suspension.hardware.Conditions`) carries one; no design reads it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from suspension.truck.parameters import TruckParameters
from suspension.truck.payload import PAYLOAD_RANGE, scaled_load
from suspension.validation import is_number

#: The parameters an error may be declared on: every field but gravity.
VARIED_PARAMETERS = tuple(
    f.name for f in dataclasses.fields(TruckParameters) if f.name != "gravity"
)
#: The range of a relative error: −90 % to +100 % (a parameter may not vanish).
ERROR_RANGE = (-0.9, 1.0)


@dataclass(frozen=True)
class PlantVariation:
    """The plant's truck against the truck the designs are told of.

    Parameters
    ----------
    errors : mapping of str to float
        Relative error of each named parameter of the plant (``{"d13": 0.2}``:
        the rear damper 20 % harder than the designs think), each in
        :data:`ERROR_RANGE`; names from :data:`VARIED_PARAMETERS`.  Stored as
        sorted (name, error) pairs.
    payload : float or None
        The loading area + load (kg) the plant carries instead of the designed
        truck's (None: the same), in the payload range 2 500–11 515 kg; the
        pitch inertia I7 follows at the load's radius of gyration and the
        springs level it (:mod:`suspension.truck.payload`).  Applied before
        the errors (an error on m7 then scales this payload).
    """

    errors: Mapping[str, float] | tuple = ()
    payload: float | None = None

    def __post_init__(self) -> None:
        errors = self.errors
        if isinstance(errors, Mapping):
            errors = tuple(errors.items())
        try:
            pairs = tuple((name, value) for name, value in errors)
        except (TypeError, ValueError):
            raise TypeError(
                "errors must be a mapping of parameter name to relative error, e.g. "
                f"{{'d13': 0.2}}, got {self.errors!r}"
            ) from None
        lo, hi = ERROR_RANGE
        for name, value in pairs:
            if name not in VARIED_PARAMETERS:
                raise ValueError(
                    f"errors: {name!r} is no truck parameter; choose from "
                    f"{', '.join(VARIED_PARAMETERS)}"
                )
            if not (is_number(value) and lo <= value <= hi):
                raise ValueError(
                    f"the relative error of {name} must be a finite number in "
                    f"[{lo:g}, {hi:g}] (0.2: 20 % above the designed value), got {value!r}"
                )
        names = [n for n, _ in pairs]
        if len(set(names)) != len(names):
            raise ValueError(f"errors name a parameter more than once: {names}")
        clean = tuple(sorted((n, float(v)) for n, v in pairs if v != 0))
        object.__setattr__(self, "errors", clean)
        if self.payload is not None:
            low, high = PAYLOAD_RANGE
            if not (is_number(self.payload) and low <= self.payload <= high):
                raise ValueError(
                    f"payload must be None or a payload in [{low:g}, {high:g}] kg (the plant's "
                    f"loading area + load), got {self.payload!r}"
                )
            object.__setattr__(self, "payload", float(self.payload))

    @property
    def none(self) -> bool:
        """Whether the plant is the designed truck exactly."""
        return not self.errors and self.payload is None

    def apply(self, parameters: TruckParameters) -> TruckParameters:
        """The plant's parameters: ``parameters`` (the designed truck's) with this variation."""
        if not isinstance(parameters, TruckParameters):
            raise TypeError(
                f"parameters must be a TruckParameters, got {type(parameters).__name__}"
            )
        if self.none:
            return parameters
        plant = parameters if self.payload is None else scaled_load(parameters, self.payload)
        changes = {name: getattr(plant, name) * (1.0 + e) for name, e in self.errors}
        return plant.replace(**changes) if changes else plant


#: The plant is the designed truck.
NO_VARIATION = PlantVariation()
