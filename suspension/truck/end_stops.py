"""Suspension end stops: the bump and rebound stops beside the pneumatic springs 13 and 23.

The paper's truck has none: its pneumatic springs are the only elements
between axles and chassis, so on a rough road a wheel that leaves the road
falls until the spring holds it (347 mm of rebound travel on ISO class E at
20 m/s), and a compression stiffens only as the spring bottoms out at
x = −(l + 1/s) ≈ −186 mm.  :class:`EndStops` adds, in parallel with each
spring, the elastomer stop a truck axle has (a rubber or polyurethane bump
stop in compression, a rebound stop in extension), as one smooth law in the
one symbolic model, like the tyre lift-off law.

The stop law, for the deflection x = x13 or x23 and its rate ẋ, in the sign
of the element forces F_ij (tensile-positive: a positive force pulls axle and
chassis together)::

    δ_r = max(x − c, 0),   δ_b = max(−x − c, 0)           (penetration, rebound / bump)
    ψ(δ) = (δ / δ_ref)^n                                  (progressive, n >= 2)
    h(r) = max(1 + α r, 0)                                (Hunt–Crossley damping)
    F_stop = F_ref · [ψ(δ_r) h(ẋ) − ψ(δ_b) h(−ẋ)]

F_ref is the stop's force at δ_ref (one per axle).  The force is zero inside
the clearance c and, with n >= 2, joins zero with zero slope: it is C¹ in x
(C^(n−1) for an integer n), so the static equilibrium, the linearisation at
rest and every linear design are those of the paper's truck.  The damping
multiplies the elastic force (Hunt and Crossley's contact law), so it too
starts from zero at engagement — no force jump on impact — and, cut at zero,
never pulls the bodies back into the stop.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.defaults import TRAVEL_LIMIT
from suspension.validation import check_number, check_positive

#: The elements with an end stop in parallel: the primary suspension, whose travel is scored.
STOP_ELEMENTS: tuple[str, ...] = ("13", "23")
#: A stop force above this (N) counts as contact: impacts are entries into it.
CONTACT_THRESHOLD = 100.0


@dataclass(frozen=True)
class EndStops:
    """Bump and rebound stops of the primary suspension (elements 13 and 23).

    Parameters
    ----------
    clearance : float
        Travel from the design height (x = 0) at which a stop engages, each
        way, bump and rebound (m); default the toolkit's travel limit
        :data:`~suspension.defaults.TRAVEL_LIMIT` = 0.1 m.  It must be below
        the pneumatic springs' bottoming at l + 1/s ≈ 0.186 m.
    reference_penetration : float
        Penetration δ_ref past the clearance at which the stop's static force
        is its reference force (m); default 0.02 m.
    reference_force_rear, reference_force_front : float
        The static stop force at ``reference_penetration`` (N) of the rear (13)
        and front (23) stop; default 110 kN and 50 kN, about the static loads
        the two springs carry (108.4 kN and 48.0 kN, the reference table's
        Feq13 and Feq23): a stop that takes its axle's static load in 20 mm.
    exponent : float
        Power n of the penetration (>= 2: the force and its slope are zero at
        engagement); default 3, a progressive (stiffening) stop.
    damping : float
        Hunt–Crossley damping factor α (s/m): the stop force is multiplied by
        1 + α δ̇ while it is compressed (δ̇ the rate of penetration) and never
        falls below zero; default 0.75 s/m.
    max_penetration : float
        Penetration at which a stop is taken to be solid, its usable stroke
        (m); default 0.04 m.  A travel beyond ``clearance + max_penetration``
        is no real truck's (:func:`suspension.metrics.implausible`).  At the
        defaults the static force there is (40/20)³ = 8 times the reference
        force: 880 kN rear, 400 kN front.

    Notes
    -----
    The defaults are assumptions, not measurements of the paper's truck, which
    has no stops.  Their orders of magnitude: a truck axle's elastomer bump
    stop is sized to take a multiple of the axle's static load over a few
    centimetres; a cubic law is the usual fit of such a stop's progressive
    force–deflection curve; and with the Hunt–Crossley relation
    α = 3(1 − e)/(2 v) (K. H. Hunt, F. R. E. Crossley, "Coefficient of
    restitution interpreted as damping in vibroimpact", J. Appl. Mech. 42
    (1975) 440–445), α = 0.75 s/m is a coefficient of restitution e = 0.5 at
    an impact speed v = 1 m/s, that of a rubber or polyurethane stop.  The
    stiffness at δ_ref is n F_ref/δ_ref = 16.5 MN/m rear, against 0.78 MN/m of
    the pneumatic spring at rest and 4.4 MN/m of the tyre.  A hanging axle
    (its wheel off the road) rests on its rebound stop, pushed down by its
    weight (14 kN rear) and by the air spring, which still pushes at full
    rebound (62 kN rear at x13 = 0.1 m): about 18 mm of penetration at the
    defaults.

    Raises
    ------
    ValueError
        (:class:`~suspension.validation.InvalidValue`) for a parameter that is
        not a finite number in its range, naming it and the range.
    """

    clearance: float = TRAVEL_LIMIT
    reference_penetration: float = 0.02
    reference_force_rear: float = 110e3
    reference_force_front: float = 50e3
    exponent: float = 3.0
    damping: float = 0.75
    max_penetration: float = 0.04

    def __post_init__(self) -> None:
        checked = {
            "clearance": check_positive("clearance", self.clearance, "m"),
            "reference_penetration": check_positive(
                "reference_penetration", self.reference_penetration, "m"
            ),
            "reference_force_rear": check_positive(
                "reference_force_rear", self.reference_force_rear, "N"
            ),
            "reference_force_front": check_positive(
                "reference_force_front", self.reference_force_front, "N"
            ),
            "exponent": check_number("exponent", self.exponent, low=2.0),
            "damping": check_positive("damping", self.damping, "s/m", allow_zero=True),
            "max_penetration": check_positive("max_penetration", self.max_penetration, "m"),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)  # as floats: one hash for 0.1 and 0.1

    def reference_force(self, element: str) -> float:
        """F_ref (N) of the stop beside ``element`` ("13" rear, "23" front)."""
        if element not in STOP_ELEMENTS:
            raise ValueError(f"element must be one of {STOP_ELEMENTS}, got {element!r}")
        return self.reference_force_rear if element == "13" else self.reference_force_front

    @property
    def reach(self) -> float:
        """Travel (m) at which a stop is solid: ``clearance + max_penetration``."""
        return self.clearance + self.max_penetration

    def force(self, x, xdot, element: str):
        """Stop force beside ``element`` (N, the sign of F_ij) at deflection x, rate ẋ.

        ``x`` and ``xdot`` CasADi expressions (the force is one) or numbers /
        arrays (NumPy, element-wise).
        """
        symbolic = isinstance(x, (ca.SX, ca.MX)) or isinstance(xdot, (ca.SX, ca.MX))
        fmax = ca.fmax if symbolic else np.maximum
        c, d_ref, n, alpha = self.clearance, self.reference_penetration, self.exponent, self.damping
        rebound = (fmax(x - c, 0.0) / d_ref) ** n
        bump = (fmax(-x - c, 0.0) / d_ref) ** n
        return self.reference_force(element) * (
            rebound * fmax(1.0 + alpha * xdot, 0.0) - bump * fmax(1.0 - alpha * xdot, 0.0)
        )

    def static_force(self, penetration: float, element: str) -> float:
        """The static force (N, magnitude) of a stop compressed by ``penetration`` (m)."""
        delta = max(float(penetration), 0.0)
        return self.reference_force(element) * (delta / self.reference_penetration) ** self.exponent

    def describe(self) -> str:
        """One line (ASCII, for generated code and FMUs): the law and its numbers."""
        return (
            f"end stops {1e3 * self.clearance:g} mm each way from the design height, "
            f"{self.reference_force_rear / 1e3:g} kN "
            f"rear / {self.reference_force_front / 1e3:g} kN front at "
            f"{1e3 * self.reference_penetration:g} mm penetration, power {self.exponent:g}, "
            f"damping {self.damping:g} s/m, solid at {1e3 * self.max_penetration:g} mm"
        )


def check_end_stops(end_stops) -> EndStops | None:
    """``end_stops`` if it is an :class:`EndStops` or None, else a TypeError."""
    if end_stops is not None and not isinstance(end_stops, EndStops):
        raise TypeError(f"end_stops must be an EndStops or None, got {type(end_stops).__name__}")
    return end_stops


__all__ = ["CONTACT_THRESHOLD", "STOP_ELEMENTS", "EndStops", "check_end_stops"]
