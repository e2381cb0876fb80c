"""The sensors of the output-feedback designs and the Kalman estimator.

Besides the plant's states the linear estimators learn two kinds of slow
offsets (:func:`with_offsets`), each a random walk:

Accelerometer biases
    Every accelerometer read (:func:`is_accelerometer`) has a bias b of its
    own, y = C x + D a + b, ḃ white of intensity (``bias_drift`` σ)², σ the
    sensor's noise: a slowly varying offset is learnt instead of being read
    as motion (double integrated, a 0.05 m/s² offset is a metre in 6 s).
Force offsets
    Every actuator has an unmodelled force d in parallel with it, a slow
    random walk of ``force_drift`` N per √s: the pneumatic springs, which
    share the actuators' mounts, rectify the road (a mean force of some
    0.5 kN on ISO C, which the linearisation at rest does not have).
    Without these states the estimate of the truck's heave and pitch on
    its road drifts under that force and, through the gain, runs away
    (the LQR in realistic mode sat at the force limit on ISO C).

The gains act on the plant's states only, never on the offsets.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from controllers.design.plant import design_plant
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from suspension import TruckModel
from suspension.lazy_modules import control
from suspension.validation import check_number

#: Sensors of the output-feedback designs: accelerometers and deflection sensors.
DEFAULT_SENSORS = ("seat_acc", "chassis_acc", "chassis_pitch_acc", "x13", "x23")
#: Their noise standard deviations (SI units) at the design sample rate.
DEFAULT_NOISE = {
    "seat_acc": 0.05,
    "chassis_acc": 0.05,
    "chassis_pitch_acc": 0.02,
    "x13": 1e-3,
    "x23": 1e-3,
}
#: How fast an accelerometer's bias may wander: the standard deviation of its random
#: walk after 1 s, in the sensor's noise σ (0.0075 m/s² per √s for σ = 0.05 m/s²).
#: The LQG's estimate of a constant 0.05 m/s² bias is within 20 % of it after 3.5 s
#: (a heave offset competes with the road rising under the truck, which its road
#: model finds plausible for a while); faster learning costs ride comfort (on ISO C
#: at 0.2: 2.5 s and +0.5 % a_w, at 0.3: 1.5 s and +1.4 %).
BIAS_DRIFT = 0.15
#: How fast the force offset at each actuator may wander (N per √s): the rectified
#: spring force follows the road's roughness over seconds.
FORCE_DRIFT = 30.0
#: The unit of the force-offset states (N), for a well-scaled Riccati equation.
FORCE_UNIT = 1e4


def is_accelerometer(name: str) -> bool:
    """Whether the sensor ``name`` is an accelerometer: ``*_acc`` or a coordinate's ``a<i>``."""
    return name.endswith("_acc") or re.fullmatch(r"a\d+", name) is not None


@dataclass(frozen=True)
class Offsets:
    """The offset states an estimator appends to its plant's (see the module docstring).

    Attributes
    ----------
    biased : tuple of str
        The accelerometers with a bias state, in state order (after the plant's).
    n_force : int
        Force offsets (one per actuator, after the biases; 0: none).
    intensity : ndarray
        White-noise intensity of each offset's rate (SI units² per s; force
        offsets in :data:`FORCE_UNIT`).
    """

    biased: tuple[str, ...]
    n_force: int
    intensity: np.ndarray

    @property
    def n_states(self) -> int:
        """How many states the offsets add."""
        return len(self.biased) + self.n_force


def check_drifts(bias_drift, force_drift) -> tuple[float, float]:
    """The two drifts as floats, or a ValueError naming the one out of range."""
    return (
        check_number("bias_drift", bias_drift, "noise σ per √s (0: no bias states)", low=0.0),
        check_number("force_drift", force_drift, "N per √s (0: no force offsets)", low=0.0),
    )


def force_input(model: TruckModel, sensors, road: RoadDisturbance | None = None):
    """Where a force in parallel with each actuator enters: (B_f, D_f) of the truck
    (with the road states when ``road`` is given) and of its sensors, per N."""
    dp = design_plant(model, RideWeights(wk_shaping=False), road, sensors)
    return dp.B, dp.Dy


def with_offsets(
    A, B, G, C, sensors, sigma, force_in, bias_drift: float, force_drift: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Offsets]:
    """The plant ẋ = A x + B a + G w, y = C x + … with its offset states after its own.

    ``force_in`` = (B_f, D_f) says where a force offset enters (:func:`force_input`;
    rows beyond B_f's, such as the actuator states, get none); ``sigma`` are the
    sensors' noise levels, which scale ``bias_drift``.  The offsets' noise enters
    through new columns of G, after the others.

    Returns
    -------
    A, B, G, C : ndarray
        The augmented plant.
    Offsets
        What was appended and the intensity of each offset's noise.
    """
    sensors = tuple(sensors)
    biased = tuple(s for s in sensors if is_accelerometer(s)) if bias_drift > 0 else ()
    n, ny, n_a = A.shape[0], C.shape[0], B.shape[1]
    rows = [sensors.index(s) for s in biased]
    S = np.zeros((ny, len(biased)))
    S[rows, range(len(biased))] = 1.0
    Bf, Df = np.zeros((n, 0)), np.zeros((ny, 0))
    if force_drift > 0:
        Bf = np.zeros((n, n_a))
        Bf[: force_in[0].shape[0]] = force_in[0] * FORCE_UNIT
        Df = force_in[1] * FORCE_UNIT
    no = len(biased) + Bf.shape[1]
    A = np.block([[A, np.zeros((n, len(biased))), Bf], [np.zeros((no, n + no))]])
    B = np.vstack([B, np.zeros((no, n_a))])
    G = np.block([[G, np.zeros((n, no))], [np.zeros((no, G.shape[1])), np.eye(no)]])
    C = np.hstack([C, S, Df])
    intensity = np.r_[
        (bias_drift * np.asarray(sigma, dtype=float)[rows]) ** 2,
        np.full(Bf.shape[1], (force_drift / FORCE_UNIT) ** 2),
    ]
    return A, B, G, C, Offsets(biased, Bf.shape[1], intensity)


def sensor_noise(sensors, noise: dict[str, float] | None = None) -> np.ndarray:
    """Noise standard deviation of each sensor: ``noise`` over :data:`DEFAULT_NOISE`."""
    levels = {**DEFAULT_NOISE, **(noise or {})}
    missing = [s for s in sensors if s not in levels]
    if missing:
        raise ValueError(f"no noise level given for sensor(s) {missing}")
    sigma = np.array([levels[s] for s in sensors], dtype=float)
    if not np.all(np.isfinite(sigma) & (sigma > 0)):
        raise ValueError(
            f"sensor noise levels must be finite and > 0, got {dict(zip(sensors, sigma))}"
        )
    return sigma


def filter_gain(P: np.ndarray, C: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The gain M of the measurement update x̂[k|k] = x̂[k|k−1] + M (y[k] − ŷ[k|k−1]).

    ``P`` is the steady prediction-error covariance of ``dlqe``, so that its
    predictor gain is L = A M: the filter uses each sample's measurement in
    that sample's estimate, and predicts to the next one exactly as before.
    """
    S = C @ P @ C.T + R
    return np.linalg.solve(S, C @ P.T).T


def estimator_plant(model: TruckModel, sensors, road: RoadDisturbance, actuator_tau: float = 0.0):
    """The linear truck with the two road displacements as extra states.

    Returns (A, B, G, C, D): ẋ = A x + B a + G w and y = C x + D a, with w
    the two road velocities; x = (truck states, u_rear, u_front[, actuator
    forces when ``actuator_tau`` > 0, a their command]).
    """
    dp = design_plant(model, RideWeights(wk_shaping=False), road, sensors, actuator_tau)
    if np.max(np.abs(dp.Fy)) > 1e-9 * max(np.max(np.abs(dp.Cy)), 1.0):
        raise ValueError("a sensor sees the road velocity directly; choose other sensors")
    return dp.A, dp.B, dp.E, dp.Cy, dp.Dy


class DiscreteEstimator:
    """Discrete Kalman filter of the linear truck, road and offsets, in current (filter) form.

    The plant is discretised with a zero-order hold at the sample time and
    the gains come from python-control ``dlqe``.  At sample k the estimate
    the controller acts on takes in that sample's measurement,
    x̂[k|k] = x̂[k|k−1] + M (y[k] − C x̂[k|k−1] − D a[k−1])
    (:meth:`filtered`), and the prediction to the next sample is
    x̂[k+1|k] = A_d x̂[k|k] + B_d a[k] (:meth:`advance`, with L = A_d M).

    The state is x = (truck, u_rear, u_front[, actuator forces], accelerometer
    biases, force offsets): the first ``n_plant`` are the design plant's (what
    a gain acts on), then the offsets of :attr:`offsets` (see the module
    docstring; :meth:`bias` reads the biases).
    """

    def __init__(
        self,
        model: TruckModel,
        sensors,
        noise: dict[str, float] | None,
        road: RoadDisturbance,
        sample_time: float,
        latency: float = 0.0,
        actuator_tau: float = 0.0,
        bias_drift: float = BIAS_DRIFT,
        force_drift: float = FORCE_DRIFT,
    ) -> None:
        bias_drift, force_drift = check_drifts(bias_drift, force_drift)
        if not (np.isfinite(latency) and 0 <= latency < sample_time):
            raise ValueError(
                f"latency must be a number of seconds in [0, sample_time = {sample_time:g}), "
                f"got {latency!r}"
            )
        sensors = tuple(sensors)
        A, B, G, C, D = estimator_plant(model, sensors, road, actuator_tau)
        sigma = sensor_noise(sensors, noise)
        self.n_plant = A.shape[0]
        A, B, G, C, self.offsets = with_offsets(
            A, B, G, C, sensors, sigma, force_input(model, sensors, road), bias_drift, force_drift
        )
        n_a = B.shape[1]
        d = control.c2d(
            control.ss(A, np.hstack([B, G]), C, np.hstack([D, np.zeros((C.shape[0], G.shape[1]))])),
            sample_time,
            method="zoh",
        )
        self.Ad, Bd, self.C = np.asarray(d.A), np.asarray(d.B), np.asarray(d.C)
        # the forces; the noise inputs (road velocities, then the offsets' rates)
        self.Bd, self.Gd = Bd[:, :n_a], Bd[:, n_a:]
        # white noise of intensity W held over a sample: covariance W/Δt
        self.Qd = np.diag(np.r_[np.full(2, road.intensity), self.offsets.intensity]) / sample_time
        R = np.diag(sigma**2)
        L, P, poles = control.dlqe(self.Ad, self.Gd, self.C, self.Qd, R)
        self.L, self.poles = np.asarray(L), np.asarray(poles)
        self.M = filter_gain(np.asarray(P), self.C, R)
        if np.max(np.abs(self.poles)) >= 1:
            raise RuntimeError(
                f"Kalman estimator is not stable: |poles| up to {np.max(np.abs(self.poles)):.4f}"
            )
        self.D = D
        # with a latency L the old force acts for L, the new one for the rest of the sample
        self.latency = float(latency)
        self.B_new = self.Bd
        self.Phi_ahead, self.B_ahead = np.eye(self.Ad.shape[0]), np.zeros_like(self.Bd)
        if latency > 0:
            sys = control.ss(A, B, np.eye(A.shape[0]), 0)
            self.B_new = np.asarray(control.c2d(sys, sample_time - latency, method="zoh").B)
            ahead = control.c2d(sys, latency, method="zoh")
            self.Phi_ahead, self.B_ahead = np.asarray(ahead.A), np.asarray(ahead.B)
        self.B_old = self.Bd - self.B_new
        self.reset()

    @property
    def biased(self) -> tuple[str, ...]:
        """The accelerometers whose bias is estimated."""
        return self.offsets.biased

    def reset(self) -> None:
        self.x = np.zeros(self.Ad.shape[0])

    def bias(self, x: np.ndarray | None = None) -> dict[str, float]:
        """The bias estimate of each accelerometer in ``x`` (default the prediction), by name."""
        x = self.x if x is None else np.asarray(x)
        return dict(zip(self.biased, x[self.n_plant : self.n_plant + len(self.biased)].tolist()))

    def force_offsets(self, x: np.ndarray | None = None) -> np.ndarray:
        """The force offset (N) at each actuator in ``x`` (default the prediction)."""
        x = self.x if x is None else np.asarray(x)
        return x[x.size - self.offsets.n_force :] * FORCE_UNIT if self.offsets.n_force else x[:0]

    def advance(self, a: np.ndarray, y: np.ndarray, a_measured: np.ndarray) -> None:
        """One sample: y was measured under forces ``a_measured``, which act on for the
        latency; ``a`` is applied next."""
        innovation = y - self.C @ self.x - self.D @ a_measured
        self.x = self.Ad @ self.x + self.B_new @ a + self.B_old @ a_measured + self.L @ innovation

    def filtered(self, y: np.ndarray, a_measured: np.ndarray) -> np.ndarray:
        """The estimate at this sample with its measurement ``y`` (taken under ``a_measured``)."""
        return self.x + self.M @ (y - self.C @ self.x - self.D @ a_measured)

    def ahead(self, a_measured: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """The estimate ``x`` (default the prediction) at the end of the latency, when this
        sample's force acts."""
        x = self.x if x is None else x
        return self.Phi_ahead @ x + self.B_ahead @ a_measured
