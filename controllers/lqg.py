"""LQG output feedback: the LQR gain on a Kalman estimate from realistic sensors."""

from __future__ import annotations

import numpy as np

from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS, DiscreteEstimator
from controllers.interface import Controller
from controllers.lqr import StateFeedback, lqr_design
from suspension import TruckModel, defaults
from suspension.analysis.linearization import state_names
from suspension.simulation.engine import LinearFeedback


class LQG(Controller):
    """LQR gain on a Kalman estimate of the truck and road states.

    Parameters
    ----------
    model : TruckModel
        The plant.
    weights : RideWeights
        The ride cost of the state-feedback gain.
    sensors : sequence of str
        Measured signals (accelerometers, deflection sensors); with
        ``wk_shaping`` it must include ``seat_acc``.
    noise : dict
        Noise standard deviation of each sensor (SI units), over
        :data:`~controllers.estimation.kalman.DEFAULT_NOISE`.
    road : RoadDisturbance
        The road the estimator expects (class and speed).
    sample_time : float
        Sampling interval (s).
    latency : float
        Delay (s) from the sample to the force taking effect, < sample_time:
        the gain acts on the estimate predicted across it, and the estimator
        knows the old force acts until then.
    actuator_tau : float
        Time constant (s) of the actuator lag both the gain and the
        estimator are designed with (0: an ideal force source).
    """

    name = "lqg"
    #: The estimate carries the road states, so the regulator sees the road
    #: coming through the tyres; a higher effort weight than the LQR's keeps
    #: the forces moderate.
    DEFAULT_WEIGHTS = RideWeights(effort=0.7)

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = DEFAULT_WEIGHTS,
        sensors=DEFAULT_SENSORS,
        noise=None,
        road: RoadDisturbance = RoadDisturbance(),
        sample_time: float = defaults.SAMPLE_TIME,
        latency: float = 0.0,
        actuator_tau: float = 0.0,
    ) -> None:
        sensors = tuple(sensors)
        if weights.wk_shaping and "seat_acc" not in sensors:
            raise ValueError("sensors must include 'seat_acc' when weights.wk_shaping is on")
        super().__init__(model, sensors, sample_time)
        self.weights = weights
        self.road = road
        # the regulator acts on the estimated truck and road states and the W_k state
        self.lqr = lqr_design(model, weights, road, actuator_tau)
        self.state_feedback = StateFeedback(self.lqr, self.sample_time)
        self.estimator = DiscreteEstimator(
            model, sensors, noise, road, self.sample_time, latency, actuator_tau
        )
        self._seat = sensors.index("seat_acc") if "seat_acc" in sensors else None
        self.reset()

    def reset_state(self) -> None:
        self.estimator.reset()
        self.state_feedback.reset()
        self._a = np.zeros(self.model.n_a)
        self._y = np.zeros(len(self.measurements))
        self._filtered = self.estimator.x

    def update(self, t, y):
        self._y = np.asarray(y, dtype=float)
        # the estimate takes in this sample's measurement before the gain acts on it
        x = self._filtered = self.estimator.filtered(self._y, self._a)
        if self.estimator.latency > 0:
            x = self.estimator.ahead(self._a, x)
        a = self.state_feedback.forces(x)
        if self._seat is not None:
            self.state_feedback.take_in(self._y[self._seat])
        return a

    def linear_form(self) -> LinearFeedback | None:
        """The filter, the W_k state and the gain as one linear law.

        Its state is (x̂[k|k−1], W_k state, the force held), the last because
        the filtered estimate reads it: x̂[k|k] = (I − M C) x̂ + M y − M D a[k−1].
        """
        est, K = self.estimator, self.lqr.K
        if est.latency > 0:  # the prediction across the latency needs the force held
            return None
        ne, ny, n_a = est.Ad.shape[0], len(self.measurements), self.model.n_a
        f = self.state_feedback.comfort_filter
        nw = 0 if f is None else f.n_states
        n = ne + nw + n_a
        Kx, Kw = K[:, :ne], K[:, ne:]
        update = np.eye(ne) - est.M @ est.C  # x̂[k|k] from x̂[k|k−1]
        A, B = np.zeros((n, n)), np.zeros((n, ny))
        A[:ne, :ne] = est.Ad @ update
        A[:ne, ne + nw :] = -est.Ad @ est.M @ est.D
        B[:ne] = est.Ad @ est.M
        if f is not None:
            A[ne : ne + nw, ne : ne + nw] = f.A
            B[ne : ne + nw, self._seat] = f.B
        C = np.hstack([-Kx @ update, -Kw, Kx @ est.M @ est.D])
        E = np.vstack([est.Bd, np.zeros((nw, n_a)), np.eye(n_a)])
        return LinearFeedback.build(self.measurements, n_a, A=A, B=B, C=C, D=-Kx @ est.M, E=E)

    estimator_name = "kalman"

    def estimate(self) -> dict[str, float]:
        """The Kalman estimate of the truck states at this sample (its measurement in), by name."""
        names = state_names(self.model)
        return dict(zip(names, self._filtered[: len(names)].tolist()))

    def applied(self, forces):
        # the estimator predicts with the force the plant really got
        a = np.asarray(forces, dtype=float)
        self.estimator.advance(a, self._y, self._a)
        self._a = a
