"""LQ optimal preview control: the LQR's ride cost with the road ahead known.

The classical discrete linear-quadratic preview controller (Tomizuka 1976,
for vehicles Hać 1992): on the linearised truck x⁺ = Φ x + Γ a + Γ_d d_k,
with d the four road inputs (u_rear, u_front, u̇_rear, u̇_front), the
forces minimising the sampled ride cost with the road known ``Np`` samples
ahead are

    a_k = −K x_k − Σ_{j=0..Np} K_j d_{k+j} − K_∞ d̄_{k+Np},

where beyond the preview the road follows its expected course under the
linear designs' road model (:class:`~controllers.design.road_model.RoadDisturbance`):
the last previewed heights d̄ (slopes zero), leaking back by ρ = e^{−2π f T}
a sample (f = 0.05 Hz, a 3 s time constant).  K_∞ = R̄⁻¹Γᵀ(I −
ρA_clᵀ)⁻¹(A_clᵀ)^{Np}V sums every later sample's gain.  The classical
controller takes the road as zero beyond, and so answers a road raised by
a constant — a drifting or body-mounted preview sensor's offset — with a
constant force (with 20 mm of drift it saturated a fifth of the time);
with K_∞ the truck raised with the road is all but a steady state without
force (exactly one for ρ = 1: a road held flat).

With an actuator lag (``actuator_tau`` > 0) the forces are states of x and
a is their command (:func:`~controllers.design.plant.design_plant`): the
gains know that a command reaches the truck late, the prediction across
the latency and the estimator carry the forces too.

Discretisation
    Between samples the force (with a lag, its command) is held and each
    road height moves with its sampled slope (u = u_k + u̇_k τ); one matrix
    exponential gives Φ, Γ, Γ_d and, by Van Loan's method, the exact
    integral of the continuous ride cost of :func:`~controllers.lqr.lqr_design`
    over the sample (state, force and road cross terms included: a tyre load
    is a tyre deflection).  The Riccati solution P is therefore the cost-to-go in
    the LQR's own units (P → S as the sample time → 0).
Feedforward gains
    From the Riccati solution, with R̄ = R + ΓᵀPΓ, A_cl = Φ − ΓK and the
    stage cross terms M (state–road) and L (force–road):
    K_0 = R̄⁻¹(ΓᵀPΓ_d + L), K_j = R̄⁻¹ Γᵀ (A_clᵀ)^{j−1} (M − KᵀL + A_clᵀPΓ_d).
    A test checks them against the LQR of the state augmented with a shift
    register of the road (zero beyond it), and K_∞ by the steady state of a
    raised road.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.commands_in_flight import CommandsInFlight
from controllers.design.plant import ComfortFilter, DesignPlant, design_plant
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import (
    BIAS_DRIFT,
    FORCE_DRIFT,
    check_drifts,
    filter_gain,
    force_input,
    sensor_noise,
    with_offsets,
)
from controllers.interface import Controller
from controllers.road_knowledge import RoadKnowledge
from suspension import TruckModel, defaults
from suspension.analysis.linearization import state_names
from suspension.lazy_modules import control
from suspension.validation import check_integer, check_number, check_positive, check_sample_time

#: Estimators the controller can run on its sensors (None: it reads the state).
ESTIMATORS = (None, "kalman")
#: States whose estimate is reported (:meth:`LQPreview.estimate`): axles, chassis, seat.
ESTIMATED_STATES = ("p1", "p2", "p3", "p4", "p9", "v1", "v2", "v3", "v4", "v9")
#: Sensors of the Kalman mode: seat and wheel accelerometers, deflections.  Not the
#: chassis accelerometers: their linearisation error (second order, 0.3 m/s² on a
#: 5 cm bump) made the linear estimator diverge under the MPC's ride cost.
PREVIEW_SENSORS = ("seat_acc", "x13", "x23", "a1", "a2")
#: Their noise where :data:`~controllers.estimation.kalman.DEFAULT_NOISE` has none (m/s²).
PREVIEW_NOISE = {"a1": 0.1, "a2": 0.1}
#: What the realistic-mode estimator takes as the preview's error per sample:
#: height (m) and rate (m/s) standard deviations.
ROAD_ERROR = (0.005, 0.05)

#: How fast the road beyond the preview leaks back from its last heights (Hz): the
#: linear designs' road model's (RoadDisturbance.leak_hz).
ROAD_LEAK_HZ = RoadDisturbance().leak_hz
#: How far ahead the LQ preview controller looks by default (s): the MPC's horizon.
PREVIEW_TIME = 0.5


def ramp_hold(A, B_held, E_road, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation with held inputs and road heights moving with their slopes.

    ``E_road`` has the four road-input columns (u_rear, u_front, u̇_rear,
    u̇_front).  Returns (Φ, Γ_held, Γ_road) of x⁺ = Φ x + Γ_held b_k + Γ_road d_k.
    """
    Phi = sla.expm(_generator(A, B_held, E_road) * T)
    n, nb = A.shape[0], B_held.shape[1]
    return Phi[:n, :n], Phi[:n, n : n + nb], Phi[:n, n + nb :]


def _generator(A, B_held, E_road) -> np.ndarray:
    """ξ̇ = F ξ for ξ = (x, held inputs, u_rear, u_front, u̇_rear, u̇_front)."""
    n, nb = A.shape[0], B_held.shape[1]
    m = n + nb + 4
    F = np.zeros((m, m))
    F[:n, :n], F[:n, n : n + nb], F[:n, n + nb :] = A, B_held, E_road
    F[n + nb : n + nb + 2, n + nb + 2 :] = np.eye(2)  # the heights move with their slopes
    return F


@dataclass(frozen=True)
class PreviewDesign:
    """A discrete LQ preview design (forces scaled by ``weights.force_scale`` inside).

    Attributes
    ----------
    plant : DesignPlant
        The continuous design plant (truck, actuator forces with a lag, W_k
        filter; no road model).
    Phi, Gamma, Gamma_d : ndarray
        x⁺ = Φ x + Γ a + Γ_d d (a in N).
    Q, R, N, M, L : ndarray
        The sampled stage cost [x; a; d]ᵀ [[Q N M] [Nᵀ R L] [Mᵀ Lᵀ ·]] [x; a; d]
        (a in N).
    P : ndarray
        Riccati solution: the cost-to-go xᵀ P x on a flat road.
    K : ndarray, shape (n_a, n)
        State feedback (N per state unit).
    Kd : ndarray, shape (Np + 1, n_a, 4)
        Feedforward gain of each road sample ahead (N per road unit).
    """

    plant: DesignPlant
    weights: RideWeights
    sample_time: float
    Phi: np.ndarray
    Gamma: np.ndarray
    Gamma_d: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    M: np.ndarray
    L: np.ndarray
    P: np.ndarray
    K: np.ndarray
    Kd: np.ndarray
    K_flat: np.ndarray  # K_∞: on the last previewed road, held flat beyond the preview

    @property
    def preview_samples(self) -> int:
        """Samples of road ahead used (beyond the present one)."""
        return self.Kd.shape[0] - 1

    @property
    def feedforward(self) -> np.ndarray:
        """The gains on each previewed road sample, K_∞ added to the last one's."""
        gains = self.Kd.copy()
        gains[-1] += self.K_flat
        return gains


def sampled_ride_cost(plant: DesignPlant, weights: RideWeights, T: float):
    """The ride cost integrated exactly over one sample (Van Loan), forces in N.

    Returns the symmetric matrix of the stage cost in ξ = (x, a, d) and the
    generator's exponential Φ_ξ.
    """
    n, n_a = plant.A.shape[0], plant.B.shape[1]
    W = np.diag(weights.output_weights())
    Hz = np.hstack([plant.Cz, plant.Dz, plant.Fz])
    Hc = Hz.T @ W @ Hz
    Hc[n : n + n_a, n : n + n_a] += weights.effort * np.eye(n_a) / weights.force_scale**2
    F = _generator(plant.A, plant.B, plant.E)
    m = F.shape[0]
    V = sla.expm(np.block([[-F.T, Hc], [np.zeros((m, m)), F]]) * T)
    H = V[m:, m:].T @ V[:m, m:]
    return (H + H.T) / 2, V[m:, m:]


def preview_lq_design(
    model: TruckModel,
    weights: RideWeights,
    sample_time: float,
    preview_samples: int,
    actuator_tau: float = 0.0,
    beyond_leak_hz: float = ROAD_LEAK_HZ,
) -> PreviewDesign:
    """The discrete LQ preview design of the ride cost (see the module docstring).

    With ``actuator_tau`` (s) > 0 the plant has the first-order actuator lag:
    its forces are states and a is their command.  ``beyond_leak_hz`` (>= 0)
    is how fast the road beyond the preview leaks back from its last heights
    (0: held flat).

    Raises
    ------
    ValueError
        For a bad ``preview_samples``, ``sample_time`` or ``actuator_tau``.
    RuntimeError
        If the state feedback does not stabilise the sampled linear truck.
    """
    check_integer("preview_samples", preview_samples, low=0)
    T = check_sample_time(sample_time)
    tau = check_number("actuator_tau", actuator_tau, "s (0: an ideal force source)", low=0.0)
    dp = design_plant(model, weights, actuator_tau=tau)
    n, n_a, fs = dp.A.shape[0], model.n_a, weights.force_scale
    H, Phi_xi = sampled_ride_cost(dp, weights, T)
    ix, ia, idd = slice(0, n), slice(n, n + n_a), slice(n + n_a, None)
    Phi, Gamma, Gamma_d = Phi_xi[ix, ix], Phi_xi[ix, ia], Phi_xi[ix, idd]
    Q, N, M, R, L = H[ix, ix], H[ix, ia], H[ix, idd], H[ia, ia], H[ia, idd]
    # the Riccati equation in forces per force_scale: R of order one, not 1e-9
    Gs, Rs, Ns, Ls = Gamma * fs, R * fs**2, N * fs, L * fs
    try:
        P = sla.solve_discrete_are(Phi, Gs, Q, Rs, s=Ns)
    except (ValueError, np.linalg.LinAlgError) as exc:  # SciPy's: an ill-posed ratio of weights
        raise RuntimeError(f"LQ preview's Riccati equation has no solution here: {exc}") from None
    P = (P + P.T) / 2
    Rbar = Rs + Gs.T @ P @ Gs
    Ks = np.linalg.solve(Rbar, Gs.T @ P @ Phi + Ns.T)
    Acl = Phi - Gs @ Ks
    if np.max(np.abs(np.linalg.eigvals(Acl))) >= 1:
        raise RuntimeError("LQ preview state feedback does not stabilise the sampled truck")
    gains = [np.linalg.solve(Rbar, Gs.T @ P @ Gamma_d + Ls)]
    V = M - Ks.T @ Ls + Acl.T @ P @ Gamma_d  # the road's linear term in the cost-to-go
    for _ in range(preview_samples):
        gains.append(np.linalg.solve(Rbar, Gs.T @ V))
        V = Acl.T @ V
    # every later sample's gain, summed (A_cl is stable), on the last previewed heights:
    # beyond the preview the road's expected course under the road model of the linear
    # designs: the last heights, leaking back at RoadDisturbance's leak_hz
    leak = check_number("beyond_leak_hz", beyond_leak_hz, "Hz (0: the road held flat)", low=0.0)
    rho = np.exp(-2 * np.pi * leak * T)
    beyond = np.linalg.solve(Rbar, Gs.T @ np.linalg.solve(np.eye(n) - rho * Acl.T, V))
    flat = beyond @ np.diag([1.0, 1.0, 0.0, 0.0])
    return PreviewDesign(
        dp,
        weights,
        T,
        Phi,
        Gamma,
        Gamma_d,
        Q,
        R,
        N,
        M,
        L,
        P,
        Ks * fs,
        np.array(gains) * fs,
        flat * fs,
    )


class PreviewEstimator:
    """Kalman predictor of the truck with the previewed road as a known input.

    The previewed road inputs d drive the linear truck as the plant's road
    does; the process noise is the preview's error, white, with standard
    deviations ``road_error`` = (height m, rate m/s) per sample, entering
    exactly as the road does.  No road states: the truck heights are then
    observable through the tyres and consistent with the road the feedforward
    acts on (as integrated states, the LQG's road model, the heave with the
    road under it is barely observable and drifted by metres).  Current (filter)
    form, as :class:`~controllers.estimation.kalman.DiscreteEstimator`, with a
    command acting ``latency`` s after its sample (the previous one until then):
    x̂[k|k] = x̂ + M (y[k] − C x̂ − D a[k−1] − F d[k]) (:meth:`filtered`) and
    x̂[k+1] = Φ x̂[k|k] + Γ_old a[k−1] + Γ a[k] + Γ_d d[k] (L = Φ M).

    The state is x = (truck[, actuator forces], accelerometer biases, force
    offsets): with ``actuator_tau`` > 0 the forces lag their commands a and
    are states; the offsets are the LQG's
    (:mod:`controllers.estimation.kalman`), random walks of ``bias_drift``
    noise σ and ``force_drift`` N per √s.  ``n_plant`` states come before them.
    """

    def __init__(
        self,
        model,
        sensors,
        noise,
        road_error,
        sample_time: float,
        latency: float = 0.0,
        actuator_tau: float = 0.0,
        bias_drift: float = BIAS_DRIFT,
        force_drift: float = FORCE_DRIFT,
    ) -> None:
        sigma_road = np.asarray(road_error, dtype=float)
        if sigma_road.shape != (2,) or not np.all(np.isfinite(sigma_road) & (sigma_road > 0)):
            raise ValueError(
                "road_error must be two finite numbers > 0 (height m, rate m/s), "
                f"got {road_error!r}"
            )
        bias_drift, force_drift = check_drifts(bias_drift, force_drift)
        sensors = tuple(sensors)
        sigma = sensor_noise(sensors, {**PREVIEW_NOISE, **(noise or {})})
        # a sensor may see the road directly (a wheel accelerometer): the known part
        # enters through F; the correlation of the preview's error is neglected
        dp = design_plant(model, RideWeights(wk_shaping=False), None, sensors, actuator_tau)
        self.n_plant = dp.A.shape[0]
        A, B, G, self.C, self.offsets = with_offsets(
            dp.A,
            dp.B,
            np.zeros((self.n_plant, 0)),
            dp.Cy,
            sensors,
            sigma,
            force_input(model, sensors),
            bias_drift,
            force_drift,
        )
        E = np.vstack([dp.E, np.zeros((self.offsets.n_states, dp.E.shape[1]))])
        n_a = B.shape[1]
        self.Phi, held, self.Gamma_d = ramp_hold(A, np.hstack([B, G]), E, sample_time)
        G_offsets = held[:, n_a:]  # the offsets' noise, held over the sample
        _, G_lat, _ = ramp_hold(A, B, E, latency)
        Phi_rest, self.Gamma, _ = ramp_hold(A, B, E, sample_time - latency)
        self.Gamma_old = Phi_rest @ G_lat  # the previous command, until the new one acts
        self.D, self.F = dp.Dy, dp.Fy
        # u_rear, u_front, then their rates; the offsets' white noise held: W/Δt
        Qd = np.diag(np.r_[np.repeat(sigma_road**2, 2), self.offsets.intensity / sample_time])
        R = np.diag(sigma**2)
        L, P, poles = control.dlqe(self.Phi, np.hstack([self.Gamma_d, G_offsets]), self.C, Qd, R)
        self.L, self.poles = np.asarray(L), np.asarray(poles)
        self.M = filter_gain(np.asarray(P), self.C, R)
        if np.max(np.abs(self.poles)) >= 1:
            raise RuntimeError(
                f"preview Kalman estimator is not stable: |poles| up to "
                f"{np.max(np.abs(self.poles)):.4f}"
            )
        self.reset()

    @property
    def biased(self) -> tuple[str, ...]:
        """The accelerometers whose bias is estimated."""
        return self.offsets.biased

    def reset(self) -> None:
        self.x = np.zeros(self.Phi.shape[0])

    def bias(self, x: np.ndarray | None = None) -> dict[str, float]:
        """The bias estimate of each accelerometer in ``x`` (default the prediction), by name."""
        x = self.x if x is None else np.asarray(x)
        return dict(zip(self.biased, x[self.n_plant : self.n_plant + len(self.biased)].tolist()))

    def filtered(self, y, a_measured, d) -> np.ndarray:
        """The estimate at this sample with its measurement ``y`` (under ``a_measured``,
        on the road ``d``)."""
        return self.x + self.M @ (y - self.C @ self.x - self.D @ a_measured - self.F @ d)

    def advance(self, a, y, a_measured, d, a_held=None) -> None:
        """One sample: ``y`` was measured under ``a_measured`` on road ``d``; ``a`` is
        commanded, ``a_held`` (default ``a_measured``) acts until it does."""
        a_held = a_measured if a_held is None else a_held
        innovation = y - self.C @ self.x - self.D @ a_measured - self.F @ d
        x = self.Phi @ self.x + self.Gamma_old @ a_held + self.Gamma @ a
        self.x = x + self.Gamma_d @ d + self.L @ innovation


def preview_samples(preview_time: float, sample_time: float) -> int:
    """``preview_time`` in whole samples, or a ValueError naming it."""
    check_positive("preview_time", preview_time, "s")
    n = int(round(preview_time / sample_time))
    if n < 1 or abs(n * sample_time - preview_time) > 1e-9 * max(1.0, preview_time):
        raise ValueError(
            f"preview_time = {preview_time:g} s must be a whole multiple of the "
            f"sample_time = {sample_time:g} s"
        )
    return n


class LQPreview(Controller):
    """LQ optimal preview control: a = −K x − Σ_j K_j d_{k+j} (see the module docstring).

    Parameters
    ----------
    model : TruckModel
        The plant (its actuators are the inputs).
    weights : RideWeights
        The ride cost, the LQR's (``rate`` is not used).
    road_knowledge : RoadKnowledge
        Where the road ahead comes from (:class:`~controllers.road_knowledge.ExactRoad`
        in ideal mode, :class:`~controllers.road_knowledge.MeasuredRoad` from the
        preview sensor); the only source of road information.
    sample_time : float
        Sampling interval (s).
    preview_time : float
        How far ahead the road is used (s), > 0 and a whole number of samples;
        0.5 s is what the MPC's horizon covers.
    estimator : None or "kalman"
        None (ideal): measure the full truck state.  ``"kalman"``: measure only
        ``sensors`` and run :class:`PreviewEstimator`.
    sensors : sequence of str
        The sensors of the Kalman estimator (with ``wk_shaping`` it must include
        ``seat_acc``).
    noise : dict, optional
        Sensor noise standard deviations over :data:`PREVIEW_NOISE` and
        :data:`~controllers.estimation.kalman.DEFAULT_NOISE`.
    road_error : tuple of float
        What the estimator takes as the preview's error per sample: height (m)
        and rate (m/s) standard deviations, > 0.
    latency : float
        Delay (s) from the sample to the force taking effect, >= 0 and of any
        length (a sample or more: the commands sent and not yet acting are
        kept): the gain acts on the state predicted across it under the
        commands that act until then, with the road from then on.
    actuator_tau : float
        Time constant (s) of the first-order actuator lag the design, the
        prediction and the estimator model, >= 0 (0: an ideal force source).
        The forces are then states: the estimator's, or without one the
        controller's own model of them, driven by the commands applied.
    bias_drift, force_drift : float
        The estimator's accelerometer-bias and force-offset random walks
        (:class:`PreviewEstimator`), >= 0; 0 leaves them out.
    """

    name = "lq-preview"

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = RideWeights(),
        road_knowledge: RoadKnowledge | None = None,
        sample_time: float = defaults.SAMPLE_TIME,
        preview_time: float = PREVIEW_TIME,
        estimator: str | None = None,
        sensors: Sequence[str] = PREVIEW_SENSORS,
        noise: dict[str, float] | None = None,
        road_error: tuple[float, float] = ROAD_ERROR,
        latency: float = 0.0,
        actuator_tau: float = 0.0,
        bias_drift: float = BIAS_DRIFT,
        force_drift: float = FORCE_DRIFT,
    ) -> None:
        if not isinstance(road_knowledge, RoadKnowledge):
            raise TypeError(
                "road_knowledge must be a RoadKnowledge (ExactRoad or MeasuredRoad): a preview "
                f"controller needs the road ahead, got {type(road_knowledge).__name__}"
            )
        if estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be None or 'kalman', got {estimator!r}")
        if not isinstance(weights, RideWeights):
            raise TypeError(f"weights must be a RideWeights, got {type(weights).__name__}")
        T = check_sample_time(sample_time)
        self.preview_samples = preview_samples(preview_time, T)
        self._flight = CommandsInFlight(latency, T, model.n_a)
        self.latency = self._flight.latency
        self._whole, self._rest = self._flight.whole, self._flight.rest
        self.actuator_tau = check_number(
            "actuator_tau", actuator_tau, "s (0: an ideal force source)", low=0.0
        )
        check_drifts(bias_drift, force_drift)
        sensors = tuple(sensors)
        if estimator is None:
            meas = state_names(model) + (["seat_acc"] if weights.wk_shaping else [])
        else:
            if weights.wk_shaping and "seat_acc" not in sensors:
                raise ValueError("sensors must include 'seat_acc' when weights.wk_shaping is on")
            meas = list(sensors)
        super().__init__(model, meas, T)
        self.weights, self.road_knowledge = weights, road_knowledge
        self.design = preview_lq_design(
            model, weights, T, self.preview_samples, actuator_tau=self.actuator_tau
        )
        # the road now (for the estimator), where each command in flight starts to act,
        # then from when this sample's command acts on
        self._ahead = np.r_[
            0.0,
            self._rest + T * np.arange(self._whole),
            self.latency + T * np.arange(self.preview_samples + 1),
        ]
        dp = self.design.plant
        self._n_truck, n = dp.n_truck, dp.n_truck + dp.n_actuator  # truck[, forces]
        self._n_plant = n
        self._predict_rest = ramp_hold(dp.A[:n, :n], dp.B[:n], dp.E[:n], self._rest)
        self._predict_sample = ramp_hold(dp.A[:n, :n], dp.B[:n], dp.E[:n], T)
        # without an estimator, the controller's own model of the lagging forces
        self._lag = None
        if dp.n_actuator and estimator is None:
            f = slice(dp.n_truck, n)
            Af, Bf, Ef = dp.A[f, f], dp.B[f], np.zeros((dp.n_actuator, 4))
            _, G_lat, _ = ramp_hold(Af, Bf, Ef, self._rest)
            Phi_rest, G_new, _ = ramp_hold(Af, Bf, Ef, T - self._rest)
            self._lag = (ramp_hold(Af, Bf, Ef, T)[0], Phi_rest @ G_lat, G_new)
        # the feedforward gains side by side, to act on the road samples stacked row by row
        self._Kd = np.concatenate(list(self.design.feedforward), axis=1)
        self.comfort_filter = ComfortFilter(T) if weights.wk_shaping else None
        self.estimator = None
        if estimator == "kalman":
            self.estimator = PreviewEstimator(
                model,
                sensors,
                noise,
                road_error,
                T,
                self._rest,  # the whole samples of the latency are the commands in flight
                self.actuator_tau,
                bias_drift,
                force_drift,
            )
            self.estimator_name = "kalman"
        self._seat = meas.index("seat_acc") if weights.wk_shaping else None
        self.reset()

    def reset_state(self) -> None:
        if self.comfort_filter is not None:
            self.comfort_filter.reset()
        if self.estimator is not None:
            self.estimator.reset()
        self._a = np.zeros(self.model.n_a)
        self._flight.reset()
        self._force = np.zeros(self._n_plant - self._n_truck)  # the modelled lagging forces
        self._y = np.zeros(len(self.measurements))
        self._d = np.zeros(4)
        self._estimate = np.zeros(self._n_truck)  # the estimate the last update acted on

    def road_ahead(self, t: float) -> np.ndarray:
        """Road inputs now, where each command in flight starts to act, then from
        ``t + latency`` on for ``preview_samples``: (1 + whole samples + Np + 1, 4)."""
        d = np.asarray(self.road_knowledge.wheel_inputs(t + self._ahead), dtype=float)
        if d.shape != (self._ahead.size, 4) or not np.all(np.isfinite(d)):
            raise RuntimeError(
                f"road knowledge gave road inputs of shape {d.shape} (finite: "
                f"{bool(np.all(np.isfinite(d)))}), expected ({self._ahead.size}, 4) finite"
            )
        return d

    def update(self, t, y):
        self._y = np.asarray(y, dtype=float)
        D = self.road_ahead(t)
        self._d = D[0]
        seat_bias = 0.0
        if self.estimator is None:
            x = np.r_[self._y[: self._n_truck], self._force]
        else:  # this sample's measurement in, before the gain acts
            xf = self.estimator.filtered(self._y, self._seen(), self._d)
            x = xf[: self._n_plant]  # truck[, forces]: not the offsets
            self._estimate = xf[: self._n_truck].copy()
            seat_bias = self.estimator.bias(xf).get("seat_acc", 0.0)
        # where the truck will be when this command acts: the acting command for the rest
        # of the latency, then each command in flight for a sample
        if self._rest > 0:
            Phi, G, Gd = self._predict_rest
            x = Phi @ x + G @ self._flight.acting + Gd @ D[0]
        Phi, G, Gd = self._predict_sample
        for j, command in enumerate(self._flight.sent[1:]):
            x = Phi @ x + G @ command + Gd @ D[1 + j]
        xw = self.comfort_filter.state if self.comfort_filter is not None else np.zeros(0)
        a = -self.design.K @ np.r_[x, xw] - self._Kd @ D[1 + self._whole :].ravel()
        if self.comfort_filter is not None:
            self.comfort_filter.advance(self._y[self._seat] - seat_bias)
        return a

    def applied(self, forces) -> None:
        a = np.asarray(forces, dtype=float)
        # over this sample: the acting command for the rest of the latency, then the next
        now, after = self._flight.over_this_sample(a)
        if self.estimator is not None:
            self.estimator.advance(after, self._y, now, self._d, a_held=now)
        if self._lag is not None:
            Phi, G_old, G_new = self._lag
            self._force = Phi @ self._force + G_old @ now + G_new @ after
        self._flight.send(a)
        self._a = a

    def _seen(self) -> np.ndarray:
        """The command acting when the sensors read this sample (with a latency of whole
        samples, the one sent that many samples before the last)."""
        return self._flight.acting

    def estimate(self) -> dict[str, float] | None:
        """The Kalman estimate of :data:`ESTIMATED_STATES` the last update acted on.

        None without an estimator.
        """
        if self.estimator is None:
            return None
        names = state_names(self.model)
        return {s: float(self._estimate[names.index(s)]) for s in ESTIMATED_STATES}
