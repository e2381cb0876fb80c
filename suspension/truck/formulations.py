"""The four formulations of the truck used in the numerical literature.

All four are built from the same symbolic :class:`~suspension.truck.model.TruckModel`
and written in the semi-explicit form CasADi's SUNDIALS interfaces take,
ẋ = ode(x, z, t), 0 = alg(x, z, t), with x the differential and z the
algebraic unknowns:

========================  ==========================  =====================  =======
formulation               x                           z                      solver
========================  ==========================  =====================  =======
``Index3``                p, v                        w, λ̃                   IDAS
``Index1``                p, v                        w, λ̃                   IDAS
``StabilizedIndex2``      p, v                        w, λ̃, μ                IDAS
``StateSpace``            q, q̇ (p10 eliminated)       –                      CVODES
========================  ==========================  =====================  =======

The DAE forms keep the paper's accelerations w = v̇ as algebraic unknowns
(its form (6)), so the error test and the iteration matrix are the paper's.
λ̃ = s·λ is the scaled multiplier; the paper integrates with s = 1e-6.
"""

from __future__ import annotations

from typing import ClassVar

import casadi as ca
import numpy as np

from suspension.truck.model import TruckModel


class Formulation:
    """Base class: one way of posing the truck's equations for an integrator.

    Parameters
    ----------
    model : TruckModel
        The symbolic plant.
    lambda_scale : float
        Factor s > 0 with λ̃ = s λ the algebraic unknown the integrator sees
        (the paper: s = 1e-6).  Has no effect on :class:`StateSpace`.
    """

    name: ClassVar[str]
    description: ClassVar[str]
    solver: ClassVar[str] = "idas"
    n_z: ClassVar[int] = TruckModel.n_p + 1  # w, λ̃

    def __init__(self, model: TruckModel, lambda_scale: float = 1e-6) -> None:
        if not isinstance(model, TruckModel):
            raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
        if not (np.isfinite(lambda_scale) and lambda_scale > 0):
            raise ValueError(f"lambda_scale must be a finite number > 0, got {lambda_scale!r}")
        self.model = model
        self.lambda_scale = float(lambda_scale)

    @property
    def n_x(self) -> int:
        """Number of differential unknowns."""
        return 2 * self.model.n_p

    # -- to be provided by each formulation --------------------------------
    def equations(self, x: ca.SX, z: ca.SX, u: ca.SX, a: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Right-hand side ``ode`` and algebraic residual ``alg``."""
        raise NotImplementedError

    # -- shared ------------------------------------------------------------
    def dae(self, u: ca.SX, a: ca.SX) -> dict[str, ca.SX]:
        """Symbolic semi-explicit DAE for road inputs ``u`` and actuator forces ``a``."""
        x = ca.SX.sym("x", self.n_x)
        z = ca.SX.sym("z", self.n_z)
        ode, alg = self.equations(x, z, u, a)
        return {"x": x, "z": z, "ode": ode, "alg": alg}

    def _dynamics(
        self, p: ca.SX, v: ca.SX, w: ca.SX, lam_scaled: ca.SX, u: ca.SX, a: ca.SX
    ) -> ca.SX:
        """Residual M w − f + Gᵀ λ of the equations of motion (form (6c) of the paper)."""
        m = self.model
        G = m.constraint_jacobian(p)
        return (
            ca.mtimes(ca.DM(m.M), w)
            - m.applied_forces(p, v, u, a)
            + G.T * (lam_scaled / self.lambda_scale)
        )

    def consistent_algebraic(self, x, u, a):
        """Algebraic unknowns consistent with the differential state x.

        w and λ from the index-1 system, μ = 0: on g = 0, G v = 0 every
        constraint of every formulation then holds.  Works on numbers and on
        CasADi symbols alike.
        """
        n = self.model.n_p
        w, lam = self.model.accelerations(x[:n], x[n:], u, a)
        extra = [0] * (self.n_z - n - 1)
        return ca.vertcat(w, lam * self.lambda_scale, *extra)

    def initial_values(
        self, p0: np.ndarray, v0: np.ndarray, u0: np.ndarray, a0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Consistent (x0, z0) from coordinates and velocities.

        p10 and v10 are recomputed from g = 0 and G v = 0, then z from
        :meth:`consistent_algebraic`.
        """
        p0, v0 = self.model.project(p0, v0)
        x0 = np.concatenate([p0, v0])
        return x0, np.array(self.consistent_algebraic(x0, u0, a0)).ravel()

    def project(self, x: np.ndarray) -> np.ndarray:
        """Put x back on g = 0, G v = 0 (p10, v10 from the other coordinates)."""
        n = self.model.n_p
        return np.concatenate(self.model.project(x[:n], x[n:]))

    def unpack(
        self, x: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Coordinates p (N×11), velocities v (N×11) and λ (N) from integrator output.

        ``x`` is (n_x, N) and ``z`` is (n_z, N), as CasADi returns them.
        """
        n = self.model.n_p
        return x[:n].T, x[n:].T, z[n] / self.lambda_scale

    def multiplier_mask(self) -> np.ndarray:
        """Boolean mask of the z entries that are multipliers (λ̃, μ), not accelerations."""
        mask = np.zeros(self.n_z, dtype=bool)
        mask[self.model.n_p :] = True
        return mask

    def newton_matrix(
        self,
        h: float,
        x: np.ndarray,
        z: np.ndarray,
        u: np.ndarray | None = None,
        a: np.ndarray | None = None,
    ) -> np.ndarray:
        """Iteration matrix F_ẏ/h + F_y of F(y, ẏ) = [ẋ − ode; alg] at y = (x, z).

        This is the matrix a BDF code factorises for step size h (up to the
        method's leading coefficient).
        """
        m = self.model
        u = np.zeros(m.n_road) if u is None else u
        a = np.zeros(m.n_a) if a is None else a
        uu = ca.SX.sym("u", m.n_road)
        aa = ca.SX.sym("a", m.n_a)
        dae = self.dae(uu, aa)
        y = ca.vertcat(dae["x"], dae["z"])
        F = ca.vertcat(-dae["ode"], dae["alg"])  # ẋ enters only through F_ẏ = diag(I, 0)
        J = ca.Function("J", [y, uu, aa], [ca.jacobian(F, y)])
        Jy = np.array(J(np.concatenate([x, z]), u, a))
        Fydot = np.diag(np.r_[np.ones(self.n_x), np.zeros(self.n_z)])
        return Fydot / h + Jy

    def __repr__(self) -> str:
        return f"{type(self).__name__}(lambda_scale={self.lambda_scale:g})"


class Index3(Formulation):
    """The paper's semi-explicit index-3 form (6).

    ṗ = v,  v̇ = w,  0 = M w − f + Gᵀ λ,  0 = g(p);  z = (w, λ̃).
    """

    name = "index3"
    description = "index 3: position constraint g(p) = 0"

    def equations(self, x, z, u, a):
        n = self.model.n_p
        p, v, w = x[:n], x[n:], z[:n]
        alg = ca.vertcat(self._dynamics(p, v, w, z[n], u, a), self.model.constraint(p))
        return ca.vertcat(v, w), alg


class Index1(Formulation):
    """Index 1: g replaced by the acceleration constraint G(p) w + (∂(G v)/∂p) v = 0.

    Its solutions satisfy g = 0 only up to a drift that grows with time.
    """

    name = "index1"
    description = "index 1: acceleration constraint (drifts off g = 0)"

    def equations(self, x, z, u, a):
        m = self.model
        n = m.n_p
        p, v, w = x[:n], x[n:], z[:n]
        accel = ca.mtimes(m.constraint_jacobian(p), w) + m.constraint_curvature(p, v)
        return ca.vertcat(v, w), ca.vertcat(self._dynamics(p, v, w, z[n], u, a), accel)


class StabilizedIndex2(Formulation):
    """Gear–Gupta–Leimkuhler stabilised index 2.

    ṗ = v − G(p)ᵀ μ,  v̇ = w,  0 = M w − f + Gᵀ λ,  0 = g(p),  0 = G(p) v;
    z = (w, λ̃, μ).  Both the position and the velocity constraint hold; μ
    vanishes on exact solutions and only absorbs the discretisation error.
    """

    name = "ggl"
    description = "stabilised index 2 (GGL): g = 0 and G v = 0"
    n_z = TruckModel.n_p + 2

    def equations(self, x, z, u, a):
        m = self.model
        n = m.n_p
        p, v, w = x[:n], x[n:], z[:n]
        G = m.constraint_jacobian(p)
        alg = ca.vertcat(self._dynamics(p, v, w, z[n], u, a), m.constraint(p), ca.mtimes(G, v))
        return ca.vertcat(v - G.T * z[n + 1], w), alg


class StateSpace(Formulation):
    """State-space ODE: p10 eliminated through g = 0 and λ eliminated (20 states).

    The state is (q, q̇) with q = (p1..p9, p11); the mass matrix is
    configuration-dependent and non-diagonal (inverted exactly).  λ is
    recovered from the eliminated p10 equation.
    """

    name = "state-space"
    description = "state-space ODE, p10 and λ eliminated (20 states)"
    solver = "cvodes"
    n_z = 0

    @property
    def n_x(self) -> int:
        return 2 * len(self.model.state_space_indices)

    def equations(self, x, z, u, a):
        nq = self.n_x // 2
        return self.model.state_space_rhs(x[:nq], x[nq:], u, a), ca.SX(0, 1)

    def consistent_algebraic(self, x, u, a):
        return ca.DM(0, 1)

    def initial_values(self, p0, v0, u0, a0):
        keep = list(self.model.state_space_indices)
        p0 = np.asarray(p0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        return np.concatenate([p0[keep], v0[keep]]), np.zeros(0)

    def project(self, x):
        return x

    def unpack(self, x, z):
        nq = self.n_x // 2
        p, v = self.model.evaluate_many(self.model.full_coordinates, x[:nq], x[nq:])
        return p.T, v.T, None


FORMULATIONS: dict[str, type[Formulation]] = {
    cls.name: cls for cls in (Index3, Index1, StabilizedIndex2, StateSpace)
}


def get_formulation(
    name: str | Formulation, model: TruckModel, lambda_scale: float = 1e-6
) -> Formulation:
    """A formulation by name (``index3``, ``index1``, ``ggl``, ``state-space``)."""
    if isinstance(name, Formulation):
        return name
    try:
        cls = FORMULATIONS[name]
    except KeyError:
        raise ValueError(
            f"unknown formulation {name!r}; choose one of {sorted(FORMULATIONS)}"
        ) from None
    return cls(model, lambda_scale=lambda_scale)
