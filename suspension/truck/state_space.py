"""The truck as an ODE: the load hinge constraint and its multiplier eliminated exactly.

The constraint g(p) = 0 is affine in the load's vertical coordinate p10, so
p10 is a function of the other ten coordinates and the 11-coordinate DAE
becomes a 20-state ODE with no drift — the form the linearisation, the MPC's
prediction and the fixed-step engine use.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class StateSpaceFunctions:
    """The state-space form: q = p without p10, x = (q, q̇)."""

    indices: tuple[int, ...]  # the coordinates kept, p1..p9 and p11
    rhs: ca.Function  # (q, q̇, u, a) -> ẋ
    multiplier: ca.Function  # (q, q̇, u, a) -> λ
    full_coordinates: ca.Function  # (q, q̇) -> (p, v)
    mass_matrix: ca.Function  # q -> reduced mass matrix


def eliminate_constraint(
    p: ca.SX,
    v: ca.SX,
    u: ca.SX,
    a: ca.SX,
    g: ca.SX,
    f: ca.SX,
    masses: np.ndarray | ca.SX,
    parameters: ca.SX | None = None,
) -> StateSpaceFunctions:
    """Eliminate p10 through g = 0 and λ through the p10 equation (20 states).

    g is affine in p10 with a constant coefficient c, so p10 = φ(q) with q
    the other ten coordinates; then λ = (f10 − m7 p̈10)/c and the reduced
    mass matrix M_q + m7 ∇φ ∇φᵀ is diagonal plus rank one, inverted exactly
    by the Sherman–Morrison formula.  A model built on symbolic parameters
    passes their vector as ``parameters`` (the masses may then be symbols):
    it becomes the last input of every function.
    """
    i10 = 9
    n_p = p.shape[0]
    keep = [i for i in range(n_p) if i != i10]
    c = ca.jacobian(g, p[i10])
    if not c.is_constant() or float(ca.evalf(c)) == 0.0:
        raise RuntimeError("constraint is not affine in p10: cannot eliminate it")
    c = float(ca.evalf(c))
    q = ca.SX.sym("q", len(keep))
    qd = ca.SX.sym("qd", len(keep))
    p_of_q = ca.SX.zeros(n_p)
    for j, i in enumerate(keep):
        p_of_q[i] = q[j]
    phi = ca.substitute(p[i10] - g / c, p, p_of_q)  # independent of p10
    p_of_q[i10] = phi
    grad = ca.jacobian(phi, q)  # 1 × 10
    v_of_q = ca.SX.zeros(n_p)
    for j, i in enumerate(keep):
        v_of_q[i] = qd[j]
    v_of_q[i10] = ca.mtimes(grad, qd)
    curv = ca.jtimes(ca.mtimes(grad, qd), q, qd)  # p̈10 = ∇φ q̈ + curv
    f_red = ca.substitute(f, ca.vertcat(p, v), ca.vertcat(p_of_q, v_of_q))
    m = masses if isinstance(masses, ca.SX) else np.asarray(masses, dtype=float)
    m7 = m[i10]
    Dinv = 1.0 / m[keep]
    rhs = f_red[keep] + grad.T * (f_red[i10] - m7 * curv)
    y = Dinv * rhs
    zvec = Dinv * grad.T
    qdd = y - zvec * (m7 * ca.mtimes(grad, y)) / (1 + m7 * ca.mtimes(grad, zvec))
    lam = (f_red[i10] - m7 * (ca.mtimes(grad, qdd) + curv)) / c
    extra, extra_names = ([], []) if parameters is None else ([parameters], ["P"])
    sargs = [q, qd, u, a, *extra]
    snames = ["q", "qd", "u", "a", *extra_names]
    Mq = ca.diag(m[keep] if isinstance(m, ca.SX) else ca.DM(m[keep]))
    Mq = Mq + m7 * ca.mtimes(grad.T, grad)
    return StateSpaceFunctions(
        indices=tuple(keep),
        rhs=ca.Function("state_space_rhs", sargs, [ca.vertcat(qd, qdd)], snames, ["xdot"]),
        multiplier=ca.Function("state_space_multiplier", sargs, [lam], snames, ["lam"]),
        full_coordinates=ca.Function(
            "full_coordinates",
            [q, qd, *extra],
            [p_of_q, v_of_q],
            ["q", "qd", *extra_names],
            ["p", "v"],
        ),
        mass_matrix=ca.Function(
            "state_space_mass_matrix", [q, *extra], [Mq], ["q", *extra_names], ["M"]
        ),
    )
