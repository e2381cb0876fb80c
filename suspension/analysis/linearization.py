"""Linearisation of the truck at its static equilibrium.

The linear model is the state-space form (p10 and λ eliminated): 20 states,
no spurious constraint modes, with exact Jacobians of the symbolic model.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension.lazy_modules import control
from suspension.lru import LeastRecentlyUsed
from suspension.truck.model import COORDINATE_NAMES, ROAD_INPUTS, TruckModel
from suspension.truck.signals import check_signals, signal_function

DEFAULT_OUTPUTS: tuple[str, ...] = (
    "seat_acc",
    "cabin_acc",
    "chassis_acc",
    "chassis_pitch_acc",
    "x13",
    "x23",
    "tyre_force_rear",
    "tyre_force_front",
)


#: Jacobians at rest kept for trucks built again from the same values: a payload design
#: linearises the same nine trucks at every speed of a study (0.2 s each).
_AT_REST: LeastRecentlyUsed[tuple[np.ndarray, ...]] = LeastRecentlyUsed(64)


def state_names(model: TruckModel) -> list[str]:
    """Names of the 20 states: q = (p1..p9, p11) then their velocities."""
    q = [COORDINATE_NAMES[i] for i in model.state_space_indices]
    return q + ["v" + n[1:] for n in q]


def input_names(model: TruckModel, road: bool = True) -> list[str]:
    """Actuator inputs ``a13``, ... then, if ``road``, the four road inputs."""
    names = [f"a{e}" for e in model.actuators]
    return names + (list(ROAD_INPUTS) if road else [])


def linearize(
    model: TruckModel,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    road_inputs: bool = True,
    name: str = "truck",
) -> control.StateSpace:
    """The truck linearised at rest as a python-control ``StateSpace``.

    Parameters
    ----------
    model : TruckModel
        The plant (its actuator choice sets the force inputs).
    outputs : sequence of str
        Signal names from :mod:`suspension.truck.signals` (e.g. ``"seat_acc"``,
        ``"x13"``, ``"tyre_force_rear"``, ``"p9"``, ``"v3"``).
    road_inputs : bool
        Include the road inputs (u_rear, u_front, u_rear_dot, u_front_dot)
        after the actuator forces.
    name : str
        Name of the system.

    Returns
    -------
    control.StateSpace
        With named states, inputs and outputs (SI units).
    """
    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    if isinstance(outputs, str):
        outputs = (outputs,)
    if outputs is None or not len(outputs):
        raise ValueError(
            f"outputs must name at least one signal, got {outputs!r}; the default is "
            f"{list(DEFAULT_OUTPUTS)}"
        )
    try:
        outputs = check_signals(model, outputs)
    except ValueError as exc:
        raise ValueError(f"outputs: {exc}") from None
    definition = model.definition
    key = None if definition is None else (definition, tuple(outputs), bool(road_inputs))
    if key is None:
        matrices = _jacobians_at_rest(model, outputs, road_inputs)
    else:
        matrices = _AT_REST.get_or_make(
            key, lambda: _jacobians_at_rest(model, outputs, road_inputs)
        )
    # copies: the arrays kept here are never handed out
    A, B, C, D = (m.copy() for m in matrices)
    return control.ss(
        A,
        B,
        C,
        D,
        name=name,
        states=state_names(model),
        inputs=input_names(model, road_inputs),
        outputs=list(outputs),
    )


def _jacobians_at_rest(
    model: TruckModel, outputs: Sequence[str], road_inputs: bool
) -> tuple[np.ndarray, ...]:
    """(A, B, C, D): the exact Jacobians of the state-space form at rest."""
    keep = list(model.state_space_indices)
    nq = len(keep)
    q, qd = ca.SX.sym("q", nq), ca.SX.sym("qd", nq)
    u, a = ca.SX.sym("u", model.n_road), ca.SX.sym("a", model.n_a)
    p, v = model.full_coordinates(q, qd)
    x = ca.vertcat(q, qd)
    inputs = ca.vertcat(a, u) if road_inputs else a
    f = model.state_space_rhs(q, qd, u, a)
    y = signal_function(model, outputs)(p, v, u, a)
    jac = ca.Function(
        "linearization",
        [x, u, a],
        [ca.jacobian(f, x), ca.jacobian(f, inputs), ca.jacobian(y, x), ca.jacobian(y, inputs)],
    )
    return tuple(
        np.array(m) for m in jac(np.zeros(2 * nq), np.zeros(model.n_road), np.zeros(model.n_a))
    )
