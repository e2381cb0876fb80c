"""The nonlinear planar truck, written once symbolically in CasADi.

Every numeric evaluation, exact Jacobian and formulation of the plant is
derived from the expressions built here, so there is a single source of
truth for the equations of motion

    ṗ = v,   M v̇ = f(p, v, u, a) − G(p)ᵀ λ,   0 = g(p),

with p1..p11 the coordinates of the paper, u the road inputs at the wheels
and a the actuator forces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .parameters import TruckParameters
from .state_space import eliminate_constraint

if TYPE_CHECKING:
    from .roads import Road

#: The paper's coordinates, in order, with their meaning.
COORDINATES: tuple[tuple[str, str, str], ...] = (
    ("p1", "rear axle vertical displacement", "m"),
    ("p2", "front axle vertical displacement", "m"),
    ("p3", "chassis vertical displacement", "m"),
    ("p4", "chassis pitch angle", "rad"),
    ("p5", "engine vertical displacement", "m"),
    ("p6", "engine pitch angle", "rad"),
    ("p7", "cabin vertical displacement", "m"),
    ("p8", "cabin pitch angle", "rad"),
    ("p9", "seat vertical displacement", "m"),
    ("p10", "load vertical displacement", "m"),
    ("p11", "load pitch angle", "rad"),
)
COORDINATE_NAMES: tuple[str, ...] = tuple(c[0] for c in COORDINATES)

#: Force elements F_ij between bodies i and j (0 is the road).
ELEMENTS: tuple[str, ...] = ("10", "20", "13", "23", "34", "43", "35", "53", "56", "37")
LINEAR_ELEMENTS: tuple[str, ...] = ("10", "20", "34", "43", "35", "53", "56", "37")
PNEUMATIC_ELEMENTS: tuple[str, ...] = ("13", "23")

#: Road inputs at the wheels, in the order the model takes them.
ROAD_INPUTS: tuple[str, ...] = ("u_rear", "u_front", "u_rear_dot", "u_front_dot")

DEFAULT_ACTUATORS: tuple[str, ...] = ("13", "23")
F11_ARMS = ("published", "consistent")
#: Tyre contact laws: the paper's two-way linear spring, or one that lifts off the road.
TYRE_CONTACTS = ("linear", "lift-off")
#: Width ε (N) of the C¹ blend between contact and lift-off in the "lift-off" law.
CONTACT_BLEND = 100.0
TYRE_ELEMENTS: tuple[str, ...] = ("10", "20")


def contact_load(load, blend: float = CONTACT_BLEND):
    """Unilateral tyre load from the linear law's ``load`` (N): C¹, never negative.

    ``load`` above ``blend`` is kept, below ``−blend`` gives 0, and between
    the two a quadratic joins them with matching slope.
    """
    symbolic = isinstance(load, (ca.SX, ca.MX))
    fmax, fmin = (ca.fmax, ca.fmin) if symbolic else (np.maximum, np.minimum)
    q = fmin(fmax(load + blend, 0.0), 2 * blend)
    return q**2 / (4 * blend) + fmax(load - blend, 0.0)


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium p = ṗ = p̈ = 0, u = 0, solved from the linear system.

    Attributes
    ----------
    lam : float
        Constraint force λ of the load hinge at rest (N).
    rest_forces : dict
        Element force F_ij at rest for every element (N).
    Feq : dict
        Nominal forces Feq_ij that enter the force laws (N).
    residual : numpy.ndarray
        f(0, 0) − G(0)ᵀλ for each of the 11 equations (N or N m), evaluated on
        the full nonlinear model with the solved Feq.
    """

    lam: float
    rest_forces: dict[str, float]
    Feq: dict[str, float]
    residual: np.ndarray


class TruckModel:
    """The truck's equations of motion as CasADi functions.

    Parameters
    ----------
    parameters : TruckParameters, optional
        Physical constants; the paper's by default.
    actuators : sequence of str, optional
        Force elements (from :data:`ELEMENTS`) that get an actuator in
        parallel; default the two pneumatic springs ``("13", "23")``.  An
        actuator force adds to the element force F_ij, so a positive force
        pulls bodies i and j together (the sign of a tensile spring force).
    f11_arm : {"published", "consistent"}
        Moment arm of F37 on the load pitch: the paper's ``e37 cos p11``
        (default, the benchmark) or the Newton–Euler-consistent
        ``e37 cos p11 − ez2 sin p11``.
    tyre_contact : {"linear", "lift-off"}
        The paper's two-way linear tyre (default, the benchmark), or a tyre
        that pushes but never pulls: the load L of the linear law becomes
        ``contact_load(L)``, exactly L above ε = :data:`CONTACT_BLEND`, exactly
        zero below −ε and a C¹ quadratic blend between (at most ε/4 = 25 N
        from max(L, 0)).  The equilibrium is unchanged (static loads ≫ ε).

    Attributes
    ----------
    equilibrium : Equilibrium
        Static equilibrium, computed on construction.
    M : numpy.ndarray
        The constant diagonal mass matrix (11 × 11).
    """

    n_p = 11
    n_road = 4

    def __init__(
        self,
        parameters: TruckParameters | None = None,
        actuators: Sequence[str] = DEFAULT_ACTUATORS,
        f11_arm: str = "published",
        tyre_contact: str = "linear",
    ) -> None:
        self.parameters = parameters if parameters is not None else TruckParameters()
        if not isinstance(self.parameters, TruckParameters):
            raise TypeError(
                f"parameters must be a TruckParameters, got {type(self.parameters).__name__}"
            )
        if isinstance(actuators, str):
            actuators = (actuators,)
        actuators = tuple(str(a) for a in actuators)
        bad = [a for a in actuators if a not in ELEMENTS]
        if bad or len(set(actuators)) != len(actuators):
            raise ValueError(
                f"actuators must be distinct force elements from {ELEMENTS}, got {actuators}"
            )
        if f11_arm not in F11_ARMS:
            raise ValueError(f"f11_arm must be one of {F11_ARMS}, got {f11_arm!r}")
        if tyre_contact not in TYRE_CONTACTS:
            raise ValueError(f"tyre_contact must be one of {TYRE_CONTACTS}, got {tyre_contact!r}")
        self.actuators = actuators
        self.f11_arm = f11_arm
        self.tyre_contact = tyre_contact
        self.n_a = len(actuators)
        self.M = np.diag(self.parameters.masses)
        self._build()

    # ------------------------------------------------------------------ #
    # symbolic construction
    # ------------------------------------------------------------------ #
    def _relative_displacements(self, p: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        P = self.parameters
        sin = ca.sin
        return {
            "10": p[0] - u[0],
            "20": p[1] - u[1],
            "13": p[2] + P.a13 * sin(p[3]) - p[0],
            "23": p[2] - P.a23 * sin(p[3]) - p[1],
            "34": p[4] + P.b34 * sin(p[5]) - p[2] + P.a34 * sin(p[3]),
            "43": p[4] - P.b43 * sin(p[5]) - p[2] + P.a43 * sin(p[3]),
            "35": p[6] + P.c35 * sin(p[7]) - p[2] + P.a35 * sin(p[3]),
            "53": p[6] - P.c53 * sin(p[7]) - p[2] + P.a53 * sin(p[3]),
            "56": p[8] - p[6] + P.c56 * sin(p[7]),
            "37": p[9] - P.e37 * sin(p[10]) - P.ez2 * ca.cos(p[10]) - p[2] + P.a37 * sin(p[3]),
        }

    def _applied(self, F: dict[str, ca.SX], p: ca.SX) -> ca.SX:
        """Applied forces f1..f11 from the element forces (all forces vertical)."""
        P = self.parameters
        m, grav = P.masses, P.gravity
        arm11 = P.e37 * ca.cos(p[10])
        if self.f11_arm == "consistent":
            arm11 = arm11 - P.ez2 * ca.sin(p[10])
        return ca.vertcat(
            -F["10"] + F["13"] - m[0] * grav,
            -F["20"] + F["23"] - m[1] * grav,
            -F["13"] - F["23"] + F["34"] + F["43"] + F["35"] + F["53"] + F["37"] - m[2] * grav,
            (
                P.a23 * F["23"]
                - P.a13 * F["13"]
                - P.a37 * F["37"]
                - P.a34 * F["34"]
                - P.a35 * F["35"]
                - P.a43 * F["43"]
                - P.a53 * F["53"]
            )
            * ca.cos(p[3]),
            -F["34"] - F["43"] - m[4] * grav,
            (P.b43 * F["43"] - P.b34 * F["34"]) * ca.cos(p[5]),
            -F["35"] - F["53"] + F["56"] - m[6] * grav,
            (P.c53 * F["53"] - P.c35 * F["35"] - P.c56 * F["56"]) * ca.cos(p[7]),
            -F["56"] - m[8] * grav,
            -F["37"] - m[9] * grav,
            arm11 * F["37"],
        )

    def _constraint(self, p: ca.SX) -> ca.SX:
        P = self.parameters
        return (
            -p[2]
            - P.az1 * ca.sin(p[3])
            - P.az2 * ca.cos(p[3])
            + p[9]
            + P.ez1 * ca.sin(p[10])
            - P.ez2 * ca.cos(p[10])
            + P.hz
        )

    def pneumatic_force(self, x: ca.SX | float, element: str) -> ca.SX | float:
        """Static force law f_j(x) of pneumatic spring ``element`` (13 or 23)."""
        P = self.parameters
        l = P.l13 if element == "13" else P.l23
        paA = P.pa * P.A
        return (self.Feq[element] + paA) * ((1 + P.s * l) / (1 + P.s * (x + l))) ** P.kappa - paA

    def _solve_equilibrium(self) -> None:
        """Solve the linear system in the ten rest forces and λ (p = 0, u = 0)."""
        Fsym = ca.SX.sym("F", len(ELEMENTS))
        lam = ca.SX.sym("lam")
        p0 = ca.DM.zeros(self.n_p)
        F = {e: Fsym[i] for i, e in enumerate(ELEMENTS)}
        G0 = ca.jacobian(self._constraint(self._p), self._p)
        G0 = ca.substitute(G0, self._p, p0)
        balance = ca.substitute(self._applied(F, self._p), self._p, p0) - G0.T * lam
        unknowns = ca.vertcat(Fsym, lam)
        A = ca.evalf(ca.jacobian(balance, unknowns))
        b = -ca.evalf(ca.substitute(balance, unknowns, ca.DM.zeros(unknowns.shape[0])))
        sol = np.linalg.solve(np.array(A), np.array(b)).ravel()
        rest = {e: float(sol[i]) for i, e in enumerate(ELEMENTS)}
        x_rest = ca.Function(
            "x_rest",
            [self._p, self._u],
            [ca.vertcat(*self._relative_displacements(self._p, self._u).values())],
        )
        x0 = np.array(x_rest(p0, ca.DM.zeros(self.n_road))).ravel()
        P = self.parameters
        Feq = {}
        for i, e in enumerate(ELEMENTS):
            # linear: F = k x − Feq; pneumatic: f_j(x_rest = 0) = Feq_j
            Feq[e] = (
                float(getattr(P, "k" + e) * x0[i] - rest[e]) if e in LINEAR_ELEMENTS else rest[e]
            )
        self.Feq = Feq
        self._rest = rest
        self._lam_rest = float(sol[-1])

    def _element_forces(
        self, x: dict[str, ca.SX], p: ca.SX, v: ca.SX, u: ca.SX
    ) -> dict[str, ca.SX]:
        """Force laws F_ij of the ten elements (without actuators)."""
        P = self.parameters
        F = {}
        for e in ELEMENTS:
            # ẋ by the chain rule; the road velocities enter through u̇ = u[2:4]
            xdot = ca.jtimes(x[e], p, v) + ca.jtimes(x[e], u[:2], u[2:])
            d = getattr(P, "d" + e)
            if e in LINEAR_ELEMENTS:
                F[e] = getattr(P, "k" + e) * x[e] + d * xdot - self.Feq[e]
            else:
                F[e] = self.pneumatic_force(x[e], e) + d * xdot
        if self.tyre_contact == "lift-off":
            for e in TYRE_ELEMENTS:
                F[e] = -contact_load(-F[e])  # F_i0 is tensile-positive: the load is −F_i0
        return F

    @property
    def lift_off_load(self) -> float:
        """Tyre load (N) at or below which a wheel is off the road: where the linear law's is 0."""
        return CONTACT_BLEND / 4 if self.tyre_contact == "lift-off" else 0.0

    def _build_result_functions(self, args, names, F, f, G, g, w, lam_kkt, lam) -> None:
        """Everything a simulation result reports, in one pass per time point."""
        v = args[1]
        Minv = 1.0 / np.array(self.parameters.masses)
        F_vec = ca.vertcat(*(F[e] for e in ELEMENTS))
        Gv = ca.mtimes(G, v)
        self.signals = ca.Function(
            "signals",
            args + [lam],
            [Minv * (f - G.T * lam), F_vec, g, Gv],
            names + ["lam"],
            ["w", "F", "g", "Gv"],
            {"cse": True},
        )
        self.signals_kkt = ca.Function(
            "signals_kkt",
            args,
            [w, lam_kkt, F_vec, g, Gv],
            names,
            ["w", "lam", "F", "g", "Gv"],
            {"cse": True},
        )

    def _build(self) -> None:
        P = self.parameters
        p = self._p = ca.SX.sym("p", self.n_p)
        v = self._v = ca.SX.sym("v", self.n_p)
        u = self._u = ca.SX.sym("u", self.n_road)
        a = self._a = ca.SX.sym("a", self.n_a)
        lam = ca.SX.sym("lam")
        self._solve_equilibrium()

        x = self._relative_displacements(p, u)
        F = self._element_forces(x, p, v, u)
        F_total = dict(F)
        for i, e in enumerate(self.actuators):
            F_total[e] = F_total[e] + a[i]

        f = self._applied(F_total, p)
        g = self._constraint(p)
        G = ca.jacobian(g, p)
        gamma = ca.jtimes(ca.mtimes(G, v), p, v)  # (∂(G v)/∂p) v
        Minv = 1.0 / np.array(P.masses)
        # index-1 KKT system [M Gᵀ; G 0][w; λ] = [f; −γ], closed form for one constraint
        GMinv = G * Minv.reshape(1, -1)
        lam_kkt = (ca.mtimes(GMinv, f) + gamma) / ca.mtimes(GMinv, G.T)
        w = Minv * (f - G.T * lam_kkt)

        args = [p, v, u, a]
        names = ["p", "v", "u", "a"]
        self.relative_displacement = ca.Function(
            "relative_displacement", [p, u], [ca.vertcat(*x.values())], ["p", "u"], ["x"]
        )
        self.element_forces = ca.Function(
            "element_forces", args, [ca.vertcat(*(F[e] for e in ELEMENTS))], names, ["F"]
        )
        self.applied_forces = ca.Function("applied_forces", args, [f], names, ["f"])
        self.constraint = ca.Function("constraint", [p], [g], ["p"], ["g"])
        self.constraint_jacobian = ca.Function("constraint_jacobian", [p], [G], ["p"], ["G"])
        self.constraint_curvature = ca.Function(
            "constraint_curvature", [p, v], [gamma], ["p", "v"], ["gamma"]
        )
        self.accelerations = ca.Function("accelerations", args, [w, lam_kkt], names, ["w", "lam"])
        self.accelerations_given_lambda = ca.Function(
            "accelerations_given_lambda",
            args + [lam],
            [Minv * (f - G.T * lam)],
            names + ["lam"],
            ["w"],
        )
        self._maps: dict[tuple[int, int], tuple[ca.Function, ca.Function]] = {}
        self._build_result_functions(args, names, F, f, G, g, w, lam_kkt, lam)
        eq_res = f - G.T * self._lam_rest
        zeros = [ca.DM.zeros(s.shape) for s in args]
        residual = np.array(ca.Function("r", args, [eq_res])(*zeros)).ravel()
        self.equilibrium = Equilibrium(self._lam_rest, dict(self._rest), dict(self.Feq), residual)
        ss = eliminate_constraint(p, v, u, a, g, f, np.array(P.masses))
        self.state_space_indices = ss.indices
        self.state_space_rhs = ss.rhs
        self.state_space_multiplier = ss.multiplier
        self.full_coordinates = ss.full_coordinates
        self.state_space_mass_matrix = ss.mass_matrix

    # ------------------------------------------------------------------ #
    # conveniences
    # ------------------------------------------------------------------ #
    @property
    def wheelbase(self) -> float:
        """Distance between the axles (m): where the rear wheel meets the road."""
        return self.parameters.wheelbase

    def wheel_inputs(self, road: Road, t):
        """Road inputs (u_rear, u_front, u̇_rear, u̇_front) of this truck on ``road`` at ``t``.

        ``t`` a CasADi symbol (4×1 expression) or times (array (N, 4)).
        """
        return road.wheel_inputs(t, self.wheelbase)

    @property
    def symbols(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """The symbols (p, v, u, a) every model function is built on."""
        return self._p, self._v, self._u, self._a

    def evaluate_many(self, fn: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate a model function at N points (arguments with N columns)."""
        n = int(np.shape(args[0])[1])
        # keyed by the function object (kept alive beside its map, so its id stays its
        # own), not by its name: two functions may share a name
        key = (id(fn), n)
        if key not in self._maps:
            self._maps[key] = (fn, fn.map(n))
        out = self._maps[key][1](*args)
        out = out if isinstance(out, (list, tuple)) else [out]
        return [np.array(o) for o in out]

    def project(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Make (p, v) consistent with g = 0 and G v = 0 by setting p10 and v10."""
        p = np.asarray(p, dtype=float).copy()
        v = np.asarray(v, dtype=float).copy()
        keep = list(self.state_space_indices)
        pf, vf = self.full_coordinates(p[keep], v[keep])
        return np.array(pf).ravel(), np.array(vf).ravel()

    def __repr__(self) -> str:
        return (
            f"TruckModel(actuators={self.actuators}, f11_arm={self.f11_arm!r}, "
            f"tyre_contact={self.tyre_contact!r}, "
            f"lambda_rest={self.equilibrium.lam:.4f} N)"
        )
