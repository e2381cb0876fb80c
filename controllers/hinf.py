"""H-infinity output feedback with python-control's ``hinfsyn`` (SLICOT via slycot)."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import control
import numpy as np

from controllers.design.plant import design_plant
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS, sensor_noise
from controllers.interface import Controller
from suspension import TruckModel, defaults
from suspension.simulation.engine import LinearFeedback


@dataclass(frozen=True)
class HInfShaping:
    """What the H-infinity design adds to the ride cost: the actuator weight's
    shape and the size of the road disturbance.

    Attributes
    ----------
    actuator_bandwidth_hz : float
        Above this frequency the force weight rises (×``rolloff`` at high frequency).
    rolloff : float
        High-frequency over low-frequency force weight, >= 1.
    road_velocity : float
        Road velocity at a wheel taken as unit disturbance (m/s).
    """

    actuator_bandwidth_hz: float = 2.0
    rolloff: float = 20.0
    road_velocity: float = 0.15

    def __post_init__(self):
        for name, v in self.__dict__.items():
            if not (isinstance(v, numbers.Real) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.rolloff < 1:
            raise ValueError(f"rolloff must be >= 1, got {self.rolloff!r}")

    def force_weight(self, effort: float) -> control.TransferFunction:
        """W_u(s): ``effort`` at low frequency, rising to effort·rolloff above the bandwidth."""
        wb = 2 * np.pi * self.actuator_bandwidth_hz
        return control.tf([effort / wb, effort], [1 / (wb * self.rolloff), 1])


#: Default weights of the H-infinity design (gains on the normalised signals).
HINF_WEIGHTS = RideWeights(comfort=2.0, road_holding=2.0, travel=0.5, effort=0.3)


def generalized_plant(
    model: TruckModel,
    weights: RideWeights = HINF_WEIGHTS,
    shaping: HInfShaping = HInfShaping(),
    sensors=DEFAULT_SENSORS,
    noise: dict | None = None,
    road: RoadDisturbance = RoadDisturbance(),
    actuator_tau: float = 0.0,
) -> control.StateSpace:
    """The generalised plant P: inputs [w; u], outputs [z; y].

    w = (road velocities / road_velocity, sensor noises / σ), u = forces /
    force_scale; z = (weighted normalised performance signals with a nonzero
    weight, W_u·u), y = sensors / σ.  Built on the shared design plant, so the
    W_k weight, the scaling and the road model are those of every design
    (and the actuator lag, with ``actuator_tau``; u is then the command).
    """
    sensors = tuple(sensors)
    dp = design_plant(model, weights, road, sensors, actuator_tau)
    n_a, ny = model.n_a, len(sensors)
    gains = weights.output_weights()
    keep = gains > 0
    zg = gains[keep][:, None]
    sigma = sensor_noise(sensors, noise)[:, None]
    rv, fs = shaping.road_velocity, weights.force_scale
    Wu = control.ss(shaping.force_weight(weights.effort))
    Wu = control.append(*[Wu] * n_a) if n_a > 1 else Wu
    Aw, Bw, Cw, Dw = (np.asarray(M) for M in (Wu.A, Wu.B, Wu.C, Wu.D))
    n, nw, nz = dp.A.shape[0], Aw.shape[0], int(keep.sum())
    A = np.block([[dp.A, np.zeros((n, nw))], [np.zeros((nw, n)), Aw]])
    B = np.block([[dp.E * rv, np.zeros((n, ny)), dp.B * fs], [np.zeros((nw, 2 + ny)), Bw]])
    C = np.block(
        [
            [dp.Cz[keep] * zg, np.zeros((nz, nw))],
            [np.zeros((n_a, n)), Cw],
            [dp.Cy / sigma, np.zeros((ny, nw))],
        ]
    )
    D = np.block(
        [
            [dp.Fz[keep] * zg * rv, np.zeros((nz, ny)), dp.Dz[keep] * zg * fs],
            [np.zeros((n_a, 2 + ny)), Dw],
            [dp.Fy * rv / sigma, np.eye(ny), dp.Dy * fs / sigma],
        ]
    )
    return control.ss(A, B, C, D)


class HInfinity(Controller):
    """H-infinity output-feedback controller from sensors to actuator forces.

    Parameters
    ----------
    model : TruckModel
        The plant.
    weights : RideWeights
        The ride cost, as gains on the normalised signals.
    shaping : HInfShaping
        Actuator weight and disturbance size.
    sensors, noise : as for :class:`controllers.lqg.LQG`.
    road : RoadDisturbance
        Sets the road model (leak corner); the disturbance scale is
        ``shaping.road_velocity``.
    order : int or None
        Reduce the controller to this order by balanced truncation (None keeps
        the full order); the reduced controller must still stabilise the
        linear plant, or the full one is kept.
    sample_time : float
        The controller is discretised (Tustin) at this interval.
    actuator_tau : float
        Time constant (s) of the actuator lag designed for (0: ideal actuator).
    sampled : bool
        Design for the sampled loop (the ZOH-discretised plant, synthesised in
        the w-plane) instead of the continuous one; right where the sample
        rate is not far above the loop's bandwidth.

    Attributes
    ----------
    gamma : float
        The H-infinity norm achieved by the full-order design.
    """

    name = "hinf"

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = HINF_WEIGHTS,
        shaping: HInfShaping = HInfShaping(),
        sensors=DEFAULT_SENSORS,
        noise=None,
        road: RoadDisturbance = RoadDisturbance(),
        order: int | None = None,
        sample_time: float = defaults.SAMPLE_TIME,
        actuator_tau: float = 0.0,
        sampled: bool = False,
    ) -> None:
        sensors = tuple(sensors)
        super().__init__(model, sensors, sample_time)
        self.weights = weights
        self.shaping = shaping
        self.road = road
        self.sampled = bool(sampled)
        self.plant = loop_plant(
            model, weights, shaping, sensors, noise, road, actuator_tau, self.sampled, sample_time
        )
        ny, nu = len(sensors), model.n_a
        K, gamma, norm = verified_hinfsyn(self.plant, ny, nu)
        self.gamma = gamma
        self.closed_loop_norm = norm
        self.full_order = K.nstates
        if order is not None and order < K.nstates:
            Kr = control.balred(K, order)
            if _stabilises(self.plant, Kr, ny, nu):
                K = Kr
        self._use(K, noise)

    def _use(self, K: control.StateSpace, noise) -> None:
        """Act with ``K`` (scaled sensors in, scaled forces out), discretised by Tustin."""
        self.K = K
        self._sigma = sensor_noise(self.measurements, noise)
        Kd = control.c2d(K, self.sample_time, method="tustin")
        self._A, self._B, self._C, self._D = (np.asarray(M) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
        self.reset()

    def reset_state(self) -> None:
        self._x = np.zeros(self._A.shape[0])

    def update(self, t, y):
        ys = np.asarray(y, dtype=float) / self._sigma
        u = self._C @ self._x + self._D @ ys
        self._x = self._A @ self._x + self._B @ ys
        return u * self.weights.force_scale

    def linear_form(self) -> LinearFeedback:
        # y scaled by σ in, force scaled by force_scale out, as update() does
        fs, s = self.weights.force_scale, self._sigma
        return LinearFeedback.build(
            self.measurements,
            self.model.n_a,
            A=self._A,
            B=self._B / s[None, :],
            C=self._C * fs,
            D=self._D / s[None, :] * fs,
        )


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
) -> control.StateSpace:
    """The generalised plant the design is synthesised on, continuous or sampled.

    Sampled: the ZOH-sampled plant in the w-plane; an H∞ design there is the
    H∞ design of the sampled loop, and Tustin maps it back exactly.
    """
    P = generalized_plant(model, weights, shaping, sensors, noise, road, actuator_tau)
    if sampled:
        P = inverse_tustin(control.c2d(P, sample_time, method="zoh"))
    return P


def verified_hinfsyn(
    P: control.StateSpace, nmeas: int, ncon: int, *, gamma_max: float = 1e3, rel_tol: float = 0.02
) -> tuple[control.StateSpace, float, float]:
    """H-infinity synthesis with a γ-bisection whose every step is checked.

    SLICOT's SB10AD (through slycot, as python-control's ``hinfsyn`` uses it)
    solves the Riccati equations for a given γ; its own γ iteration can
    accept a γ at which the near-singular X-Riccati solution gives a
    controller that does not achieve it.  Here a γ counts as achieved only
    if the closed loop is stable and its H-infinity norm, computed
    independently, is at most γ.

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
    from slycot import sb10ad

    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))

    def attempt(gamma):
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

    hi, best = gamma_max, attempt(gamma_max)
    if best is None:
        raise RuntimeError(
            f"H-infinity synthesis found no stabilising controller with "
            f"gamma <= {gamma_max:g}; check the weights"
        )
    hi = min(hi, best[1] * (1 + 1e-6))
    lo = 0.0
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 4
        trial = attempt(mid)
        if trial is None:
            lo = mid
        else:
            best, hi = trial, min(mid, trial[1] * (1 + 1e-6))
    return best[0], float(hi), float(best[1])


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
