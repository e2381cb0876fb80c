"""H-infinity output feedback for ride comfort, with python-control and slycot.

The generalised plant (:func:`generalized_plant`, and :func:`sampled_plant`
for the sampled loop) is the shared design plant of
:mod:`controllers.design.plant` — the truck, the road as shaped noise, the
actuator lag and the ISO 2631-1 W_k weight on the seat acceleration — with

* performance outputs z: the W_k-weighted seat acceleration, the dynamic tyre
  loads and the suspension deflections (the ride cost's gains), the command
  through the force weight W_u, and (with ``weights.rate`` and a rate limit)
  the command's change per sample per what the rate limit allows in a sample;
* disturbances w: the road velocity at each wheel and a noise on each sensor;
* in the sampled loop the computational latency, exactly: the command of
  sample k acts from t_k + latency on, so the ZOH discretisation carries the
  previous command as states (:func:`delayed_zoh`);
* a washout (first-order high-pass, 0.3 Hz) on every sensor inside the plant:
  the controller reads the sensors only through it (and runs the same
  filter), so it has no DC gain from them; a constant accelerometer bias
  dies away, and the static load stays with the passive springs.

The synthesis (:func:`verified_hinfsyn`) bisects γ with every step checked;
:func:`relaxed_hinfsyn` then takes the central controller at
``HInfShaping.gamma_margin`` (1.5) × the least γ: an LQG/H∞ blend, the
worst case bounded by that γ while the average (the RMS a ride is scored
by) improves — as γ grows the central controller tends to the H2 (LQG)
one.  The H∞-optimal controller itself pays in force for its worst case:
on ISO C at 20 m/s it needs 25 % more force for the same a_w in the
realistic loop, and with an instant actuator it saturates.  With the
road sized as its own statistics (``road_velocity`` None) against the
sensor noise, the disturbances are those of the LQG's Kalman filter.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, schur

from controllers.design.plant import design_plant
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS, sensor_noise
from controllers.interface import Controller
from suspension import TruckModel, defaults
from suspension.lazy_modules import control
from suspension.simulation.engine import LinearFeedback
from suspension.validation import check_number, is_number


def is_accelerometer(signal: str) -> bool:
    """Whether ``signal`` is read by an accelerometer (``*_acc``, ``a1`` … ``a11``)."""
    return signal.endswith("_acc") or re.fullmatch(r"a\d+", signal) is not None


@dataclass(frozen=True)
class HInfShaping:
    """What the H-infinity design adds to the ride cost.

    Attributes
    ----------
    actuator_bandwidth_hz : float
        Above this frequency the force weight rises (×``rolloff`` at high
        frequency), > 0.
    rolloff : float
        High-frequency over low-frequency force weight, >= 1 (1: a flat weight).
    road_velocity : float or None
        Road velocity at a wheel taken as unit disturbance (m/s), > 0; None:
        the road model's RMS velocity over one sample, sqrt(W / T) with W its
        intensity — the size that puts road and sensor noise in the ratio
        the stochastic model gives.
    washout_hz : float
        Corner (Hz) of the high-pass every accelerometer is read through,
        >= 0 (0: none, the controller then has DC gain from them and turns
        an accelerometer bias into a steady force).
    other_washout_hz : float
        The same for every other sensor (the deflections), >= 0.  With it
        the controller has no DC gain at all.  Without it the synthesis, to
        which the DC gain is free (the truck follows the road there, whatever
        the stiffness), softens the suspension statically to a fraction of
        its stiffness, and the nonlinear truck drifts into the force limit.
        Below 0.3 Hz the slow force the road asks grows (on the large bump
        0.1 Hz gives 8.7 kN RMS against 6.9 kN) for no comfort.
    gamma_margin : float
        The controller is the central one at this multiple of the optimal
        γ, >= 1 (1: the H∞-optimal design; see the module docstring).
    """

    actuator_bandwidth_hz: float = 2.0
    rolloff: float = 1.0
    road_velocity: float | None = None
    washout_hz: float = 0.3
    other_washout_hz: float = 0.3
    gamma_margin: float = 1.5

    def __post_init__(self):
        for name in ("actuator_bandwidth_hz", "road_velocity"):
            v = getattr(self, name)
            if not (is_number(v) and v > 0) and not (name == "road_velocity" and v is None):
                extra = " or None" if name == "road_velocity" else ""
                raise ValueError(f"{name} must be a finite number > 0{extra}, got {v!r}")
        for name in ("rolloff", "gamma_margin"):
            v = getattr(self, name)
            if not (is_number(v) and v >= 1):
                raise ValueError(f"{name} must be a finite number >= 1, got {v!r}")
        check_number("washout_hz", self.washout_hz, "Hz", low=0.0)
        check_number("other_washout_hz", self.other_washout_hz, "Hz", low=0.0)

    def force_weight(self, effort: float) -> control.TransferFunction:
        """W_u(s): ``effort`` at low frequency, rising to effort·rolloff above the bandwidth."""
        if self.rolloff == 1:
            return control.tf([effort], [1])
        wb = 2 * np.pi * self.actuator_bandwidth_hz
        return control.tf([effort / wb, effort], [1 / (wb * self.rolloff), 1])

    def road_scale(self, road: RoadDisturbance, sample_time: float) -> float:
        """The road velocity (m/s) taken as unit disturbance (see ``road_velocity``)."""
        if self.road_velocity is not None:
            return float(self.road_velocity)
        return math.sqrt(road.intensity / sample_time)

    def washout(self, sensors) -> control.StateSpace:
        """The measurement filter: s/(s + ω) on each sensor (ω by its kind; 1 where ω = 0)."""
        sensors = tuple(sensors)
        ny = len(sensors)
        corners = [
            2 * np.pi * (self.washout_hz if is_accelerometer(s) else self.other_washout_hz)
            for s in sensors
        ]
        washed = [i for i, w in enumerate(corners) if w > 0]
        m = len(washed)
        w = np.array([corners[i] for i in washed])
        B, C = np.zeros((m, ny)), np.zeros((ny, m))
        B[range(m), washed] = 1.0
        C[washed, range(m)] = -w
        return control.ss(-np.diag(w), B, C, np.eye(ny))


#: Default weights of the H-infinity design (gains on the normalised signals): the
#: comfort gain set, the others from ``truck-suspension tune hinf-iso-c`` (realistic
#: loop, ISO C at 20 m/s; held out: a_w 0.1694 against passive 0.2689 and the
#: hand-set 2 / 0.5 / 0.3 / 0 of road holding / travel / effort / rate, 0.1746).
HINF_WEIGHTS = RideWeights(
    comfort=2.0,
    road_holding=1.9041492199811354,
    travel=0.05429699293281837,
    effort=0.2626430137302702,
    rate=0.1642732191696225,
)
#: Default shaping of the H-infinity design.
HINF_SHAPING = HInfShaping()


def delayed_zoh(A, B, E, T: float, latency: float):
    """The ZOH discretisation of ẋ = A x + B a + E d with ``a`` acting ``latency`` late.

    Over a sample [t_k, t_k + T) d is held, the previous command a[k−1] acts
    until t_k + latency and a[k] after it:
    x[k+1] = Φ x[k] + Γ_E d[k] + Γ_1 a[k−1] + Γ_0 a[k].

    Returns
    -------
    Phi, Gamma_E, Gamma_0, Gamma_1 : np.ndarray
    """
    if not (is_number(T) and T > 0):
        raise ValueError(f"T must be a finite number > 0 s, got {T!r}")
    if not (is_number(latency) and 0 <= latency < T):
        raise ValueError(f"latency must be a number of seconds in [0, T = {T:g}), got {latency!r}")
    A, B, E = (np.asarray(M, dtype=float) for M in (A, B, E))
    n = A.shape[0]

    def hold(t, M):  # e^{At} and ∫_0^t e^{As} ds M
        k = M.shape[1]
        blk = np.zeros((n + k, n + k))
        blk[:n, :n], blk[:n, n:] = A * t, M * t
        ex = expm(blk)
        return ex[:n, :n], ex[:n, n:]

    Phi, Gamma_E = hold(T, E)
    Phi_new, Gamma_0 = hold(T - latency, B)
    Gamma_1 = Phi_new @ hold(latency, B)[1]
    return Phi, Gamma_E, Gamma_0, Gamma_1


def _weighted_plant(model, weights, shaping, sensors, noise, road, actuator_tau, sample_time):
    """The design plant with the scalings of the generalised plant (continuous).

    Returns (A, Bd, Bu, Cz, Fz, Dz, Cy, Fy, Dy, n_force): road inputs per
    unit disturbance, commands per force_scale, z weighted, y per σ;
    n_force the index of the first actuator-force state (or None).
    """
    dp = design_plant(model, weights, road, sensors, actuator_tau)
    gains = weights.output_weights()
    keep = gains > 0
    zg = gains[keep][:, None]
    sigma = sensor_noise(sensors, noise)[:, None]
    rv, fs = shaping.road_scale(road, sample_time), weights.force_scale
    n_force = dp.n_truck + dp.n_road if dp.n_actuator else None
    return (
        dp.A,
        dp.E * rv,
        dp.B * fs,
        dp.Cz[keep] * zg,
        dp.Fz[keep] * zg * rv,
        dp.Dz[keep] * zg * fs,
        dp.Cy / sigma,
        dp.Fy * rv / sigma,
        dp.Dy * fs / sigma,
        n_force,
    )


def _assemble(core, Wu, rate, H) -> control.StateSpace:
    """P from the core plant, the force weight, the rate rows and the measurement filter.

    ``core`` = (A, Bd, Bu, Cz, Fz, Dz, Cy, Fy, Dy); ``rate`` = (Cr, Dr) or None;
    Wu and H are systems of the core's time domain.  States: core, W_u, H;
    inputs: road, sensor noise, commands; outputs: z, W_u·u, rate rows, y.
    The noise enters after the washout: before it, the washout's zero at
    DC would be a zero of the noise-to-measurement channel on the stability
    boundary, which the synthesis cannot take (D21's rank condition).
    """
    A, Bd, Bu, Cz, Fz, Dz, Cy, Fy, Dy = core
    Aw, Bw, Cw, Dw = (np.asarray(M, dtype=float) for M in (Wu.A, Wu.B, Wu.C, Wu.D))
    Ah, Bh, Ch, Dh = (np.asarray(M, dtype=float) for M in (H.A, H.B, H.C, H.D))
    n, nw, nh = A.shape[0], Aw.shape[0], Ah.shape[0]
    nd, nu, ny = Bd.shape[1], Bu.shape[1], Cy.shape[0]
    Cr, Dr = rate if rate is not None else (np.zeros((0, n)), np.zeros((0, nu)))
    Z = np.zeros
    A_ = np.block(
        [[A, Z((n, nw)), Z((n, nh))], [Z((nw, n)), Aw, Z((nw, nh))], [Bh @ Cy, Z((nh, nw)), Ah]]
    )
    B_ = np.block([[Bd, Z((n, ny)), Bu], [Z((nw, nd + ny)), Bw], [Bh @ Fy, Z((nh, ny)), Bh @ Dy]])
    C_ = np.block(
        [
            [Cz, Z((Cz.shape[0], nw + nh))],
            [Z((nu, n)), Cw, Z((nu, nh))],
            [Cr, Z((Cr.shape[0], nw + nh))],
            [Dh @ Cy, Z((ny, nw)), Ch],
        ]
    )
    D_ = np.block(
        [
            [Fz, Z((Fz.shape[0], ny)), Dz],
            [Z((nu, nd + ny)), Dw],
            [Z((Dr.shape[0], nd + ny)), Dr],
            [Dh @ Fy, np.eye(ny), Dh @ Dy],
        ]
    )
    return control.ss(A_, B_, C_, D_, *([] if isinstance(H.dt, bool) or not H.dt else [H.dt]))


def _force_weight(shaping: HInfShaping, effort: float, n_a: int) -> control.StateSpace:
    Wu = control.ss(shaping.force_weight(effort))
    return control.append(*[Wu] * n_a) if n_a > 1 else Wu


def _rate_gain(weights: RideWeights, rate_limit: float | None) -> float:
    return 0.0 if rate_limit is None else weights.rate * weights.force_scale / rate_limit


def generalized_plant(
    model: TruckModel,
    weights: RideWeights = HINF_WEIGHTS,
    shaping: HInfShaping = HINF_SHAPING,
    sensors=DEFAULT_SENSORS,
    noise: dict | None = None,
    road: RoadDisturbance = RoadDisturbance(),
    actuator_tau: float = 0.0,
    rate_limit: float | None = None,
    sample_time: float = defaults.SAMPLE_TIME,
) -> control.StateSpace:
    """The continuous generalised plant P: inputs [w; u], outputs [z; y] (module doc).

    w = (road velocities / road velocity scale, sensor noises / σ), u = forces /
    force_scale; z = (weighted normalised performance signals with a nonzero
    weight, W_u·u[, force rate per ``rate_limit``]), y = sensors / σ through
    the washout.  The force rate (u − f)/τ needs an actuator lag;
    ``sample_time`` only sizes the road when ``shaping.road_velocity`` is None.
    """
    sensors = tuple(sensors)
    *core, n_force = _weighted_plant(
        model, weights, shaping, sensors, noise, road, actuator_tau, sample_time
    )
    g, n_a = _rate_gain(weights, rate_limit), model.n_a
    rate = None
    if g > 0:
        if n_force is None:
            raise ValueError(
                "a force-rate weight needs the actuator lag: actuator_tau must be > 0 s, "
                f"got {actuator_tau!r} (or weights.rate = 0, or rate_limit None)"
            )
        Cr = np.zeros((n_a, core[0].shape[0]))
        Cr[:, n_force : n_force + n_a] = -np.eye(n_a) * g / actuator_tau
        rate = (Cr, np.eye(n_a) * g / actuator_tau)
    return _assemble(
        core, _force_weight(shaping, weights.effort, n_a), rate, shaping.washout(sensors)
    )


def sampled_plant(
    model: TruckModel,
    weights: RideWeights = HINF_WEIGHTS,
    shaping: HInfShaping = HINF_SHAPING,
    sensors=DEFAULT_SENSORS,
    noise: dict | None = None,
    road: RoadDisturbance = RoadDisturbance(),
    actuator_tau: float = 0.0,
    rate_limit: float | None = None,
    sample_time: float = defaults.SAMPLE_TIME,
    latency: float = 0.0,
) -> control.StateSpace:
    """The generalised plant of the sampled loop (discrete, ``sample_time``).

    The truck with its actuator lag and road model is ZOH-discretised with
    the command ``latency`` late (:func:`delayed_zoh`); its states are then
    (design plant, previous command u[k−1], W_u, washout).  The sensors read
    at t_k see the force of u[k−1]; so do the performance outputs when the
    latency is > 0.  W_u and the washout are discretised by Tustin (the
    controller runs the same washout); the rate rows weigh u[k] − u[k−1].
    """
    sensors = tuple(sensors)
    T = check_number("sample_time", sample_time, "s", low=0.0, open_low=True)
    A, Bd, Bu, Cz, Fz, Dz, Cy, Fy, Dy, _ = _weighted_plant(
        model, weights, shaping, sensors, noise, road, actuator_tau, T
    )
    Phi, Gd, G0, G1 = delayed_zoh(A, Bu, Bd, T, latency)
    n, n_a = A.shape[0], model.n_a
    Ad = np.block([[Phi, G1], [np.zeros((n_a, n + n_a))]])
    Bdd = np.vstack([Gd, np.zeros((n_a, Bd.shape[1]))])
    Bud = np.vstack([G0, np.eye(n_a)])
    # the sensors read under the force held so far; z too when the new one acts late
    Czd, Dzd = (
        (np.hstack([Cz, Dz]), np.zeros_like(Dz))
        if latency > 0
        else (np.hstack([Cz, np.zeros_like(Dz)]), Dz)
    )
    Cyd = np.hstack([Cy, Dy])
    core = (Ad, Bdd, Bud, Czd, Fz, Dzd, Cyd, Fy, np.zeros_like(Dy))
    g = _rate_gain(weights, rate_limit) / T
    rate = None
    if g > 0:
        Cr = np.hstack([np.zeros((n_a, n)), -g * np.eye(n_a)])
        rate = (Cr, g * np.eye(n_a))
    Wu = control.c2d(_force_weight(shaping, weights.effort, n_a), T, method="tustin")
    H = control.c2d(shaping.washout(sensors), T, method="tustin")
    return _assemble(core, Wu, rate, H)


class HInfinity(Controller):
    """H-infinity output-feedback controller from sensors to actuator forces.

    Parameters
    ----------
    model : TruckModel
        The plant.
    weights : RideWeights
        The ride cost, as gains on the normalised signals; ``rate`` weighs
        the force rate per ``rate_limit``.
    shaping : HInfShaping
        Force weight, disturbance size, washout and γ margin.
    sensors, noise : as for :class:`controllers.lqg.LQG`.
    road : RoadDisturbance
        The road model (class, speed, leak corner).
    order : int or None
        Reduce the controller to this order by balanced truncation (None keeps
        the full order); the reduced controller must still stabilise the
        linear plant, or the full one is kept.
    sample_time : float
        The controller is discretised (Tustin) at this interval.
    actuator_tau : float
        Time constant (s) of the actuator lag designed for (0: ideal actuator).
    sampled : bool
        Design for the sampled loop (:func:`sampled_plant`, synthesised in
        the w-plane; the default) instead of the continuous one, which
        ignores that a sample's measurement sees the previous force: with
        an ideal actuator (the accelerometers feel the force at once) and a
        flat force weight its controller, Tustin-discretised, destabilises
        the truck even at 100 Hz.
    latency : float
        Delay (s) from the sample to the command acting, in [0, sample_time);
        > 0 needs ``sampled``.
    rate_limit : float or None
        The actuator's force-rate limit (N/s) the ``rate`` weight is per;
        None: no rate weight.

    Attributes
    ----------
    gamma : float
        The γ the controller is designed for (``gamma_margin`` × the optimal).
    optimal_gamma : float
        The least γ found (within 2 %).
    closed_loop_norm : float
        The verified H∞ norm of the closed loop (≤ gamma).
    plant : control.StateSpace
        The generalised plant the synthesis used (w-plane when sampled).
    """

    name = "hinf"

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = HINF_WEIGHTS,
        shaping: HInfShaping = HINF_SHAPING,
        sensors=DEFAULT_SENSORS,
        noise=None,
        road: RoadDisturbance = RoadDisturbance(),
        order: int | None = None,
        sample_time: float = defaults.SAMPLE_TIME,
        actuator_tau: float = 0.0,
        sampled: bool = True,
        latency: float = 0.0,
        rate_limit: float | None = None,
    ) -> None:
        sensors = tuple(sensors)
        super().__init__(model, sensors, sample_time)
        self.weights, self.shaping, self.road = weights, shaping, road
        self.sampled = bool(sampled)
        self.latency = check_latency(latency, self.sample_time, self.sampled)
        self.plant = loop_plant(
            model,
            weights,
            shaping,
            sensors,
            noise,
            road,
            actuator_tau,
            self.sampled,
            self.sample_time,
            self.latency,
            check_number("rate_limit", rate_limit, "N/s", low=0.0, open_low=True, allow_none=True),
        )
        ny, nu = len(sensors), model.n_a
        K, self.gamma, norm, self.optimal_gamma = relaxed_hinfsyn(
            self.plant, ny, nu, shaping.gamma_margin
        )
        self.closed_loop_norm = norm
        self.full_order = K.nstates
        if order is not None and order < K.nstates:
            Kr = control.balred(K, order)
            if _stabilises(self.plant, Kr, ny, nu):
                K = Kr
        self._use(K, noise)

    def _use(self, K: control.StateSpace, noise) -> None:
        """Act with ``K`` (scaled, washed-out sensors in, scaled forces out), by Tustin.

        The discrete law is K's Tustin form after the washout's: states
        (washout, K).
        """
        self.K = K
        self._sigma = sensor_noise(self.measurements, noise)
        Kd = control.c2d(K, self.sample_time, method="tustin")
        H = control.c2d(self.shaping.washout(self.measurements), self.sample_time, method="tustin")
        Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
        Ah, Bh, Ch, Dh = (np.asarray(M, dtype=float) for M in (H.A, H.B, H.C, H.D))
        nh, nk = Ah.shape[0], Ak.shape[0]
        self._A = np.block([[Ah, np.zeros((nh, nk))], [Bk @ Ch, Ak]])
        self._B = np.vstack([Bh, Bk @ Dh])
        self._C = np.hstack([Dk @ Ch, Ck])
        self._D = Dk @ Dh
        self._L = windup_gain(self._A, self._C)
        self.reset()

    def reset_state(self) -> None:
        self._x = np.zeros(self._A.shape[0])
        self._u = np.zeros(self._C.shape[0])

    def update(self, t, y):
        ys = np.asarray(y, dtype=float) / self._sigma
        u = self._u = self._C @ self._x + self._D @ ys
        self._x = self._A @ self._x + self._B @ ys
        return u * self.weights.force_scale

    def applied(self, forces):
        # the states follow the force the truck got: where the limit cut the command, an
        # unstable law's states would run away (wind up), as they did on the empty truck
        if self._L is not None:
            fs = self.weights.force_scale
            # exactly zero where nothing was cut: the law is then the plain one, bit for bit
            cut = (np.asarray(forces, dtype=float) - self._u * fs) / fs
            if np.any(cut):
                self._x = self._x + self._L @ cut

    def dc_gain(self) -> np.ndarray:
        """The discrete law's gain at z = 1 from each measurement (SI) to each force (N)."""
        n = self._A.shape[0]
        G = self._C @ np.linalg.solve(np.eye(n) - self._A, self._B) + self._D
        return G / self._sigma[None, :] * self.weights.force_scale

    def linear_form(self) -> LinearFeedback:
        # y scaled by σ in, force scaled by force_scale out, as update() does
        fs, s = self.weights.force_scale, self._sigma
        if self._L is None:
            return LinearFeedback.build(
                self.measurements,
                self.model.n_a,
                A=self._A,
                B=self._B / s[None, :],
                C=self._C * fs,
                D=self._D / s[None, :] * fs,
            )
        # x⁺ = A x + B y + L (a/fs − C x − D y), a the force applied
        L = self._L
        return LinearFeedback.build(
            self.measurements,
            self.model.n_a,
            A=self._A - L @ self._C,
            B=(self._B - L @ self._D) / s[None, :],
            C=self._C * fs,
            D=self._D / s[None, :] * fs,
            E=L / fs,
        )


#: The dual LQR's weight on the anti-windup gain against its state weight (1): the
#: expensive-control limit, the least gain that stabilises (see :func:`windup_gain`).
WINDUP_COST = 1e6


def windup_gain(A: np.ndarray, C: np.ndarray) -> np.ndarray | None:
    """The anti-windup gain L of a discrete law (A, C), or None for a law stable on its own.

    An H∞ controller is often unstable on its own (the central controller of
    the empty truck has a pole outside the unit circle).  When the force limit
    cuts its command the loop is open, and such a law's states run away: on the
    empty truck at 25 m/s the command then sat at the limit 71 % of the time.
    Run in observer form, x⁺ = A x + B y + L (a − C x − D y) with a the force
    applied, the law is unchanged while it is not cut (a = C x + D y), and
    follows the stable A − L C while it is (Åström & Wittenmark, *Computer-Controlled
    Systems*, 3rd ed., §9.4).  Only the unstable modes are moved, and as little as
    stabilises them: in the ordered real Schur form A = Z T Zᵀ, unstable block T₁₁
    first, L = Z [L₁; 0] with L₁ the dual discrete LQR of (T₁₁, C Z₁) in its
    expensive-control limit (weights I and :data:`WINDUP_COST` · I, ``control.dlqr``),
    which mirrors each unstable pole λ to 1/λ̄ with the least gain.  The stable modes,
    some close to the unit circle (the washout, Tustin's fast poles near −1), keep
    their places, where a Riccati equation on all of them would be ill-posed.  A
    gain of unit weights instead moved the full truck's pole at 1.054 far inside and
    jolted the states at every cut: on ISO D at 20 m/s the law then sat at the limit
    30 % of the time against 1.5 % without it.
    """
    if np.max(np.abs(np.linalg.eigvals(A))) < 1.0:
        return None
    T, Z, k = schur(A, output="real", sort="ouc")  # |λ| > 1 first
    weight = WINDUP_COST * np.eye(C.shape[0])
    L1, _, _ = control.dlqr(T[:k, :k].T, (C @ Z[:, :k]).T, np.eye(k), weight)
    return Z[:, :k] @ np.asarray(L1, dtype=float).T


def check_latency(latency, sample_time: float, sampled: bool) -> float:
    if not (is_number(latency) and 0 <= latency < sample_time):
        raise ValueError(
            f"latency must be a number of seconds in [0, sample_time = {sample_time:g}), "
            f"got {latency!r}"
        )
    if latency > 0 and not sampled:
        raise ValueError(f"latency = {latency:g} s needs sampled=True (the sampled loop's plant)")
    return float(latency)


def loop_plant(
    model: TruckModel,
    weights: RideWeights,
    shaping: HInfShaping,
    sensors: tuple[str, ...],
    noise,
    road: RoadDisturbance,
    actuator_tau: float,
    sampled: bool,
    sample_time: float,
    latency: float = 0.0,
    rate_limit: float | None = None,
) -> control.StateSpace:
    """The generalised plant the design is synthesised on, continuous or sampled.

    Sampled: :func:`sampled_plant` in the w-plane; an H∞ design there is the
    H∞ design of the sampled loop, and Tustin maps it back exactly.
    """
    options = (model, weights, shaping, sensors, noise, road, actuator_tau, rate_limit, sample_time)
    if sampled:
        return inverse_tustin(sampled_plant(*options, latency))
    if latency > 0:
        raise ValueError(f"latency = {latency:g} s needs the sampled plant (sampled=True)")
    return generalized_plant(*options)


def central_controller(P: control.StateSpace, nmeas: int, ncon: int, gamma: float):
    """(K, norm): SLICOT's central controller for ``gamma``, if it achieves it, else None.

    Achieved means the closed loop is stable and its H-infinity norm,
    computed independently, is at most γ.
    """
    from slycot import sb10ad

    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    try:
        out = sb10ad(A.shape[0], B.shape[1], C.shape[0], ncon, nmeas, gamma, A, B, C, D, job=4)
    except Exception:  # slycot raises when γ is not achievable
        return None
    K = control.ss(*out[1:5])
    CL = P.lft(K, nu=ncon, ny=nmeas)
    if np.any(np.real(CL.poles()) >= 0):
        return None
    norm = float(control.system_norm(CL, p="inf"))
    return (K, norm) if norm <= gamma * (1 + 1e-6) else None


def verified_hinfsyn(
    P: control.StateSpace, nmeas: int, ncon: int, *, gamma_max: float = 1e3, rel_tol: float = 0.02
) -> tuple[control.StateSpace, float, float]:
    """H-infinity synthesis with a γ-bisection whose every step is checked.

    SLICOT's SB10AD (through slycot, as python-control's ``hinfsyn`` uses it)
    solves the Riccati equations for a given γ; its own γ iteration can
    accept a γ at which the near-singular X-Riccati solution gives a
    controller that does not achieve it.  Here a γ counts as achieved only
    if :func:`central_controller` achieves it.

    Returns
    -------
    K : control.StateSpace
        The controller of the smallest achieved γ.
    gamma : float
        That γ (within ``rel_tol`` of the smallest achievable).
    norm : float
        The verified closed-loop H-infinity norm (≤ gamma).

    Raises
    ------
    RuntimeError
        If no γ up to ``gamma_max`` is achieved.
    """
    hi, best = gamma_max, central_controller(P, nmeas, ncon, gamma_max)
    if best is None:
        raise RuntimeError(
            f"H-infinity synthesis found no stabilising controller with "
            f"gamma <= {gamma_max:g}; check the weights"
        )
    hi = min(hi, best[1] * (1 + 1e-6))
    lo = 0.0
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 4
        trial = central_controller(P, nmeas, ncon, mid)
        if trial is None:
            lo = mid
        else:
            best, hi = trial, min(mid, trial[1] * (1 + 1e-6))
    return best[0], float(hi), float(best[1])


def relaxed_hinfsyn(
    P: control.StateSpace, nmeas: int, ncon: int, margin: float = 1.0
) -> tuple[control.StateSpace, float, float, float]:
    """(K, γ, norm, γ_opt): the central controller at ``margin`` × the least γ.

    margin >= 1; at 1 the result is :func:`verified_hinfsyn`'s.  Should the
    central controller fail at the relaxed γ (numerically), the margin is
    halved towards 1 until one holds.
    """
    if not (is_number(margin) and margin >= 1):
        raise ValueError(f"margin must be a finite number >= 1, got {margin!r}")
    K, gamma_opt, norm = verified_hinfsyn(P, nmeas, ncon)
    m = float(margin)
    while m > 1 + 1e-3:
        relaxed = central_controller(P, nmeas, ncon, m * gamma_opt)
        if relaxed is not None:
            return relaxed[0], m * gamma_opt, relaxed[1], gamma_opt
        m = 1 + (m - 1) / 2
    return K, gamma_opt, norm, gamma_opt


def inverse_tustin(sys: control.StateSpace) -> control.StateSpace:
    """The continuous system whose Tustin discretisation is ``sys`` (the w-plane).

    With z = (1 + sT/2)/(1 − sT/2) and F = (I + A)⁻¹:
    A_c = (2/T)(A − I)F, B_c = B, C_c = (4/T) C F², D_c = D − C F B.
    """
    T = float(sys.dt)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    F = np.linalg.inv(np.eye(A.shape[0]) + A)
    return control.ss(2 / T * (A - np.eye(A.shape[0])) @ F, B, 4 / T * C @ F @ F, D - C @ F @ B)


def _stabilises(P: control.StateSpace, K: control.StateSpace, ny: int, nu: int) -> bool:
    """Whether K internally stabilises the generalised plant P (lower LFT)."""
    CL = P.lft(K, nu=nu, ny=ny)
    return bool(np.all(np.real(CL.poles()) < 0))
