"""The sensors of the output-feedback designs and the Kalman estimator."""

from __future__ import annotations

import control
import numpy as np

from controllers.design.plant import design_plant
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from suspension import TruckModel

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
    """Discrete Kalman filter of the linear truck and road, in current (filter) form.

    The plant is discretised with a zero-order hold at the sample time and
    the gains come from python-control ``dlqe``.  At sample k the estimate
    the controller acts on takes in that sample's measurement,
    x̂[k|k] = x̂[k|k−1] + M (y[k] − C x̂[k|k−1] − D a[k−1])
    (:meth:`filtered`), and the prediction to the next sample is
    x̂[k+1|k] = A_d x̂[k|k] + B_d a[k] (:meth:`advance`, with L = A_d M).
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
    ) -> None:
        if not (np.isfinite(latency) and 0 <= latency < sample_time):
            raise ValueError(
                f"latency must be a number of seconds in [0, sample_time = {sample_time:g}), "
                f"got {latency!r}"
            )
        A, B, G, C, D = estimator_plant(model, sensors, road, actuator_tau)
        sigma = sensor_noise(sensors, noise)
        n_a = B.shape[1]
        d = control.c2d(
            control.ss(A, np.hstack([B, G]), C, np.hstack([D, np.zeros((C.shape[0], 2))])),
            sample_time,
            method="zoh",
        )
        self.Ad, Bd, self.C = np.asarray(d.A), np.asarray(d.B), np.asarray(d.C)
        self.Bd, Gd = Bd[:, :n_a], Bd[:, n_a:]
        # white road velocity of intensity W, held over a sample: covariance W/Δt
        Qd = road.intensity / sample_time * np.eye(2)
        R = np.diag(sigma**2)
        L, P, poles = control.dlqe(self.Ad, Gd, self.C, Qd, R)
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

    def reset(self) -> None:
        self.x = np.zeros(self.Ad.shape[0])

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
