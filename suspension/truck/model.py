"""The nonlinear planar truck, written once symbolically in CasADi.

Every numeric evaluation, exact Jacobian and formulation of the plant is
derived from the expressions built here, so there is a single source of
truth for the equations of motion

    ṗ = v,   M v̇ = f(p, v, u, a) − G(p)ᵀ λ,   0 = g(p),

with p1..p11 the coordinates of the paper, u the road inputs at the wheels
and a the actuator forces.  The equations themselves are written in
:mod:`suspension.truck.equations`, on the parameters as numbers or as symbols;
this module makes the functions every other part of the toolkit calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from suspension.truck.end_stops import STOP_ELEMENTS, EndStops
from suspension.truck.equations import (
    CONTACT_BLEND,
    DEFAULT_ACTUATORS,
    ELEMENTS,
    F11_ARMS,
    LINEAR_ELEMENTS,
    PNEUMATIC_ELEMENTS,
    TYRE_CONTACTS,
    TYRE_ELEMENTS,
    TruckEquations,
    contact_load,
)
from suspension.truck.parameters import TruckParameters

if TYPE_CHECKING:
    from suspension.roads import Road

__all__ = [
    "CONTACT_BLEND",
    "COORDINATES",
    "COORDINATE_NAMES",
    "DEFAULT_ACTUATORS",
    "ELEMENTS",
    "F11_ARMS",
    "LINEAR_ELEMENTS",
    "PNEUMATIC_ELEMENTS",
    "ROAD_INPUTS",
    "STOP_ELEMENTS",
    "TYRE_CONTACTS",
    "TYRE_ELEMENTS",
    "EndStops",
    "Equilibrium",
    "TruckModel",
    "contact_load",
    "model_functions",
]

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

#: Road inputs at the wheels, in the order the model takes them.
ROAD_INPUTS: tuple[str, ...] = ("u_rear", "u_front", "u_rear_dot", "u_front_dot")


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
    end_stops : EndStops or None
        None (default): the paper's truck, without stops.  An
        :class:`~suspension.truck.end_stops.EndStops`: bump and rebound stops
        in parallel with the pneumatic springs 13 and 23, acting on the same
        bodies (axle and chassis) in the sign of F_ij.  They are not engaged at
        rest and join zero with zero slope, so the equilibrium and the
        linearisation are the paper's; their forces are the signals
        ``stop13`` and ``stop23``, not part of ``F13`` and ``F23``.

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
        end_stops: EndStops | None = None,
    ) -> None:
        self.parameters = parameters if parameters is not None else TruckParameters()
        if not isinstance(self.parameters, TruckParameters):
            raise TypeError(
                f"parameters must be a TruckParameters, got {type(self.parameters).__name__}"
            )
        eq = TruckEquations(self.parameters, actuators, f11_arm, tyre_contact, end_stops)
        self.actuators = eq.actuators
        self.f11_arm = f11_arm
        self.tyre_contact = tyre_contact
        #: The end stops (None: the paper's truck, without).
        self.end_stops: EndStops | None = eq.end_stops
        self.n_a = eq.n_a
        self.M = np.diag(self.parameters.masses)
        self._equations = eq
        self._build(eq)

    @property
    def equations(self) -> TruckEquations:
        """The symbolic equations every function of this model was made from."""
        return self._equations

    def pneumatic_force(self, x: ca.SX | float, element: str) -> ca.SX | float:
        """Static force law f_j(x) of pneumatic spring ``element`` (13 or 23)."""
        return self._equations.pneumatic_force(x, element)

    @property
    def definition(self) -> tuple | None:
        """What this truck's equations are made from, as a hashable key; None for a subclass.

        Two plain ``TruckModel`` objects with equal definitions have the same
        equations: what is derived from them alone (Jacobians at rest, an MPC's or
        an estimator's generated functions) may be kept and shared between them.  A
        subclass may change the equations, so it has no definition here.
        """
        if type(self) is not TruckModel:
            return None
        key = (self.parameters, self.actuators, self.f11_arm, self.tyre_contact, self.end_stops)
        try:
            hash(key)
        except TypeError:
            return None
        return key

    @property
    def lift_off_load(self) -> float:
        """Tyre load (N) at or below which a wheel is off the road: where the linear law's is 0."""
        return CONTACT_BLEND / 4 if self.tyre_contact == "lift-off" else 0.0

    def _build(self, eq: TruckEquations) -> None:
        self._p, self._v, self._u, self._a = eq.p, eq.v, eq.u, eq.a
        self.Feq = eq.Feq
        self._rest = eq.rest
        self._lam_rest = eq.lam_rest
        for name, fn in model_functions(eq).items():
            setattr(self, name, fn)
        self._maps: dict[tuple[int, int], tuple[ca.Function, ca.Function]] = {}
        args = [eq.p, eq.v, eq.u, eq.a]
        eq_res = eq.f - eq.G.T * self._lam_rest
        zeros = [ca.DM.zeros(s.shape) for s in args]
        residual = np.array(ca.Function("r", args, [eq_res])(*zeros)).ravel()
        self.equilibrium = Equilibrium(self._lam_rest, dict(self._rest), dict(self.Feq), residual)
        ss = eq.state_space()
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
        mapped = self._maps[key][1]
        # through CasADi's buffer interface: NumPy memory in and out, no DM conversions
        # (those cost more than the evaluation itself on a long run)
        buffer, trigger = mapped.buffer()
        inputs = [np.asarray(a, dtype=float).ravel(order="F") for a in args]
        outputs = [np.empty(mapped.nnz_out(i)) for i in range(mapped.n_out())]
        for i, a in enumerate(inputs):
            if a.size != mapped.nnz_in(i):
                raise ValueError(
                    f"{fn.name()} input {i} has {a.size} values, expected {mapped.nnz_in(i)}"
                )
            buffer.set_arg(i, memoryview(a))
        for i, o in enumerate(outputs):
            buffer.set_res(i, memoryview(o))
        trigger()
        return [o.reshape(mapped.sparsity_out(i).shape, order="F") for i, o in enumerate(outputs)]

    def project(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Make (p, v) consistent with g = 0 and G v = 0 by setting p10 and v10."""
        p = np.asarray(p, dtype=float).copy()
        v = np.asarray(v, dtype=float).copy()
        keep = list(self.state_space_indices)
        pf, vf = self.full_coordinates(p[keep], v[keep])
        return np.array(pf).ravel(), np.array(vf).ravel()

    def __repr__(self) -> str:
        stops = "" if self.end_stops is None else f"end_stops={self.end_stops!r}, "
        return (
            f"TruckModel(actuators={self.actuators}, f11_arm={self.f11_arm!r}, "
            f"tyre_contact={self.tyre_contact!r}, {stops}"
            f"lambda_rest={self.equilibrium.lam:.4f} N)"
        )


def model_functions(eq: TruckEquations) -> dict[str, ca.Function]:
    """The model's functions of (p, v, u, a) — and of P last, on symbolic parameters."""
    p, v, u, a = eq.p, eq.v, eq.u, eq.a
    lam = ca.SX.sym("lam")
    args, names = [p, v, u, a], ["p", "v", "u", "a"]
    F_vec = ca.vertcat(*(eq.F[e] for e in ELEMENTS))
    stops = ca.vertcat(*(eq.stop[e] for e in STOP_ELEMENTS))
    Gv = ca.mtimes(eq.G, v)
    w_given = eq.Minv * (eq.f - eq.G.T * lam)
    fn = eq.function
    x = ca.vertcat(*eq.x.values())
    return {
        "relative_displacement": fn("relative_displacement", [p, u], [x], ["p", "u"], ["x"]),
        "element_forces": fn("element_forces", args, [F_vec], names, ["F"]),
        "stop_forces": fn("stop_forces", [p, v, u], [stops], ["p", "v", "u"], ["stop"]),
        "applied_forces": fn("applied_forces", args, [eq.f], names, ["f"]),
        "constraint": fn("constraint", [p], [eq.g], ["p"], ["g"]),
        "constraint_jacobian": fn("constraint_jacobian", [p], [eq.G], ["p"], ["G"]),
        "constraint_curvature": fn(
            "constraint_curvature", [p, v], [eq.gamma], ["p", "v"], ["gamma"]
        ),
        "accelerations": fn("accelerations", args, [eq.w, eq.lam_kkt], names, ["w", "lam"]),
        "accelerations_given_lambda": fn(
            "accelerations_given_lambda", args + [lam], [w_given], names + ["lam"], ["w"]
        ),
        # everything a simulation result reports, in one pass per time point
        "signals": fn(
            "signals",
            args + [lam],
            [w_given, F_vec, eq.g, Gv],
            names + ["lam"],
            ["w", "F", "g", "Gv"],
            {"cse": True},
        ),
        "signals_kkt": fn(
            "signals_kkt",
            args,
            [eq.w, eq.lam_kkt, F_vec, eq.g, Gv],
            names,
            ["w", "lam", "F", "g", "Gv"],
            {"cse": True},
        ),
    }
