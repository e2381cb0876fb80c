"""Extended Kalman filter on the nonlinear truck, for the MPC.

The filter runs on the same CasADi model as the plant and the MPC's
prediction: the state-space form x = (q, q̇) (p10 eliminated), discretised
by RK4 over one sample with the forces and road inputs held, and the
measurement function of the named sensors (:mod:`suspension.truck.signals`).
Its Jacobians are CasADi's exact ones.  The road inputs come from the
controller's road knowledge, never from the plant.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension import TruckModel
from suspension.analysis.linearization import state_names
from suspension.truck.signals import signal_function
from suspension.validation import check_sample_time

#: Process noise σ per sample: coordinates (m, rad) and velocities (m/s, rad/s);
#: the axles' velocities carry the road's unmodelled part and get more.
PROCESS_NOISE = {"q": 1e-5, "v": 5e-3, "v_axle": 0.05}
#: RK4 steps per sample in the prediction.
SUBSTEPS = 2


class ExtendedKalmanFilter:
    """EKF of the truck's 20 states from noisy sensors.

    Parameters
    ----------
    model : TruckModel
        The model the filter predicts with.
    sensors : sequence of str
        Signals it reads, in order.
    sigma : array_like
        Noise σ of each sensor (SI units).
    sample_time : float
        Sampling interval (s).
    """

    name = "ekf"

    def __init__(
        self, model: TruckModel, sensors: Sequence[str], sigma, sample_time: float
    ) -> None:
        self.model, self.sensors = model, tuple(sensors)
        self.sample_time = check_sample_time(sample_time)
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != (len(self.sensors),) or not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise ValueError(f"sigma must be {len(self.sensors)} finite values > 0, got {sigma}")
        self.R = np.diag(sigma**2)
        self.names = state_names(model)
        self.Q = np.diag(self._process_sigma() ** 2)
        self._build()
        self.reset()

    def _process_sigma(self) -> np.ndarray:
        nq = len(self.names) // 2
        s = np.r_[np.full(nq, PROCESS_NOISE["q"]), np.full(nq, PROCESS_NOISE["v"])]
        for axle in ("v1", "v2"):
            s[self.names.index(axle)] = PROCESS_NOISE["v_axle"]
        return s

    def _build(self) -> None:
        m = self.model
        nq = len(m.state_space_indices)
        x = ca.SX.sym("x", 2 * nq)
        a = ca.SX.sym("a", m.n_a)
        u = ca.SX.sym("u", m.n_road)
        p, v = m.full_coordinates(x[:nq], x[nq:])
        y = signal_function(m, self.sensors)(p, v, u, a)
        self._measure = ca.Function("ekf_measure", [x, a, u], [y, ca.jacobian(y, x)])
        self._symbols = (x, a, u)
        self._steps: dict[float, ca.Function] = {}

    def _step(self, duration: float) -> ca.Function:
        """(x, a, u) -> (x after ``duration`` s, its Jacobian): RK4, held inputs."""
        key = round(duration, 12)
        if key not in self._steps:
            m, (x, a, u) = self.model, self._symbols
            nq = len(m.state_space_indices)
            n = max(1, int(np.ceil(duration / (self.sample_time / SUBSTEPS) - 1e-9)))
            h = duration / n

            def f(x):
                return m.state_space_rhs(x[:nq], x[nq:], u, a)

            xn = x
            for _ in range(n):
                k1 = f(xn)
                k2 = f(xn + h / 2 * k1)
                k3 = f(xn + h / 2 * k2)
                k4 = f(xn + h * k3)
                xn = xn + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._steps[key] = ca.Function("ekf_step", [x, a, u], [xn, ca.jacobian(xn, x)])
        return self._steps[key]

    def prepare(self, latency: float = 0.0) -> None:
        """Build the prediction steps a loop with ``latency`` uses, before it starts.

        They are built on first use otherwise, in the first sample (some
        10 ms: a deadline miss that no real controller, set up before the
        drive, would have).
        """
        for duration in {latency, self.sample_time - latency, self.sample_time}:
            if duration > 0:
                self._step(duration)

    def reset(self) -> None:
        """Start at rest with a small uncertainty (the truck starts at equilibrium)."""
        self.x = np.zeros(len(self.names))
        self.P = np.diag(
            np.r_[np.full(len(self.names) // 2, 1e-6), np.full(len(self.names) // 2, 1e-4)]
        )

    def correct(self, y: np.ndarray, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Take in measurements ``y`` taken under forces ``a`` and road inputs ``u``."""
        y_hat, H = (np.array(o) for o in self._measure(self.x, a, u))
        S = H @ self.P @ H.T + self.R
        K = np.linalg.solve(S, H @ self.P).T
        self.x = self.x + K @ (np.asarray(y, dtype=float) - y_hat.ravel())
        I_KH = np.eye(self.x.size) - K @ H
        # Joseph form: P stays symmetric positive definite to rounding
        self.P = I_KH @ self.P @ I_KH.T + K @ self.R @ K.T
        return self.x

    def _advance(self, a: np.ndarray, u: np.ndarray, duration: float) -> None:
        xn, F = (np.array(o) for o in self._step(duration)(self.x, a, u))
        self.x = xn.ravel()
        # the process noise grows with the time it acts over
        self.P = F @ self.P @ F.T + self.Q * (duration / self.sample_time)

    def predict_split(
        self, a_old: np.ndarray, a_new: np.ndarray, latency: float, u: np.ndarray
    ) -> None:
        """Advance one sample: ``a_old`` for ``latency`` s, then ``a_new``."""
        if latency > 0:
            self._advance(a_old, u, latency)
        self._advance(a_new, u, self.sample_time - latency)

    def ahead(self, a: np.ndarray, u: np.ndarray, duration: float) -> np.ndarray:
        """The estimate predicted ``duration`` s ahead (the filter itself unchanged)."""
        return np.array(self._step(duration)(self.x, a, u)[0]).ravel()

    def estimate(self) -> dict[str, float]:
        """The present estimate by state name (p1 … v11)."""
        return dict(zip(self.names, self.x.tolist()))
