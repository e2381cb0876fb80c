"""The road as a random disturbance, and the sensors of the output-feedback designs."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from suspension import TruckModel
from suspension.linear import linearize

#: Sensors of the output-feedback designs: accelerometers and deflection sensors.
DEFAULT_SENSORS = ("seat_acc", "chassis_acc", "chassis_pitch_acc", "x13", "x23")
#: Their noise standard deviations (SI units) at the design sample rate.
DEFAULT_NOISE = {"seat_acc": 0.05, "chassis_acc": 0.05, "chassis_pitch_acc": 0.02,
                 "x13": 1e-3, "x23": 1e-3}
ISO_N0 = 0.1


@dataclass(frozen=True)
class RoadDisturbance:
    """An ISO 8608 road seen as coloured noise at the wheels.

    The road velocity under each wheel is white with one-sided PSD
    (2π n0)² Gd(n0) v; the displacement is its integral, with a slow leak
    (corner ``leak_hz``) so that the design plant stays stabilisable.  The
    rear wheel's delay is ignored (the two wheels are taken as independent).
    """

    gd0: float = 256e-6       # Gd(n0) of class C (m³)
    speed: float = 20.0       # m/s
    leak_hz: float = 0.05

    @property
    def velocity_psd(self) -> float:
        """One-sided PSD of the road velocity at a wheel ((m/s)²/Hz)."""
        return (2 * np.pi * ISO_N0) ** 2 * self.gd0 * self.speed

    @property
    def intensity(self) -> float:
        """Two-sided white-noise intensity of the road velocity ((m/s)²·s)."""
        return self.velocity_psd / 2

    def augment(self, A: np.ndarray, E: np.ndarray, C: np.ndarray, F: np.ndarray):
        """Turn the four road inputs of a linear model into two states and white noise.

        ``E`` and ``F`` are the state and output matrices of the road inputs
        (u_rear, u_front, u̇_rear, u̇_front).  With u̇ = w − leak·u the model
        becomes ẋ = A' x' + G w, y = C' x' + F_w w, x' = (x, u_rear, u_front).

        Returns
        -------
        A', G, C', F_w
        """
        n, leak = A.shape[0], 2 * np.pi * self.leak_hz
        Eu, Ev, Fu, Fv = E[:, :2], E[:, 2:], F[:, :2], F[:, 2:]
        A_aug = np.block([[A, Eu - leak * Ev], [np.zeros((2, n)), -leak * np.eye(2)]])
        return A_aug, np.vstack([Ev, np.eye(2)]), np.hstack([C, Fu - leak * Fv]), Fv


def estimator_plant(model: TruckModel, sensors, road: RoadDisturbance):
    """The linear truck with the two road displacements as extra states.

    Returns (A, B, G, C, D): ẋ = A x + B a + G w and y = C x + D a, with w
    the two road velocities; x = (truck states, u_rear, u_front).
    """
    sys = linearize(model, outputs=sensors, road_inputs=True)
    n_a = model.n_a
    A0, B0, C0, D0 = (np.asarray(M) for M in (sys.A, sys.B, sys.C, sys.D))
    A, G, C, Fv = road.augment(A0, B0[:, n_a:], C0, D0[:, n_a:])
    B = np.vstack([B0[:, :n_a], np.zeros((2, n_a))])
    Da = D0[:, :n_a]
    if np.max(np.abs(Fv)) > 1e-9 * max(np.max(np.abs(C0)), 1.0):
        raise ValueError("a sensor sees the road velocity directly; choose other sensors")
    return A, B, G, C, Da


class DiscreteEstimator:
    """Discrete Kalman estimator (predictor form) of the linear truck and road.

    The plant is discretised with a zero-order hold at the sample time and
    the gain L comes from python-control ``dlqe``:
    x̂[k+1] = A_d x̂[k] + B_d a[k] + L (y[k] − C x̂[k] − D a[k]).
    """

    def __init__(self, model: TruckModel, sensors, noise: dict[str, float],
                 road: RoadDisturbance, sample_time: float) -> None:
        A, B, G, C, D = estimator_plant(model, sensors, road)
        missing = [s for s in sensors if s not in noise]
        if missing:
            raise ValueError(f"no noise level given for sensor(s) {missing}")
        sigma = np.array([noise[s] for s in sensors], dtype=float)
        if not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise ValueError(f"sensor noise levels must be finite and > 0, got {noise}")
        n_a = B.shape[1]
        d = control.c2d(control.ss(A, np.hstack([B, G]), C, np.hstack([D, np.zeros((C.shape[0], 2))])),
                        sample_time, method="zoh")
        self.Ad, Bd, self.C = np.asarray(d.A), np.asarray(d.B), np.asarray(d.C)
        self.Bd, Gd = Bd[:, :n_a], Bd[:, n_a:]
        # white road velocity of intensity W, held over a sample: covariance W/Δt
        Qd = road.intensity / sample_time * np.eye(2)
        L, _, poles = control.dlqe(self.Ad, Gd, self.C, Qd, np.diag(sigma ** 2))
        self.L, self.poles = np.asarray(L), np.asarray(poles)
        if np.max(np.abs(self.poles)) >= 1:
            raise RuntimeError(f"Kalman estimator is not stable: |poles| up to "
                               f"{np.max(np.abs(self.poles)):.4f}")
        self.D = D
        self.reset()

    def reset(self) -> None:
        self.x = np.zeros(self.Ad.shape[0])

    def advance(self, a: np.ndarray, y: np.ndarray, a_measured: np.ndarray) -> None:
        """One sample: y was measured under forces ``a_measured``; ``a`` is applied next."""
        innovation = y - self.C @ self.x - self.D @ a_measured
        self.x = self.Ad @ self.x + self.Bd @ a + self.L @ innovation
