"""The truck's equations, built on its parameters as numbers or as CasADi symbols.

One builder for both: :class:`~suspension.truck.model.TruckModel` builds it on a
:class:`~suspension.truck.parameters.TruckParameters` (numbers folded into the
expressions), the exported C code and FMU on a
:class:`~suspension.truck.parameters.SymbolicParameters` (one SX vector P, then an
extra input of every function).  With symbols the static equilibrium — the
nominal forces Feq from the 11 × 11 linear system — is solved symbolically
too, so that a changed mass moves the equilibrium forces with it.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension.truck.end_stops import STOP_ELEMENTS, EndStops, check_end_stops
from suspension.truck.parameters import SymbolicParameters, TruckParameters
from suspension.truck.state_space import StateSpaceFunctions, eliminate_constraint

#: Force elements F_ij between bodies i and j (0 is the road).
ELEMENTS: tuple[str, ...] = ("10", "20", "13", "23", "34", "43", "35", "53", "56", "37")
LINEAR_ELEMENTS: tuple[str, ...] = ("10", "20", "34", "43", "35", "53", "56", "37")
PNEUMATIC_ELEMENTS: tuple[str, ...] = ("13", "23")
TYRE_ELEMENTS: tuple[str, ...] = ("10", "20")

DEFAULT_ACTUATORS: tuple[str, ...] = ("13", "23")
F11_ARMS = ("published", "consistent")
#: Tyre contact laws: the paper's two-way linear spring, or one that lifts off the road.
TYRE_CONTACTS = ("linear", "lift-off")
#: Width ε (N) of the C¹ blend between contact and lift-off in the "lift-off" law.
CONTACT_BLEND = 100.0


def contact_load(load, blend: float = CONTACT_BLEND):
    """Unilateral tyre load from the linear law's ``load`` (N): C¹, never negative.

    ``load`` above ``blend`` is kept, below ``−blend`` gives 0, and between
    the two a quadratic joins them with matching slope.
    """
    symbolic = isinstance(load, (ca.SX, ca.MX))
    fmax, fmin = (ca.fmax, ca.fmin) if symbolic else (np.maximum, np.minimum)
    q = fmin(fmax(load + blend, 0.0), 2 * blend)
    return q**2 / (4 * blend) + fmax(load - blend, 0.0)


def check_options(actuators: Sequence[str], f11_arm: str, tyre_contact: str) -> tuple[str, ...]:
    """The actuators as a tuple of element names, once the three options are checked."""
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
    return actuators


def check_stops_before_bottoming(end_stops: EndStops, parameters: TruckParameters) -> None:
    """A ValueError if a stop would engage only after its pneumatic spring bottoms out."""
    for e in STOP_ELEMENTS:
        bottom = getattr(parameters, "l" + e) + 1.0 / parameters.s
        if end_stops.clearance >= bottom:
            raise ValueError(
                f"end_stops: clearance must be below the bottoming of pneumatic spring {e} "
                f"at l{e} + 1/s = {1e3 * bottom:.1f} mm, got {1e3 * end_stops.clearance:g} mm"
            )


class TruckEquations:
    """The symbolic truck: coordinates p, velocities v, road u, actuator forces a.

    Parameters
    ----------
    parameters : TruckParameters or SymbolicParameters
        Numbers (the expressions hold them as constants) or symbols (every
        function built by :meth:`function` takes their vector P last).
    actuators, f11_arm, tyre_contact, end_stops
        As for :class:`~suspension.truck.model.TruckModel`.

    Attributes
    ----------
    x, F : dict
        Relative displacements and element forces (without actuators or end
        stops) by element.
    stop : dict
        End-stop force beside elements 13 and 23 (zero without end stops),
        in the sign of F_ij; it acts on the bodies of its element.
    f, g, G, gamma : casadi.SX
        Applied forces, constraint, its gradient and (∂(G v)/∂p) v.
    w, lam_kkt : casadi.SX
        Accelerations and λ of the index-1 system.
    Feq, rest : dict
        Nominal forces and element forces at rest (floats, or SX in P).
    lam_rest : float or casadi.SX
        λ at rest.
    """

    n_p = 11
    n_road = 4

    def __init__(
        self,
        parameters: TruckParameters | SymbolicParameters,
        actuators: Sequence[str] = DEFAULT_ACTUATORS,
        f11_arm: str = "published",
        tyre_contact: str = "linear",
        end_stops: EndStops | None = None,
    ) -> None:
        self.P = parameters
        self.symbolic = isinstance(parameters, SymbolicParameters)
        self.actuators = check_options(actuators, f11_arm, tyre_contact)
        self.f11_arm, self.tyre_contact = f11_arm, tyre_contact
        self.end_stops = check_end_stops(end_stops)
        if self.end_stops is not None and not self.symbolic:
            check_stops_before_bottoming(self.end_stops, parameters)
        self.n_a = len(self.actuators)
        p = self.p = ca.SX.sym("p", self.n_p)
        v = self.v = ca.SX.sym("v", self.n_p)
        u = self.u = ca.SX.sym("u", self.n_road)
        a = self.a = ca.SX.sym("a", self.n_a)
        self.Feq, self.rest, self.lam_rest = self._solve_equilibrium()
        self.x = self.relative_displacements(p, u)
        self.F = self._element_forces(self.x, p, v, u)
        self.stop = self._stop_forces(self.x, p, v, u)
        F_total = dict(self.F)
        if self.end_stops is not None:  # in parallel with the springs: on the same bodies
            for e in STOP_ELEMENTS:
                F_total[e] = F_total[e] + self.stop[e]
        for i, e in enumerate(self.actuators):
            F_total[e] = F_total[e] + a[i]
        self.f = self.applied(F_total, p)
        self.g = self.constraint(p)
        self.G = ca.jacobian(self.g, p)
        self.gamma = ca.jtimes(ca.mtimes(self.G, v), p, v)  # (∂(G v)/∂p) v
        masses = self.P.masses
        self.Minv = 1.0 / (ca.vertcat(*masses) if self.symbolic else np.array(masses))
        # index-1 KKT system [M Gᵀ; G 0][w; λ] = [f; −γ], closed form for one constraint
        GMinv = self.G * (self.Minv.T if self.symbolic else self.Minv.reshape(1, -1))
        self.lam_kkt = (ca.mtimes(GMinv, self.f) + self.gamma) / ca.mtimes(GMinv, self.G.T)
        self.w = self.Minv * (self.f - self.G.T * self.lam_kkt)

    # ------------------------------------------------------------------ #
    # the equations of the reference page
    # ------------------------------------------------------------------ #
    def relative_displacements(self, p: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        """x_ij of the ten force elements."""
        P = self.P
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

    def applied(self, F: dict[str, ca.SX], p: ca.SX) -> ca.SX:
        """Applied forces f1..f11 from the element forces (all forces vertical)."""
        P = self.P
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

    def constraint(self, p: ca.SX) -> ca.SX:
        """The load hinge g(p)."""
        P = self.P
        return (
            -p[2]
            - P.az1 * ca.sin(p[3])
            - P.az2 * ca.cos(p[3])
            + p[9]
            + P.ez1 * ca.sin(p[10])
            - P.ez2 * ca.cos(p[10])
            + P.hz
        )

    def pneumatic_force(self, x, element: str):
        """Static force law f_j(x) of pneumatic spring ``element`` (13 or 23)."""
        P = self.P
        l = P.l13 if element == "13" else P.l23
        paA = P.pa * P.A
        return (self.Feq[element] + paA) * ((1 + P.s * l) / (1 + P.s * (x + l))) ** P.kappa - paA

    def _solve_equilibrium(self) -> tuple[dict, dict, float | ca.SX]:
        """Feq, the rest forces and λ from the linear system at p = 0, u = 0."""
        p, u = self.p, self.u
        Fsym = ca.SX.sym("F", len(ELEMENTS))
        lam = ca.SX.sym("lam")
        p0 = ca.DM.zeros(self.n_p)
        F = {e: Fsym[i] for i, e in enumerate(ELEMENTS)}
        G0 = ca.substitute(ca.jacobian(self.constraint(p), p), p, p0)
        balance = ca.substitute(self.applied(F, p), p, p0) - G0.T * lam
        unknowns = ca.vertcat(Fsym, lam)
        A = ca.jacobian(balance, unknowns)
        b = -ca.substitute(balance, unknowns, ca.DM.zeros(unknowns.shape[0]))
        at_rest = ca.vertcat(*self.relative_displacements(p, u).values())
        x0 = ca.substitute(at_rest, ca.vertcat(p, u), ca.DM.zeros(self.n_p + self.n_road))
        if self.symbolic:
            sol = ca.solve(A, b)  # in the parameters: Feq follows any change of them
        else:
            sol = np.linalg.solve(np.array(ca.evalf(A)), np.array(ca.evalf(b))).ravel()
            sol, x0 = [float(s) for s in sol], np.array(ca.evalf(x0)).ravel()
        rest = {e: sol[i] for i, e in enumerate(ELEMENTS)}
        # linear: F = k x − Feq; pneumatic: f_j(x_rest = 0) = Feq_j
        Feq = {
            e: getattr(self.P, "k" + e) * x0[i] - rest[e] if e in LINEAR_ELEMENTS else rest[e]
            for i, e in enumerate(ELEMENTS)
        }
        if not self.symbolic:
            Feq = {e: float(value) for e, value in Feq.items()}
        return Feq, rest, sol[-1]

    def _element_forces(
        self, x: dict[str, ca.SX], p: ca.SX, v: ca.SX, u: ca.SX
    ) -> dict[str, ca.SX]:
        """Force laws F_ij of the ten elements (without actuators)."""
        P = self.P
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

    def _stop_forces(self, x: dict[str, ca.SX], p: ca.SX, v: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        """End-stop forces beside 13 and 23 (:meth:`EndStops.force`); zeros without stops."""
        if self.end_stops is None:
            return {e: ca.SX(0.0) for e in STOP_ELEMENTS}
        return {
            e: self.end_stops.force(x[e], ca.jtimes(x[e], p, v) + ca.jtimes(x[e], u[:2], u[2:]), e)
            for e in STOP_ELEMENTS
        }

    # ------------------------------------------------------------------ #
    # functions
    # ------------------------------------------------------------------ #
    def function(
        self,
        name: str,
        inputs: list[ca.SX],
        outputs: list[ca.SX],
        in_names: list[str],
        out_names: list[str],
        options: dict | None = None,
    ) -> ca.Function:
        """A CasADi function of ``inputs`` (and, with symbolic parameters, of P last)."""
        if self.symbolic:
            inputs, in_names = [*inputs, self.P.vector], [*in_names, "P"]
        return ca.Function(name, inputs, outputs, in_names, out_names, options or {})

    def state_space(self) -> StateSpaceFunctions:
        """The 20-state ODE: p10 and λ eliminated (functions of P last when symbolic)."""
        masses = ca.vertcat(*self.P.masses) if self.symbolic else np.array(self.P.masses)
        extra = self.P.vector if self.symbolic else None
        return eliminate_constraint(
            self.p, self.v, self.u, self.a, self.g, self.f, masses, parameters=extra
        )
