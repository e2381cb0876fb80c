"""LQG output feedback: the LQR gain on a Kalman estimate from realistic sensors."""

from __future__ import annotations

import numpy as np

from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import (
    BIAS_DRIFT,
    DEFAULT_SENSORS,
    FORCE_DRIFT,
    DiscreteEstimator,
)
from controllers.interface import Controller
from controllers.lqr import StateFeedback, lqr_design
from suspension import TruckModel, defaults
from suspension.analysis.linearization import state_names
from suspension.simulation.engine import LinearFeedback


class LQG(Controller):
    """LQR gain on a Kalman estimate of the truck and road states.

    The estimator also learns the bias of each accelerometer it reads and
    an unmodelled force at each actuator
    (:class:`~controllers.estimation.kalman.DiscreteEstimator`); the gain
    acts on the truck, road and actuator states only, and the W_k filter
    takes in the seat acceleration less its estimated bias.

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
    bias_drift : float
        How fast the estimator lets each accelerometer's bias wander, in the
        sensor's noise σ per √s, >= 0; 0: no bias states.
    force_drift : float
        How fast the estimator lets the force offset at each actuator wander
        (N per √s), >= 0; 0: no force offsets.
    """

    name = "lqg"
    #: Tuned in the realistic loop on ISO C at 20 m/s (``truck-suspension tune
    #: lqg-iso-c``): the lowest a_w with the force RMS ≤ 8 kN, the travel ≤ 100 mm,
    #: the tyre loads ≤ passive + 10 % and no lift-off, the same rules holding on the
    #: large bump and on ISO C at 10 and 30 m/s; on held-out seeds −28 %.
    DEFAULT_WEIGHTS = RideWeights(comfort=13.88, road_holding=0.7453, travel=5.540, effort=1.326)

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
        bias_drift: float = BIAS_DRIFT,
        force_drift: float = FORCE_DRIFT,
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
            model,
            sensors,
            noise,
            road,
            self.sample_time,
            latency,
            actuator_tau,
            bias_drift,
            force_drift,
        )
        self._seat = sensors.index("seat_acc") if "seat_acc" in sensors else None
        # the row that reads the seat accelerometer's bias from the estimate (zeros: none)
        self._seat_bias = np.zeros(self.estimator.Ad.shape[0])
        if "seat_acc" in self.estimator.biased:
            self._seat_bias[self.estimator.n_plant + self.estimator.biased.index("seat_acc")] = 1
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
        a = self.state_feedback.forces(x[: self.estimator.n_plant])  # not the offsets
        if self._seat is not None:
            self.state_feedback.take_in(self._y[self._seat] - self._seat_bias @ self._filtered)
        return a

    def linear_form(self) -> LinearFeedback:
        """The filter, the W_k state, the prediction across the latency and the gain as one
        linear law.

        Its state is (x̂[k|k−1], W_k state, the force held), the last because
        the filtered estimate reads it: x̂[k|k] = (I − M C) x̂ + M y − M D a[k−1],
        and the gain acts on that estimate carried across the latency,
        Φ_L x̂[k|k] + Γ_L a[k−1] (the identity and zero without one).  The
        estimate's offset states get no gain; the W_k filter takes in
        y_seat − b̂_seat[k|k].
        """
        est, K = self.estimator, self.lqr.K
        ne, ny, n_a = est.Ad.shape[0], len(self.measurements), self.model.n_a
        f = self.state_feedback.comfort_filter
        nw = 0 if f is None else f.n_states
        n = ne + nw + n_a
        n_plant = est.n_plant
        Kx = np.hstack([K[:, :n_plant], np.zeros((n_a, ne - n_plant))])  # offsets: no gain
        Kw = K[:, n_plant:]
        update = np.eye(ne) - est.M @ est.C  # x̂[k|k] from x̂[k|k−1]
        ahead = Kx @ est.Phi_ahead  # the gain on the estimate carried across the latency
        A, B = np.zeros((n, n)), np.zeros((n, ny))
        A[:ne, :ne] = est.Ad - est.L @ est.C
        A[:ne, ne + nw :] = est.B_old - est.L @ est.D
        B[:ne] = est.L
        if f is not None:
            # the seat acceleration less its bias estimate b̂[k|k] = e x̂[k|k]
            e, seat = self._seat_bias, np.zeros(ny)
            seat[self._seat] = 1.0
            A[ne : ne + nw, :ne] = -np.outer(f.B, e @ update)
            A[ne : ne + nw, ne : ne + nw] = f.A
            A[ne : ne + nw, ne + nw :] = np.outer(f.B, e @ est.M @ est.D)
            B[ne : ne + nw] = np.outer(f.B, seat - e @ est.M)
        C = np.hstack([-ahead @ update, -Kw, ahead @ est.M @ est.D - Kx @ est.B_ahead])
        E = np.vstack([est.B_new, np.zeros((nw, n_a)), np.eye(n_a)])
        # estimate() reads the filtered truck states x̂[k|k] of this state and y
        names = state_names(self.model)
        G = np.hstack([update, np.zeros((ne, nw)), -est.M @ est.D])[: len(names)]
        return LinearFeedback.build(
            self.measurements,
            n_a,
            A=A,
            B=B,
            C=C,
            D=-ahead @ est.M,
            E=E,
            estimate=(names, G, est.M[: len(names)]),
        )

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
