"""Physical parameters of the Simeon–Grupp–Führer–Rentrop truck.

Every value defaults to the paper (restated in ``shared/truck-model.md``); a
wrong value is refused when the object is built, with an error that names the
parameter and the allowed range.  :class:`SymbolicParameters` is the same set
as CasADi symbols (one SX vector), for the parametric model an FMU exports.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np


def _param(default: float, unit: str, doc: str, *, lower: float = 0.0, strict: bool = True) -> Any:
    """A dataclass field carrying its unit, meaning and admissible range."""
    return field(
        default=default, metadata={"unit": unit, "doc": doc, "lower": lower, "strict": strict}
    )


def _mass(default: float, doc: str) -> Any:
    return _param(default, "kg", doc)


def _inertia(default: float, doc: str) -> Any:
    return _param(default, "kg m^2", doc)


def _length(default: float, doc: str) -> Any:
    return _param(default, "m", doc)


def _stiffness(default: float, doc: str) -> Any:
    return _param(default, "N/m", doc)


def _damping(default: float, doc: str) -> Any:
    return _param(default, "N s/m", doc, strict=False)


class _Derived:
    """Quantities derived from the parameters, for numbers and symbols alike."""

    @property
    def masses(self) -> tuple:
        """Diagonal of the mass matrix M, in the order of p1..p11."""
        return (
            self.m1,
            self.m2,
            self.m3,
            self.I3,
            self.m4,
            self.I4,
            self.m5,
            self.I5,
            self.m6,
            self.m7,
            self.I7,
        )

    @property
    def total_mass(self):
        """Sum of the seven body masses (kg)."""
        return self.m1 + self.m2 + self.m3 + self.m4 + self.m5 + self.m6 + self.m7

    @property
    def wheelbase(self):
        """Distance between the axles, a13 + a23 (m)."""
        return self.a13 + self.a23


@dataclass(frozen=True)
class TruckParameters(_Derived):
    """Masses, geometry and force-element constants of the planar truck.

    Notes
    -----
    All fields are keyword arguments with the paper's values as defaults; see
    :meth:`describe` for the unit and meaning of each.  Masses, inertias,
    lengths, stiffnesses and pneumatic-spring constants must be finite and
    positive; damping coefficients and gravity finite and non-negative.

    Examples
    --------
    >>> heavy = TruckParameters().replace(m7=15000.0)
    >>> round(heavy.total_mass)
    21485
    """

    # bodies
    m1: float = _mass(1450.0, "rear tyre (axle) mass")
    m2: float = _mass(600.0, "front tyre (axle) mass")
    m3: float = _mass(1980.0, "chassis mass")
    I3: float = _inertia(10367.0, "chassis pitch inertia")
    m4: float = _mass(1355.0, "engine mass")
    I4: float = _inertia(432.0, "engine pitch inertia")
    m5: float = _mass(1000.0, "driver cabin mass")
    I5: float = _inertia(948.0, "driver cabin pitch inertia")
    m6: float = _mass(100.0, "driver seat mass")
    m7: float = _mass(11515.0, "loading area + load mass")
    I7: float = _inertia(33000.0, "loading area + load pitch inertia")
    # geometry
    a13: float = _length(2.0625, "chassis centre to rear axle")
    a23: float = _length(2.4375, "chassis centre to front axle")
    a34: float = _length(1.8125, "chassis centre to rear engine mount")
    a43: float = _length(3.0375, "chassis centre to front engine mount")
    a35: float = _length(1.9375, "chassis centre to rear cabin mount")
    a53: float = _length(3.6375, "chassis centre to front cabin mount")
    a37: float = _length(0.9825, "chassis centre to load spring")
    az1: float = _length(3.0625, "chassis centre to load hinge, horizontal")
    az2: float = _length(0.1500, "chassis centre to load hinge, vertical")
    b34: float = _length(0.279, "engine centre to rear engine mount")
    b43: float = _length(0.946, "engine centre to front engine mount")
    c35: float = _length(0.800, "cabin centre to rear cabin mount")
    c53: float = _length(0.900, "cabin centre to front cabin mount")
    c56: float = _length(0.200, "cabin centre to seat mount")
    e37: float = _length(2.435, "load centre to load spring")
    ez1: float = _length(1.610, "load centre to load hinge, horizontal")
    ez2: float = _length(0.750, "load centre to load hinge, vertical")
    hz: float = _length(0.900, "chassis centre to load centre at rest, vertical")
    # linear spring-dampers
    k10: float = _stiffness(4_400_000.0, "rear tyre stiffness")
    d10: float = _damping(600.0, "rear tyre damping")
    k20: float = _stiffness(2_200_000.0, "front tyre stiffness")
    d20: float = _damping(300.0, "front tyre damping")
    k34: float = _stiffness(2_643_833.0, "rear engine mount stiffness")
    d34: float = _damping(618.0, "rear engine mount damping")
    k43: float = _stiffness(779_735.0, "front engine mount stiffness")
    d43: float = _damping(182.0, "front engine mount damping")
    k35: float = _stiffness(135_707.0, "rear cabin mount stiffness")
    d35: float = _damping(12_218.0, "rear cabin mount damping")
    k53: float = _stiffness(135_707.0, "front cabin mount stiffness")
    d53: float = _damping(12_218.0, "front cabin mount damping")
    k56: float = _stiffness(1_000.0, "seat stiffness")
    d56: float = _damping(447.0, "seat damping")
    k37: float = _stiffness(900_000.0, "load spring stiffness")
    d37: float = _damping(38_500.0, "load spring damping")
    # pneumatic springs (primary suspension)
    d13: float = _damping(21_593.0, "rear pneumatic spring damping")
    d23: float = _damping(38_537.0, "front pneumatic spring damping")
    pa: float = _param(1.0e5, "Pa", "ambient pressure")
    A: float = _param(0.0562, "m^2", "pneumatic spring piston area")
    s: float = _param(39.1328, "1/m", "pneumatic spring shape constant")
    kappa: float = _param(1.4, "-", "polytropic exponent")
    l13: float = _length(0.160, "rear pneumatic spring reference length")
    l23: float = _length(0.160, "front pneumatic spring reference length")
    # environment
    gravity: float = _param(9.81, "m/s^2", "gravitational acceleration", strict=False)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            lower, strict = f.metadata["lower"], f.metadata["strict"]
            relation = ">" if strict else ">="
            valid = (
                isinstance(value, numbers.Real)
                and not isinstance(value, bool)
                and math.isfinite(value)
                and (value > lower if strict else value >= lower)
            )
            if not valid:
                raise ValueError(
                    f"parameter {f.name!r} ({f.metadata['doc']}) must be a finite number "
                    f"{relation} {lower:g} {f.metadata['unit']}, got {value!r}"
                )
            object.__setattr__(self, f.name, float(value))

    def replace(self, **changes: float) -> TruckParameters:
        """A copy with some values changed (validated like the constructor)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(f"unknown truck parameter(s) {unknown}; known are {sorted(names)}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """Parameter values by name."""
        return dataclasses.asdict(self)

    @staticmethod
    def describe() -> dict[str, tuple[str, str]]:
        """``{name: (unit, meaning)}`` for every parameter."""
        return {
            f.name: (f.metadata["unit"], f.metadata["doc"])
            for f in dataclasses.fields(TruckParameters)
        }

    def as_vector(self) -> np.ndarray:
        """The values in the order of :data:`PARAMETER_NAMES`, as a symbolic model takes them."""
        return np.array([getattr(self, name) for name in PARAMETER_NAMES])

    @staticmethod
    def bounds() -> dict[str, tuple[float, bool]]:
        """``{name: (lower, strict)}``: each value must be > lower (strict) or >= lower."""
        return {
            f.name: (f.metadata["lower"], f.metadata["strict"])
            for f in dataclasses.fields(TruckParameters)
        }


#: Every parameter's name, in the order of the dataclass fields.
PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(TruckParameters))


class SymbolicParameters(_Derived):
    """The truck's parameters as CasADi symbols, read like a :class:`TruckParameters`.

    ``P.k10`` is an element of the one SX vector :attr:`vector` (ordered as
    :data:`PARAMETER_NAMES`), so a model built on it is a function of every
    parameter; :meth:`TruckParameters.as_vector` gives the numbers to put in.

    Parameters
    ----------
    name : str
        Name of the SX vector.
    """

    def __init__(self, name: str = "P") -> None:
        self.vector = ca.SX.sym(name, len(PARAMETER_NAMES))
        for i, field_name in enumerate(PARAMETER_NAMES):
            setattr(self, field_name, self.vector[i])

    def __repr__(self) -> str:
        return f"SymbolicParameters({self.vector.numel()} symbols)"
