"""The catalogue of named signals of the truck: what sensors, cost functions and
linear models refer to by name.

Every signal is a CasADi expression of the coordinates p, velocities v, road
inputs u and actuator forces a (accelerations from the index-1 system), built
from the one symbolic model; so the closed-loop runner measures exactly what
the linear model's C and D matrices describe.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca

from .model import COORDINATES, TruckModel


@dataclass(frozen=True)
class Signal:
    """A named signal: its unit and meaning."""

    name: str
    unit: str
    description: str


def catalogue(model: TruckModel) -> dict[str, tuple[Signal, ca.SX]]:
    """Every named signal with its expression in ``model.symbols`` (p, v, u, a)."""
    p, v, u, a = model.symbols
    w, _ = model.accelerations(p, v, u, a)
    P = model.parameters
    x = model.relative_displacement(p, u)
    F = model.element_forces(p, v, u, a)
    rest = model.equilibrium.rest_forces
    out: dict[str, tuple[Signal, ca.SX]] = {}

    def add(name, unit, description, expr):
        out[name] = (Signal(name, unit, description), expr)

    add("seat_acc", "m/s^2", "driver seat vertical acceleration", w[8])
    add("cabin_acc", "m/s^2", "cabin vertical acceleration", w[6])
    add("cabin_pitch_acc", "rad/s^2", "cabin pitch acceleration", w[7])
    add("chassis_acc", "m/s^2", "chassis vertical acceleration", w[2])
    add("chassis_pitch_acc", "rad/s^2", "chassis pitch acceleration", w[3])
    add("x13", "m", "rear suspension deflection (pneumatic spring 13)", x[2])
    add("x23", "m", "front suspension deflection (pneumatic spring 23)", x[3])
    add("x13_dot", "m/s", "rear suspension deflection rate", ca.jtimes(x[2], p, v))
    add("x23_dot", "m/s", "front suspension deflection rate", ca.jtimes(x[3], p, v))
    add("tyre_force_rear", "N", "dynamic rear tyre load (load minus static load)",
        -(F[0] - rest["10"]))
    add("tyre_force_front", "N", "dynamic front tyre load (load minus static load)",
        -(F[1] - rest["20"]))
    add("chassis_vel_rear", "m/s", "absolute vertical velocity of the chassis above spring 13",
        ca.jtimes(p[2] + P.a13 * ca.sin(p[3]), p, v))
    add("chassis_vel_front", "m/s", "absolute vertical velocity of the chassis above spring 23",
        ca.jtimes(p[2] - P.a23 * ca.sin(p[3]), p, v))
    for i, (name, meaning, unit) in enumerate(COORDINATES):
        k = name[1:]
        add(name, unit, meaning, p[i])
        add(f"v{k}", f"{unit}/s", f"velocity of {meaning}", v[i])
        add(f"a{k}", f"{unit}/s^2", f"acceleration of {meaning}", w[i])
    return out


def signal_function(model: TruckModel, names: Sequence[str]) -> ca.Function:
    """CasADi function (p, v, u, a) -> y of the named signals, in order.

    Raises
    ------
    ValueError
        For a name not in the catalogue, listing the known ones.
    """
    cat = catalogue(model)
    names = list(names)
    unknown = [n for n in names if n not in cat]
    if unknown or not names:
        raise ValueError(f"unknown signal(s) {unknown or names}; known signals are "
                         f"{sorted(cat)}")
    p, v, u, a = model.symbols
    return ca.Function("signals_" + "_".join(names)[:40], [p, v, u, a],
                       [ca.vertcat(*(cat[n][1] for n in names))], ["p", "v", "u", "a"], ["y"],
                       {"cse": True})


def describe_signals(model: TruckModel, names: Sequence[str] | None = None) -> list[Signal]:
    """The :class:`Signal` entries for ``names`` (all by default)."""
    cat = catalogue(model)
    return [cat[n][0] for n in (names if names is not None else cat)]
