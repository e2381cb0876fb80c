"""LQR state feedback and LQG output feedback, designed on the linearised truck."""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from suspension import TruckModel
from suspension.linear import linearize, state_names
from suspension.ride import ISO2631Weighting

from .base import Controller
from .estimation import DEFAULT_NOISE, DEFAULT_SENSORS, DiscreteEstimator, RoadDisturbance

#: Performance outputs of the designs, in the order of their weights.
PERFORMANCE_OUTPUTS = ("seat_acc", "tyre_force_rear", "tyre_force_front", "x13", "x23")


@dataclass(frozen=True)
class RideWeights:
    """Weights of the quadratic ride cost, on normalised signals.

    J = ∫ comfort·(W_k a_seat / 1 m/s²)² + road_holding·Σ(ΔF_tyre / F_static)²
        + travel·Σ(x / travel_scale)² + effort·Σ(a / force_scale)² dt

    Attributes
    ----------
    comfort, road_holding, travel, effort : float
        Non-negative weights (effort > 0).
    travel_scale : float
        Suspension travel that counts as 1 (m).
    force_scale : float
        Actuator force that counts as 1 (N).
    wk_shaping : bool
        Weight the seat acceleration through ISO 2631-1 W_k (the controller
        then runs the weighting filter on the measured seat acceleration).
    """

    comfort: float = 10.0
    road_holding: float = 1.0
    travel: float = 10.0
    effort: float = 0.1
    travel_scale: float = 0.1
    force_scale: float = 1e4
    wk_shaping: bool = True

    def __post_init__(self):
        for name in ("comfort", "road_holding", "travel"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        for name in ("effort", "travel_scale", "force_scale"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")


@dataclass
class DesignPlant:
    """The linearised truck augmented for design: states, the actuator and road
    inputs, and the normalised performance outputs z = C_z x + D_z a."""

    A: np.ndarray
    B: np.ndarray        # actuator inputs
    E: np.ndarray        # road inputs (u_rear, u_front, u_rear_dot, u_front_dot), or the
    #                      two road velocities when the road is modelled as states
    Cz: np.ndarray
    Dz: np.ndarray       # on actuator inputs
    Fz: np.ndarray       # on road inputs
    weights_vector: np.ndarray
    n_plant: int          # truck states
    n_measured: int       # truck (and road) states the gain acts on before the filter
    filter: control.StateSpace | None = field(default=None)
    plant: control.StateSpace | None = field(default=None)


def design_plant(model: TruckModel, weights: RideWeights,
                 road: RoadDisturbance | None = None) -> DesignPlant:
    """The linearised truck for design, in normalised performance outputs.

    With ``road``, the two road displacements become (leaky-integrator) states
    driven by the white road velocities, so that a gain can act on the tyre
    deflection rather than on absolute heights; with ``wk_shaping`` the W_k
    filter on the seat acceleration is appended.  State order: truck, road,
    filter.
    """
    sys = linearize(model, outputs=PERFORMANCE_OUTPUTS, road_inputs=True)
    n_a = model.n_a
    A, B, C, D = (np.asarray(M) for M in (sys.A, sys.B, sys.C, sys.D))
    Ba, Bu = B[:, :n_a], B[:, n_a:]
    Da, Du = D[:, :n_a], D[:, n_a:]
    rest = model.equilibrium.rest_forces
    scale = np.array([1.0, -rest["10"], -rest["20"], weights.travel_scale, weights.travel_scale])
    Cn, Dan, Dun = C / scale[:, None], Da / scale[:, None], Du / scale[:, None]
    n = A.shape[0]
    if road is not None:
        # the road inputs become states driven by white road velocity
        A, Bu, Cn, Dun = road.augment(A, Bu, Cn, Dun)
        Ba = np.vstack([Ba, np.zeros((2, n_a))])
    n_truck = n
    n = A.shape[0]
    filt = None
    if weights.wk_shaping:
        filt = ISO2631Weighting("k", band_limiting=False).state_space()
        Aw, Bw, Cw, Dw = (np.asarray(M) for M in (filt.A, filt.B, filt.C, filt.D))
        nw = Aw.shape[0]
        # seat acceleration s = C0 x + Da0 a + Du0 u drives the filter
        A = np.block([[A, np.zeros((n, nw))], [Bw @ Cn[:1], Aw]])
        Ba = np.vstack([Ba, Bw @ Dan[:1]])
        Bu = np.vstack([Bu, Bw @ Dun[:1]])
        Cn = np.vstack([np.hstack([Dw @ Cn[:1], Cw]), np.hstack([Cn[1:], np.zeros((4, nw))])])
        Dan = np.vstack([Dw @ Dan[:1], Dan[1:]])
        Dun = np.vstack([Dw @ Dun[:1], Dun[1:]])
    q = np.array([weights.comfort, weights.road_holding, weights.road_holding,
                  weights.travel, weights.travel])
    return DesignPlant(A, Ba, Bu, Cn, Dan, Dun, q, n_truck, n, filt, sys)


def lqr_solution(dp: DesignPlant, weights: RideWeights
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gain K (a = −K x), Riccati solution S and closed-loop eigenvalues of the ride cost."""
    W = np.diag(dp.weights_vector)
    n_a = dp.B.shape[1]
    Q = dp.Cz.T @ W @ dp.Cz
    R = dp.Dz.T @ W @ dp.Dz + weights.effort * np.eye(n_a) / weights.force_scale ** 2
    N = dp.Cz.T @ W @ dp.Dz
    Q, R = (Q + Q.T) / 2, (R + R.T) / 2  # symmetric to rounding, as care() insists
    K, S, E = control.lqr(dp.A, dp.B, Q, R, N)
    return np.asarray(K), np.asarray(S), np.asarray(E)


def lqr_gain(dp: DesignPlant, weights: RideWeights) -> tuple[np.ndarray, np.ndarray]:
    """State-feedback gain K (a = −K x) and the closed-loop eigenvalues."""
    K, _, E = lqr_solution(dp, weights)
    return K, E


class LQR(Controller):
    """LQR state feedback a = −K x on the full plant state (and the W_k filter state).

    Parameters
    ----------
    model : TruckModel
        The plant (its actuators are the inputs).
    weights : RideWeights
        The ride cost.
    sample_time : float
        Sampling interval (s); the W_k filter runs discretised at this rate.
    """

    name = "lqr"

    def __init__(self, model: TruckModel, weights: RideWeights = RideWeights(),
                 sample_time: float = 0.01, road: RoadDisturbance | None = None) -> None:
        self.weights = weights
        self.design = design_plant(model, weights, road)
        self.K, self.poles = lqr_gain(self.design, weights)
        if np.any(np.real(self.poles) >= 0):
            raise RuntimeError(f"LQR design is not stabilising: poles {self.poles}")
        # with a road model the gain also needs the road states: only LQG has them
        meas = state_names(model) + (["u_rear_state", "u_front_state"] if road else []) \
            + (["seat_acc"] if weights.wk_shaping else [])
        super().__init__(model, meas, sample_time)
        self._filter = None
        if weights.wk_shaping:
            self._filter = control.c2d(self.design.filter, self.sample_time, method="zoh")
        self.reset()

    def reset(self) -> None:
        self._xw = np.zeros(self.design.A.shape[0] - self.design.n_measured)

    def update(self, t, y):
        n = self.design.n_measured
        x = np.concatenate([y[:n], self._xw])
        a = -self.K @ x
        if self._filter is not None:
            # the filter state advances with the seat acceleration just measured
            Fw = self._filter
            self._xw = np.asarray(Fw.A) @ self._xw + np.asarray(Fw.B).ravel() * y[n]
        return a

    def closed_loop(self) -> control.StateSpace:
        """Linear closed loop from the road inputs to performance outputs and forces."""
        dp = self.design
        A = dp.A - dp.B @ self.K
        C = np.vstack([dp.Cz - dp.Dz @ self.K, -self.K])
        D = np.vstack([dp.Fz, np.zeros((self.model.n_a, dp.E.shape[1]))])
        outputs = ["z_" + n for n in PERFORMANCE_OUTPUTS] + [f"a{e}" for e in self.model.actuators]
        inputs = list(dp.plant.input_labels[self.model.n_a:]) if dp.n_measured == dp.n_plant \
            else ["w_rear", "w_front"]
        return control.ss(A, dp.E, C, D, inputs=inputs, outputs=outputs, name="lqr_closed_loop")


class LQG(Controller):
    """LQR gain on a Kalman estimate from realistic sensors (output feedback).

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
        Noise standard deviation of each sensor (SI units).
    road : RoadDisturbance
        The road the estimator expects (class and speed).
    sample_time : float
        Sampling interval (s).
    """

    name = "lqg"
    #: The estimate carries the road states, so the regulator sees the road
    #: coming through the tyres; a higher effort weight than the LQR's keeps
    #: the forces moderate.
    DEFAULT_WEIGHTS = RideWeights(effort=0.7)

    def __init__(self, model: TruckModel, weights: RideWeights = DEFAULT_WEIGHTS,
                 sensors=DEFAULT_SENSORS, noise=None, road: RoadDisturbance = RoadDisturbance(),
                 sample_time: float = 0.01) -> None:
        sensors = tuple(sensors)
        if weights.wk_shaping and "seat_acc" not in sensors:
            raise ValueError("sensors must include 'seat_acc' when weights.wk_shaping is on")
        super().__init__(model, sensors, sample_time)
        self.weights = weights
        # the regulator acts on the estimated truck and road states
        self.state_feedback = LQR(model, weights, sample_time, road=road)
        self.estimator = DiscreteEstimator(model, sensors, {**DEFAULT_NOISE, **(noise or {})},
                                           road, sample_time)
        self._seat = sensors.index("seat_acc") if "seat_acc" in sensors else None
        self.reset()

    def reset(self) -> None:
        self.state_feedback.reset()
        self.estimator.reset()
        self._a = np.zeros(self.model.n_a)
        self._y = np.zeros(len(self.measurements))

    def update(self, t, y):
        sf = self.state_feedback
        y_sf = np.concatenate([self.estimator.x, [y[self._seat]] if self._seat is not None
                               else []])
        self._y = np.asarray(y, dtype=float)
        return sf.update(t, y_sf)

    def applied(self, forces):
        # the estimator predicts with the force the plant really got
        a = np.asarray(forces, dtype=float)
        self.estimator.advance(a, self._y, self._a)
        self._a = a
