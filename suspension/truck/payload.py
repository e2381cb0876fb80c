"""The payload: the one rule by which the load on the loading area changes the truck.

The paper's truck carries 11 515 kg on its loading area (m7, with the pitch
inertia I7 = 33 000 kg m²); a real truck also drives empty.  This module is
the only place that turns a payload into :class:`~suspension.TruckParameters`:

* **mass range** — from :data:`EMPTY_PAYLOAD` = 2 500 kg (the loading area
  alone; an *assumption*: the paper gives only the loaded truck) to the
  paper's :data:`PAPER_PAYLOAD` = 11 515 kg;
* **inertia** — I7 scales with m7 at the constant radius of gyration of the
  paper's load, √(33 000 / 11 515) = 1.69 m; the load's centre of gravity
  (the lengths e37, ez1, ez2, hz) is kept: the load is taken as spread over
  the loading area as the paper's is;
* **self-levelling** (``levelled=True``, the toolkit's behaviour) — every
  spring's nominal force Feq is re-solved from the static equilibrium, so
  the truck sits at the design height whatever it carries (the pneumatic
  springs' levelling valves put the air in; that the tyres and the load
  spring are "levelled" too changes nothing dynamically: they are linear);
* **not levelled** (``levelled=False``) — the springs keep the nominal forces
  of the truck at ``reference_mass`` (default: the empty truck, the air charge
  set unladen) and the truck moves to a new rest p*: it sinks as it is loaded
  (at the paper's load the rear spring by 115 mm, the front by 39 mm — more
  than the 100 mm travel: why air suspensions level), and would rise if
  lighter than the reference (springs set for the full load lift the empty
  truck's rear by 307 mm).  p* is solved by SciPy's ``fsolve`` (MINPACK,
  with the exact CasADi Jacobian) on the model's own static equations,
  continued in the load from the reference's rest.  At p* a pneumatic
  spring with reference length l sits at the deflection x*, and its law
  ``(Feq + pa A)((1 + s l)/(1 + s (x + l)))^κ − pa A``
  is *exactly* the law of a levelled spring of length l + x* about its new
  rest.  The not-levelled truck is therefore returned as the levelled truck
  with l13, l23 shortened (or lengthened) by the static deflections, its
  coordinates measured from p*: every simulation, linearisation and design
  of the toolkit then works on it unchanged.  What this neglects is the
  rest attitude's geometry (sin, cos of the pitch angles at p*, up to
  20 mrad); :func:`exact_linearization` linearises at p* itself, and
  ``tests/suspension/truck/test_payload.py`` bounds the difference.

The static deflection also eats travel: a spring sunk by x* reaches its
limit |x*| earlier (:attr:`SunkEquilibrium.deflection` gives it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.lazy_modules import lazy_module
from suspension.truck.equations import DEFAULT_ACTUATORS, PNEUMATIC_ELEMENTS, TruckEquations
from suspension.truck.parameters import TruckParameters
from suspension.truck.state_space import eliminate_constraint
from suspension.validation import is_number

#: SciPy's optimisers (half a second to import), loaded when a payload is solved.
optimize = lazy_module("scipy.optimize")

#: The loading area alone (kg): an assumption, the paper gives only the loaded truck.
EMPTY_PAYLOAD = 2500.0
#: The paper's loading area + load (kg).
PAPER_PAYLOAD = TruckParameters().m7
#: The payload range every payload-aware function accepts (kg).
PAYLOAD_RANGE = (EMPTY_PAYLOAD, PAPER_PAYLOAD)
#: Radius of gyration of the paper's load about its centre (m), kept for every payload.
GYRATION_RADIUS = math.sqrt(TruckParameters().I7 / TruckParameters().m7)


def _check_mass(mass, name: str) -> float:
    lo, hi = PAYLOAD_RANGE
    if not (is_number(mass) and lo <= mass <= hi):
        raise ValueError(
            f"{name} must be a payload in [{lo:g}, {hi:g}] kg (the empty loading area, "
            f"an assumption, to the paper's load), got {mass!r}"
        )
    return float(mass)


def load_inertia(mass: float, parameters: TruckParameters | None = None) -> float:
    """I7 (kg m²) of a load of ``mass`` at the radius of gyration of ``parameters``' load."""
    base = parameters if parameters is not None else TruckParameters()
    return base.I7 * mass / base.m7


def scaled_load(parameters: TruckParameters, mass: float) -> TruckParameters:
    """``parameters`` with m7 = ``mass`` and I7 by the same radius of gyration (no range check).

    The rule behind ``truck.load_mass`` of the study files, which accepts any
    positive mass (a mass outside the physical range is a study's business).
    """
    return parameters.replace(m7=mass, I7=load_inertia(mass, parameters))


@dataclass(frozen=True)
class SunkEquilibrium:
    """The rest of a not-levelled truck.

    Attributes
    ----------
    p : numpy.ndarray
        Coordinates p1..p11 at rest, from the levelled design position (m, rad).
    lam : float
        Load hinge force at rest (N).
    deflection : dict
        Static deflection x* of each pneumatic spring (m; negative: compressed).
    residual : float
        Largest static residual at p* (N, N m or m).
    """

    p: np.ndarray
    lam: float
    deflection: dict[str, float]
    residual: float


#: Steps of the load continuation in :func:`sunk_equilibrium`.
_CONTINUATION_STEPS = 8


def _not_levelled_equations(actual: TruckParameters, reference: TruckParameters, actuators):
    """(p, v, u, a, f, g, f_ref) of ``actual``'s masses on ``reference``'s springs.

    f_ref is the reference truck's own applied forces (its rest is p = 0).

    The force laws do not depend on the masses, so the reference truck's
    element forces (its Feq solved for its own load) are the not-levelled
    truck's; the applied forces add the actual masses' weight.
    """
    ref = TruckEquations(reference, actuators)
    act = TruckEquations(actual, actuators)
    forces = dict(ref.F)
    for i, e in enumerate(ref.actuators):
        forces[e] = forces[e] + ref.a[i]
    f = act.applied(forces, ref.p)
    return ref.p, ref.v, ref.u, ref.a, f, ref.constraint(ref.p), ref.applied(forces, ref.p)


def sunk_equilibrium(
    actual: TruckParameters, reference: TruckParameters, actuators=DEFAULT_ACTUATORS
) -> SunkEquilibrium:
    """The rest p* of ``actual``'s masses on springs set for ``reference`` (SciPy ``fsolve``)."""
    p, v, u, a, f, g, f_ref = _not_levelled_equations(actual, reference, actuators)
    lam, t = ca.SX.sym("lam"), ca.SX.sym("t")
    G = ca.jacobian(g, p)
    at_rest = ca.vertcat(v, u, a)
    # the masses enter only the weights: t from 0 to 1 moves the load from the reference's
    # (whose rest is p = 0) to the actual one, a continuation the solver can follow
    f_t = f_ref + t * (f - f_ref)
    static = ca.substitute(ca.vertcat(f_t - G.T * lam, g), at_rest, ca.DM.zeros(at_rest.shape))
    z = ca.vertcat(p, lam)
    residual_fn = ca.Function("static", [z, t], [static, ca.jacobian(static, z)])
    sol = np.r_[np.zeros(p.shape[0]), TruckEquations(reference, actuators).lam_rest]
    for step in np.linspace(0.0, 1.0, _CONTINUATION_STEPS + 1)[1:]:
        # MINPACK's hybrid Powell method with the exact Jacobian, warm-started from the
        # previous step: a full Newton step from rest overshoots into the springs' singularity
        sol, info, ok, message = optimize.fsolve(
            lambda zz, s=step: np.array(residual_fn(zz, s)[0]).ravel(),
            sol,
            fprime=lambda zz, s=step: np.array(residual_fn(zz, s)[1]),
            full_output=True,
            xtol=1e-12,
        )
    residual = float(np.max(np.abs(info["fvec"])))
    if ok != 1 or not np.isfinite(residual) or residual > 1e-6:
        raise ValueError(
            f"payload: no static rest of the not-levelled truck with m7 = {actual.m7:g} kg "
            f"on springs set for {reference.m7:g} kg (the pneumatic springs would bottom "
            f"out or the solve failed: {message.strip()})"
        )
    x = TruckEquations(reference, actuators).relative_displacements(p, u)
    xfun = ca.Function("x", [p, u], [ca.vertcat(*(x[e] for e in PNEUMATIC_ELEMENTS))])
    x_rest = np.array(xfun(sol[:-1], np.zeros(4))).ravel()
    return SunkEquilibrium(
        sol[:-1], float(sol[-1]), dict(zip(PNEUMATIC_ELEMENTS, x_rest.tolist())), residual
    )


@dataclass(frozen=True)
class Payload:
    """A payload on the loading area, and whether the suspension levels it.

    Parameters
    ----------
    mass : float
        Loading area + load (kg), in :data:`PAYLOAD_RANGE`.
    levelled : bool
        Self-levelling pneumatic springs (the truck at the design height), or
        springs that keep the nominal forces of ``reference_mass``.
    reference_mass : float
        The payload the not-levelled springs are set for (kg), in
        :data:`PAYLOAD_RANGE`; default the empty truck (a heavier one sinks).
    """

    mass: float
    levelled: bool = True
    reference_mass: float = EMPTY_PAYLOAD

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _check_mass(self.mass, "payload mass"))
        object.__setattr__(
            self, "reference_mass", _check_mass(self.reference_mass, "reference_mass")
        )
        if not isinstance(self.levelled, bool):
            raise ValueError(f"levelled must be True or False, got {self.levelled!r}")

    def parameters(self, base: TruckParameters | None = None) -> TruckParameters:
        """The truck's parameters with this payload (``base``: the paper's truck by default)."""
        base = base if base is not None else TruckParameters()
        actual = scaled_load(base, self.mass)
        if self.levelled:
            return actual
        rest = self.rest(base)
        # the spring about its deflected rest is the levelled law with l + x* (module doc)
        lengths = {"l" + e: getattr(base, "l" + e) + rest.deflection[e] for e in PNEUMATIC_ELEMENTS}
        try:
            return actual.replace(**lengths)
        except ValueError:
            raise ValueError(
                f"payload mass {self.mass:g} kg on springs set for {self.reference_mass:g} kg "
                f"compresses the pneumatic springs beyond their length: deflections "
                f"{rest.deflection}"
            ) from None

    def rest(self, base: TruckParameters | None = None) -> SunkEquilibrium:
        """Where the not-levelled truck rests (zero for a levelled one's design height)."""
        base = base if base is not None else TruckParameters()
        return sunk_equilibrium(
            scaled_load(base, self.mass), scaled_load(base, self.reference_mass)
        )


def levelled_parameters(parameters: TruckParameters) -> TruckParameters:
    """``parameters`` with the paper's pneumatic reference lengths: the truck levelled again.

    A not-levelled payload is represented by shorter reference lengths of the
    pneumatic springs (:meth:`Payload.parameters`); designs over the payload
    range start from the levelled truck, so they are the same whether or not
    the truck they run on levels its load.  (Custom reference lengths are
    replaced by the paper's too.)
    """
    paper = TruckParameters()
    return parameters.replace(**{f"l{e}": getattr(paper, f"l{e}") for e in PNEUMATIC_ELEMENTS})


def with_payload(
    parameters: TruckParameters | None,
    mass: float,
    levelled: bool = True,
    reference_mass: float = EMPTY_PAYLOAD,
) -> TruckParameters:
    """``parameters`` (the paper's by default) carrying ``mass`` kg: see :class:`Payload`."""
    return Payload(mass, levelled, reference_mass).parameters(parameters)


def exact_linearization(payload: Payload, base: TruckParameters | None = None):
    """(A, B) of the not-levelled truck's 20-state ODE linearised at its rest p* itself.

    The check of :meth:`Payload.parameters`' equivalent truck: the same state
    order (p1..p9, p11, then their rates), B on the actuator forces.
    """
    base = base if base is not None else TruckParameters()
    actual = scaled_load(base, payload.mass)
    reference = scaled_load(base, payload.reference_mass)
    p, v, u, a, f, g, _ = _not_levelled_equations(actual, reference, DEFAULT_ACTUATORS)
    ss = eliminate_constraint(p, v, u, a, g, f, np.array(actual.masses))
    q_rest = payload.rest(base).p[list(ss.indices)]
    n = len(ss.indices)
    x = ca.SX.sym("x", 2 * n)
    rhs = ss.rhs(x[:n], x[n:], ca.DM.zeros(4), a)
    jac = ca.Function("rest_jacobian", [x, a], [ca.jacobian(rhs, x), ca.jacobian(rhs, a)])
    A, B = jac(np.r_[q_rest, np.zeros(n)], np.zeros(a.shape[0]))
    return np.array(A), np.array(B)
