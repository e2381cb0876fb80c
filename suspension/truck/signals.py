"""The catalogue of named signals of the truck: what sensors, cost functions,
linear models and simulation results refer to by name.

Every signal is a CasADi expression of the coordinates p, velocities v, road
inputs u and actuator forces a, built from the one symbolic model; so the
closed-loop runner measures exactly what the linear model's C and D
matrices describe.  Accelerations come from the index-1 system, or from a
given acceleration vector w (a simulation result's own, see
:func:`signal_function`).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.truck.model import COORDINATES, ELEMENTS, ROAD_INPUTS, STOP_ELEMENTS, TruckModel

ROAD_MEANING = {
    "u_rear": ("m", "road height under the rear wheel"),
    "u_front": ("m", "road height under the front wheel"),
    "u_rear_dot": ("m/s", "road vertical velocity under the rear wheel"),
    "u_front_dot": ("m/s", "road vertical velocity under the front wheel"),
}


@dataclass(frozen=True)
class Signal:
    """A named signal: its unit and meaning."""

    name: str
    unit: str
    description: str


def catalogue(model: TruckModel, w: ca.SX | None = None) -> dict[str, tuple[Signal, ca.SX]]:
    """Every named signal with its expression in ``model.symbols`` (p, v, u, a).

    With ``w`` (an 11-vector symbol) the accelerations are ``w`` instead of
    the index-1 solution.
    """
    p, v, u, a = model.symbols
    if w is None:
        w, _ = model.accelerations(p, v, u, a)
    entries = _motion_signals(model, w) + _element_signals(model)
    return {name: (Signal(name, unit, what), expr) for name, unit, what, expr in entries}


def _motion_signals(model: TruckModel, w: ca.SX) -> list[tuple]:
    """Accelerations, chassis velocities above the springs, coordinates and their rates."""
    p, v, _, _ = model.symbols
    P = model.parameters
    out = [
        ("seat_acc", "m/s^2", "driver seat vertical acceleration", w[8]),
        ("cabin_acc", "m/s^2", "cabin vertical acceleration", w[6]),
        ("cabin_pitch_acc", "rad/s^2", "cabin pitch acceleration", w[7]),
        ("chassis_acc", "m/s^2", "chassis vertical acceleration", w[2]),
        ("chassis_pitch_acc", "rad/s^2", "chassis pitch acceleration", w[3]),
        (
            "chassis_vel_rear",
            "m/s",
            "absolute vertical velocity of the chassis above spring 13",
            ca.jtimes(p[2] + P.a13 * ca.sin(p[3]), p, v),
        ),
        (
            "chassis_vel_front",
            "m/s",
            "absolute vertical velocity of the chassis above spring 23",
            ca.jtimes(p[2] - P.a23 * ca.sin(p[3]), p, v),
        ),
    ]
    for i, (name, meaning, unit) in enumerate(COORDINATES):
        k = name[1:]
        out += [
            (name, unit, meaning, p[i]),
            (f"v{k}", f"{unit}/s", f"velocity of {meaning}", v[i]),
            (f"a{k}", f"{unit}/s^2", f"acceleration of {meaning}", w[i]),
        ]
    return out


def _element_signals(model: TruckModel) -> list[tuple]:
    """Element deflections, their rates and forces, end stops, tyre loads, road, actuators."""
    p, v, u, a = model.symbols
    x = model.relative_displacement(p, u)
    F = model.element_forces(p, v, u, a)
    stops = model.stop_forces(p, v, u)
    rest = model.equilibrium.rest_forces
    out = []
    for i, e in enumerate(ELEMENTS):
        what = _ELEMENT_MEANING.get(e, f"deflection of element {e}")
        # ẋ by the chain rule, the road's velocity included (tyres)
        rate = ca.jtimes(x[i], p, v) + ca.jtimes(x[i], u[:2], u[2:])
        out += [
            (f"x{e}", "m", what, x[i]),
            (f"x{e}_dot", "m/s", f"rate of the {what}", rate),
            (f"F{e}", "N", f"force of element {e} (without actuator)", F[i]),
        ]
    out += [
        (
            "tyre_force_rear",
            "N",
            "dynamic rear tyre load (load minus static load)",
            -(F[0] - rest["10"]),
        ),
        (
            "tyre_force_front",
            "N",
            "dynamic front tyre load (load minus static load)",
            -(F[1] - rest["20"]),
        ),
        ("tyre_load_rear", "N", "rear tyre load on the road (−F10)", -F[0]),
        ("tyre_load_front", "N", "front tyre load on the road (−F20)", -F[1]),
    ]
    out += [
        (
            f"stop{e}",
            "N",
            f"end-stop force beside element {e}, in the sign of F{e} (0 without end stops)",
            stops[i],
        )
        for i, e in enumerate(STOP_ELEMENTS)
    ]
    out += [(name, *ROAD_MEANING[name], u[i]) for i, name in enumerate(ROAD_INPUTS)]
    out += [
        (f"actuator{e}", "N", f"actuator force in parallel with element {e}", a[i])
        for i, e in enumerate(model.actuators)
    ]
    return out


_ELEMENT_MEANING = {
    "13": "rear suspension deflection (pneumatic spring 13)",
    "23": "front suspension deflection (pneumatic spring 23)",
    "10": "rear tyre deflection",
    "20": "front tyre deflection",
}


#: The catalogue's names, per model.
_NAMES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def signal_names(model: TruckModel) -> list[str]:
    """Every signal name of the catalogue."""
    return list(catalogue(model))


def check_signals(model: TruckModel, names: Sequence[str]) -> list[str]:
    """``names`` as a list if all are known, distinct and at least one; else a ValueError."""
    names = list(names)
    known = _NAMES.get(model)
    if known is None:
        known = _NAMES[model] = frozenset(catalogue(model))
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise ValueError(f"unknown signal(s) {unknown or names}; known signals are {sorted(known)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"signal(s) {repeated} named more than once")
    return names


def signal_function(
    model: TruckModel, names: Sequence[str], *, given_accelerations: bool = False
) -> ca.Function:
    """CasADi function (p, v, u, a) -> y of the named signals, in order.

    With ``given_accelerations`` the function takes a fifth argument w, the
    accelerations to report (a DAE result's own), instead of solving the
    index-1 system.

    Raises
    ------
    ValueError
        For a name not in the catalogue (listing the known ones) or a name
        given twice.
    """
    names = check_signals(model, names)
    cache = _FUNCTIONS.setdefault(model, {})
    key = (tuple(names), bool(given_accelerations))
    if key not in cache:
        cache[key] = _build_signal_function(model, names, given_accelerations)
    return cache[key]


#: Signal functions already built, per model (they are asked for once per run).
_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _build_signal_function(
    model: TruckModel, names: list[str], given_accelerations: bool
) -> ca.Function:
    p, v, u, a = model.symbols
    w = ca.SX.sym("w", model.n_p) if given_accelerations else None
    cat = catalogue(model, w)
    args, arg_names = [p, v, u, a], ["p", "v", "u", "a"]
    if w is not None:
        args, arg_names = args + [w], arg_names + ["w"]
    return ca.Function(
        "signals_" + "_".join(names)[:40],
        args,
        [ca.vertcat(*(cat[n][1] for n in names))],
        arg_names,
        ["y"],
        {"cse": True},
    )


def describe_signals(model: TruckModel, names: Sequence[str] | None = None) -> list[Signal]:
    """The :class:`Signal` entries for ``names`` (all by default)."""
    cat = catalogue(model)
    return [cat[n][0] for n in (names if names is not None else cat)]


def signals_at_rest(model: TruckModel, names: Sequence[str]) -> np.ndarray:
    """The named signals of ``model`` at rest on a flat road, no force acting: the
    operating point a linearisation, a sensor or an export is made about."""
    names = list(names)
    if not names:
        return np.zeros(0)
    nq = len(model.state_space_indices)
    p, v = model.full_coordinates(np.zeros(nq), np.zeros(nq))
    y = signal_function(model, names)(p, v, np.zeros(model.n_road), np.zeros(model.n_a))
    return np.asarray(y, dtype=float).ravel()
