"""H-infinity robust to the payload: the payload range as an additive uncertainty.

python-control and slycot give the synthesis (SLICOT ``SB10FD`` for a given
γ, each result checked by an independent closed-loop norm) and the frequency
responses; written here are the uncertainty channel and the search around
them (Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
ch. 7–8):

1. **Cover** (:mod:`controllers.design.payload_cover`).  The generalised plant of
   :func:`controllers.hinf.generalized_plant` — in the w-plane for the sampled
   loop, exactly as :class:`~controllers.hinf.HInfinity` builds it — for each
   payload of :data:`COVER_PAYLOADS` (9 loads: the 5 of
   :data:`~controllers.payload_lqg.PAYLOAD_GRID` and their midpoints); the error
   of its loop block G (u → y) against the nominal one bounded by a fitted
   weight w(s): G_i = G_0 + w Δ, ‖Δ‖∞ ≤ 1.  Additive: an input-multiplicative
   cover of a tall plant (5 sensors, 2 forces) holds only if the error lies
   in G's range, and here it does not; an output-multiplicative one holds,
   but its channel needs a copy of the plant (twice the states) and gave no
   better a design.
2. **Nominal.**  The Chebyshev centre of the cover (the payload whose error
   bound has the least peak): 5 881 kg, not the mid-range 7 008 kg, because
   the plant moves as 1/m.  From the full truck the cover is 53 % wider and
   the robust design's guaranteed γ 24 % worse (realistic mode).
3. **Synthesis.**  Added to the nominal plant: z_Δ = d·w(s)·u, and w_Δ/d on
   the measurements; the performance outputs scaled by c.  ‖T‖∞ ≤ 1 gives
   ‖w K S‖∞ ≤ 1 with K S = K (I − G K)⁻¹, the small-gain condition of
   robust stability for every payload of the cover (G_0 + ε E_i is stable
   for ε ∈ [0, 1] and σ̄(ε E_i K S) < 1, so det(I − (G_0 + ε E_i) K) keeps
   its Nyquist count), and a nominal
   performance norm ≤ 1/c.  The D-scale d leaves the RS block alone and
   trades the cross terms (the force the road asks for, weighted by w; w_Δ
   as sensor noise); at d = 1 no controller beats the passive γ.  Taken: the
   largest c (bisection between the passive truck's 1/γ and the nominal
   design's) over d on a log grid, refined around the best, of a controller
   that is stable on its own: the force limit opens the loop, and an unstable
   controller then winds up (one at 15 m/s held its command at the limit 94 %
   of the time).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.design.payload_cover import WEIGHT_ORDERS, payload_cover
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS
from controllers.hinf import (
    HINF_SHAPING,
    HINF_WEIGHTS,
    HInfinity,
    HInfShaping,
    check_latency,
    loop_plant,
    verified_hinfsyn,
)
from controllers.payload_lqg import paper_truck
from suspension import TruckModel, defaults
from suspension.lazy_modules import control
from suspension.truck.payload import PAPER_PAYLOAD, PAYLOAD_RANGE, levelled_parameters, with_payload
from suspension.validation import check_number, is_number

#: Payloads whose plants the cover bounds (kg): PAYLOAD_GRID and its midpoints.
COVER_PAYLOADS = tuple(float(m) for m in np.linspace(*PAYLOAD_RANGE, 9))
#: D-scales tried, then refined around the best.
D_SCALES = tuple(np.geomspace(1e-3, 1.0, 7))
ROBUST_HINF_CONTROLLERS = ("hinf-nominal", "hinf-robust")


def uncertain_plant(
    P: control.StateSpace,
    weight: control.TransferFunction,
    nmeas: int,
    ncon: int,
    c: float,
    d: float,
) -> control.StateSpace:
    """P with the additive channel: inputs [w_Δ; w; u], outputs [z_Δ; c·z; y].

    z_Δ = d·w(s)·u, y gains w_Δ/d; the weight's states come last.
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    n, nw, nz = A.shape[0], B.shape[1] - ncon, C.shape[0] - nmeas
    W = control.ss(weight)
    W = control.append(*[W] * ncon) if ncon > 1 else W
    Aw, Bw, Cw, Dw = (np.asarray(M, dtype=float) for M in (W.A, W.B, W.C, W.D))
    m = Aw.shape[0]
    An = np.block([[A, np.zeros((n, m))], [np.zeros((m, n)), Aw]])
    Bn = np.block([[np.zeros((n, nmeas)), B], [np.zeros((m, nmeas + nw)), Bw.reshape(m, ncon)]])
    Cn = np.block(
        [
            [np.zeros((ncon, n)), d * Cw.reshape(ncon, m)],
            [c * C[:nz], np.zeros((nz, m))],
            [C[nz:], np.zeros((nmeas, m))],
        ]
    )
    Dn = np.block(
        [
            [np.zeros((ncon, nmeas + nw)), d * Dw],
            [np.zeros((nz, nmeas)), c * D[:nz]],
            [np.eye(nmeas) / d, D[nz:]],
        ]
    )
    return control.ss(An, Bn, Cn, Dn)


def achieves(P: control.StateSpace, nmeas: int, ncon: int, gamma: float = 1.0):
    """A stable controller with ‖F_l(P, K)‖∞ ≤ γ, checked independently, or None.

    SLICOT ``SB10FD`` (one γ) through slycot: ``SB10AD``, which
    :func:`~controllers.hinf.verified_hinfsyn` uses, rejects some of these
    augmented plants at any γ (seen with an odd count of zero performance
    rows and extra measurement noise channels), ``SB10FD`` does not.
    """
    from slycot import sb10fd

    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    try:
        out = sb10fd(A.shape[0], B.shape[1], C.shape[0], ncon, nmeas, gamma, A, B, C, D)
    except Exception:  # slycot raises when γ is not achievable
        return None
    K = control.ss(*out[:4])
    # a controller unstable on its own winds up whenever the force limit opens the loop
    # (at 15 m/s one drove its command to the limit 94 % of the time): stable ones only
    if np.any(np.real(K.poles()) >= 0):
        return None
    CL = P.lft(K, nu=ncon, ny=nmeas)
    if np.any(np.real(CL.poles()) >= 0):
        return None
    return K if control.system_norm(CL, p="inf") <= gamma * (1 + 1e-6) else None


@dataclass(frozen=True)
class RobustDesign:
    """The robust synthesis' result.

    Attributes
    ----------
    K : control.StateSpace
        The controller (scaled sensors in, scaled forces out).
    performance_scale : float
        c: the nominal performance H∞ norm is ≤ 1/c.
    d_scale : float
        The D-scaling of the uncertainty channel.
    rs_norm : float
        ‖w K S‖∞ on the nominal plant (< 1: robustly stable over the cover).
    nominal_norm : float
        ‖F_l(P_0, K)‖∞: the performance channel on the nominal plant.
    """

    K: control.StateSpace
    performance_scale: float
    d_scale: float
    rs_norm: float
    nominal_norm: float


def _largest_scale(P, weight, nmeas, ncon, d, c_lo, c_hi, steps=8):
    """(c, K): the largest performance scale in [c_lo, c_hi] with ‖T‖∞ ≤ 1, bisected."""
    best = None
    for _ in range(steps):
        c = 0.5 * (c_lo + c_hi)
        K = achieves(uncertain_plant(P, weight, nmeas, ncon, c, d), nmeas, ncon)
        if K is None:
            c_hi = c
        else:
            c_lo, best = c, (c, K)
    return best


def robust_synthesis(
    P: control.StateSpace,
    weight: control.TransferFunction,
    nmeas: int,
    ncon: int,
    d_scales: Sequence[float] = D_SCALES,
) -> RobustDesign:
    """The controller of the largest performance scale c over the D-scales (module doc)."""
    d_scales = tuple(d_scales)
    if not d_scales or not all(is_number(d) and d > 0 for d in d_scales):
        raise ValueError(f"d_scales must be one or more finite numbers > 0, got {d_scales!r}")
    nz, nw = P.noutputs - nmeas, P.ninputs - ncon
    passive = float(control.system_norm(P[:nz, :nw], p="inf"))
    # c can exceed neither the nominal optimum's 1/γ nor fall below the passive truck's
    c_lo, c_hi = 1.0 / passive, 1.0 / _nominal_gamma(P, nmeas, ncon)
    found = {}
    for d in d_scales:
        found[d] = _largest_scale(P, weight, nmeas, ncon, d, c_lo, c_hi)
    d0 = max((d for d in found if found[d]), key=lambda d: found[d][0], default=None)
    if d0 is not None:
        for d in d0 * np.geomspace(0.5, 2.0, 5):
            found.setdefault(d, _largest_scale(P, weight, nmeas, ncon, d, c_lo, c_hi))
    ok = [d for d in found if found[d]]
    if not ok:
        raise RuntimeError(
            "robust H-infinity synthesis: no controller meets the robust-stability "
            "condition with any performance; the payload cover is too wide"
        )
    d = max(ok, key=lambda d: found[d][0])
    c, K = found[d]
    CL = uncertain_plant(P, weight, nmeas, ncon, c, d).lft(K, nu=ncon, ny=nmeas)
    rs = float(control.system_norm(CL[:ncon, :nmeas], p="inf"))
    nominal = float(control.system_norm(P.lft(K, nu=ncon, ny=nmeas), p="inf"))
    return RobustDesign(K, float(c), float(d), rs, nominal)


def _nominal_gamma(P, nmeas, ncon) -> float:
    """The nominal design's verified norm (within 2 % of the best with no uncertainty)."""
    return verified_hinfsyn(P, nmeas, ncon)[2]


def _loop_plant(model: TruckModel, options: dict) -> control.StateSpace:
    """The generalised plant :class:`~controllers.hinf.HInfinity` designs on, for ``model``."""
    noise = None if options["noise"] is None else dict(options["noise"])
    return loop_plant(
        model,
        options["weights"],
        options["shaping"],
        options["sensors"],
        noise,
        options["road"],
        options["actuator_tau"],
        options["sampled"],
        options["sample_time"],
        options.get("latency", 0.0),
        options.get("rate_limit"),
    )


@functools.lru_cache(maxsize=8)
def _design(parameters, actuators, f11_arm, tyre_contact, payloads, nominal, order, **options):
    """(cover, design, the cover's plants): built once per truck and options (all hashable)."""
    plants = tuple(
        _loop_plant(
            TruckModel(with_payload(parameters, m), actuators, f11_arm, tyre_contact), options
        )
        for m in payloads
    )
    nmeas, ncon = len(options["sensors"]), len(actuators)
    cover = payload_cover(plants, list(payloads), nmeas, ncon, order, nominal)
    P0 = plants[list(payloads).index(cover.nominal)]
    return cover, robust_synthesis(P0, cover.weight, nmeas, ncon), plants


def check_payloads(payloads, nominal=None) -> tuple[float, ...]:
    """``payloads`` as a sorted tuple of two or more distinct masses in PAYLOAD_RANGE (kg)."""
    lo, hi = PAYLOAD_RANGE
    iterable = not isinstance(payloads, (str, bytes)) and hasattr(payloads, "__iter__")
    values = tuple(payloads) if iterable else ()
    if len(values) < 2 or not all(is_number(m) and lo <= m <= hi for m in values):
        raise ValueError(
            f"payloads must be two or more masses in [{lo:g}, {hi:g}] kg, got {payloads!r}"
        )
    values = tuple(sorted({float(m) for m in values}))
    if len(values) < 2:
        raise ValueError(f"payloads must hold two or more distinct masses, got {payloads!r}")
    if nominal is not None and nominal not in values:
        raise ValueError(
            f"nominal must be None or one of the payloads {values} kg, got {nominal!r}"
        )
    return values


class RobustHInfinity(HInfinity):
    """H-infinity output feedback robustly stable over a payload range (module doc).

    Parameters
    ----------
    model : TruckModel
        The truck; the design uses its parameters at the cover's payloads
        (m7, I7 by :func:`~suspension.truck.payload.with_payload`), not its own load.
    weights, shaping, sensors, noise, road, sample_time, actuator_tau, sampled, latency, rate_limit
        As for :class:`~controllers.hinf.HInfinity` (the shaping's ``gamma_margin``
        is not used: the robust synthesis sets its own performance level).
    payloads : sequence of float
        The payloads covered (kg, two or more in PAYLOAD_RANGE).
    nominal : float or None
        The nominal payload (one of ``payloads``); None: the cover's centre.
    weight_order : int
        Order of the uncertainty weight w(s), one of :data:`WEIGHT_ORDERS`.

    Attributes
    ----------
    cover : controllers.design.payload_cover.PayloadCover
        The error bound and its weight.
    design : RobustDesign
        c, d, the robust-stability norm ‖w K S‖∞ (< 1) and the nominal norm.
    cover_plants : tuple of control.StateSpace
        The generalised plant of each payload of the cover (``plant``: the nominal's).
    gamma : float
        1/c, the guaranteed performance H∞ norm on the nominal plant.
    """

    name = "hinf-robust"

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = HINF_WEIGHTS,
        shaping: HInfShaping = HINF_SHAPING,
        sensors=DEFAULT_SENSORS,
        noise=None,
        road: RoadDisturbance = RoadDisturbance(),
        sample_time: float = defaults.SAMPLE_TIME,
        actuator_tau: float = 0.0,
        sampled: bool = True,
        latency: float = 0.0,
        rate_limit: float | None = None,
        payloads: Sequence[float] = COVER_PAYLOADS,
        nominal: float | None = None,
        weight_order: int = 2,
    ) -> None:
        payloads = check_payloads(payloads, nominal)
        if not (isinstance(weight_order, int) and not isinstance(weight_order, bool)) or (
            weight_order not in WEIGHT_ORDERS
        ):
            raise ValueError(
                f"weight_order must be an integer in {WEIGHT_ORDERS}, got {weight_order!r}"
            )
        actuator_tau = check_number("actuator_tau", actuator_tau, "s", low=0.0)
        if isinstance(sensors, str) or not sensors:
            raise ValueError(
                f"sensors must be a sequence of one or more signal names, got {sensors!r}"
            )
        sensors = tuple(sensors)
        super(HInfinity, self).__init__(model, sensors, sample_time)
        self.weights, self.shaping, self.road, self.sampled = weights, shaping, road, bool(sampled)
        self.latency = check_latency(latency, self.sample_time, self.sampled)
        rate_limit = check_number(
            "rate_limit", rate_limit, "N/s", low=0.0, open_low=True, allow_none=True
        )
        self.cover, self.design, self.cover_plants = _design(
            # one key whatever the truck carries, levelled or not
            with_payload(levelled_parameters(model.parameters), PAPER_PAYLOAD),
            model.actuators,
            model.f11_arm,
            model.tyre_contact,
            payloads,
            None if nominal is None else float(nominal),
            int(weight_order),
            weights=weights,
            shaping=shaping,
            sensors=sensors,
            noise=None if noise is None else tuple(sorted(dict(noise).items())),
            road=road,
            sample_time=self.sample_time,
            actuator_tau=actuator_tau,
            sampled=self.sampled,
            latency=self.latency,
            rate_limit=rate_limit,
        )
        self.nominal_payload = self.cover.nominal
        self.plant = self.cover_plants[self.cover.payloads.index(self.nominal_payload)]
        self.gamma = self.optimal_gamma = 1.0 / self.design.performance_scale
        self.closed_loop_norm = self.design.nominal_norm
        self.full_order = self.design.K.nstates
        self._use(self.design.K, noise)


def robust_hinf_controller(key: str, model: TruckModel, **options) -> HInfinity:
    """``hinf-nominal`` or ``hinf-robust`` for the truck ``model`` carries.

    ``hinf-nominal`` is :class:`~controllers.hinf.HInfinity` designed for the
    paper's full truck whatever this one carries (what a design for the one
    nominal mass does on another load: plain ``hinf`` designs on the truck it
    is given, the exact-knowledge reference); ``hinf-robust`` is
    :class:`RobustHInfinity`.  ``options`` are HInfinity's (weights, shaping,
    sensors, noise, road, sample_time, actuator_tau, sampled, latency, rate_limit).
    """
    if key not in ROBUST_HINF_CONTROLLERS:
        raise ValueError(
            f"unknown robust H-infinity controller {key!r}; choose from {ROBUST_HINF_CONTROLLERS}"
        )
    if key == "hinf-robust":
        return RobustHInfinity(model, **options)
    controller = HInfinity(paper_truck(model), **options)
    controller.name = key
    return controller
