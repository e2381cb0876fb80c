"""The classical fourth-order Runge–Kutta step on the state-space truck, as CasADi expressions.

The fixed-step engine (:mod:`~suspension.simulation.fixed_step`) and the
compiled linear loop (:mod:`~suspension.simulation.linear_loop`) both step
with these, so the two agree to round-off.
"""

from __future__ import annotations

import casadi as ca

from suspension.hardware.actuator import Actuator
from suspension.truck.model import TruckModel


def plant_rhs(model: TruckModel, actuator: Actuator | None = None):
    """f(x, u, a) -> ẋ of the state-space truck; with a dynamic ``actuator`` x ends with
    its forces and a is its command."""
    nq = len(model.state_space_indices)
    if actuator is None or not actuator.dynamic:
        return lambda x, u, a: model.state_space_rhs(x[:nq], x[nq : 2 * nq], u, a)

    def f(x, u, a):
        force = x[2 * nq :]
        return ca.vertcat(
            model.state_space_rhs(x[:nq], x[nq : 2 * nq], u, force), actuator.rate(a, force)
        )

    return f


def rk4_step(f, x, a, u0, u1, u2, h: float):
    """One classical RK4 step of ẋ = f(x, u, a) under held a; u0, u1, u2 the road inputs at
    the step's start, middle and end."""
    k1 = f(x, u0, a)
    k2 = f(x + h / 2 * k1, u1, a)
    k3 = f(x + h / 2 * k2, u1, a)
    k4 = f(x + h * k3, u2, a)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
