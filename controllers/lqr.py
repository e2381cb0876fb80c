"""LQR state feedback, designed on the linearised truck with the ride cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.design.plant import ComfortFilter, DesignPlant, design_plant
from controllers.design.ride_cost import PERFORMANCE_OUTPUTS, RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.interface import Controller
from suspension import TruckModel, defaults
from suspension.analysis.linearization import state_names
from suspension.lazy_modules import control
from suspension.simulation.engine import LinearFeedback

#: Signals an LQR with a road model reads for the road states: the road under each wheel.
ROAD_STATE_SIGNALS = ("u_rear", "u_front")


@dataclass(frozen=True)
class LQRDesign:
    """An LQR design: the plant it is for, the gain, the Riccati solution.

    a = −K x on the design plant's states (truck, road, W_k filter); the
    cost-to-go of the continuous ride cost from state x is xᵀ S x.
    """

    plant: DesignPlant
    weights: RideWeights
    K: np.ndarray
    S: np.ndarray
    poles: np.ndarray


def lqr_design(
    model: TruckModel,
    weights: RideWeights,
    road: RoadDisturbance | None = None,
    actuator_tau: float = 0.0,
) -> LQRDesign:
    """The LQR of the ride cost on the design plant (python-control ``lqr``);
    with ``actuator_tau`` (s) the plant includes the actuator lag.

    Raises
    ------
    RuntimeError
        If the Riccati solver fails or the design does not stabilise the linear plant.
    """
    dp = design_plant(model, weights, road, actuator_tau=actuator_tau)
    W = np.diag(weights.output_weights())
    Q = dp.Cz.T @ W @ dp.Cz
    R = dp.Dz.T @ W @ dp.Dz + weights.effort * np.eye(model.n_a) / weights.force_scale**2
    N = dp.Cz.T @ W @ dp.Dz
    Q, R = (Q + Q.T) / 2, (R + R.T) / 2  # symmetric to rounding, as care() insists
    try:
        K, S, E = (np.asarray(M) for M in control.lqr(dp.A, dp.B, Q, R, N))
    except (Warning, ArithmeticError, np.linalg.LinAlgError) as exc:
        # SLICOT reports an inaccurate Riccati solution as a SlycotResultWarning raised
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise RuntimeError(f"LQR design failed for weights {weights}: {why}") from None
    if np.any(np.real(E) >= 0):
        raise RuntimeError(f"LQR design is not stabilising: poles {E}")
    return LQRDesign(dp, weights, K, S, E)


class StateFeedback:
    """a = −K [x; x_w]: an LQR gain with the W_k filter state it needs.

    ``x`` are the truck (and road) states, measured or estimated; the W_k
    state x_w is the gain's own, advanced by :meth:`take_in` with each
    measured seat acceleration.
    """

    def __init__(self, design: LQRDesign, sample_time: float) -> None:
        self.design = design
        self.comfort_filter = ComfortFilter(sample_time) if design.weights.wk_shaping else None
        self.reset()

    def reset(self) -> None:
        if self.comfort_filter is not None:
            self.comfort_filter.reset()

    @property
    def filter_state(self) -> np.ndarray:
        """The W_k filter state (empty without W_k shaping)."""
        return self.comfort_filter.state if self.comfort_filter is not None else np.zeros(0)

    def forces(self, x: np.ndarray) -> np.ndarray:
        """The forces for truck (and road) states ``x`` and the present filter state."""
        return -self.design.K @ np.concatenate([x, self.filter_state])

    def take_in(self, seat_acc: float) -> None:
        """Advance the W_k filter with the seat acceleration measured at this sample."""
        if self.comfort_filter is not None:
            self.comfort_filter.advance(seat_acc)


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
    road : RoadDisturbance, optional
        Design with the road displacements as states: the gain then also acts
        on the road height under each wheel, which this controller measures
        (``u_rear``, ``u_front``).
    """

    name = "lqr"

    def __init__(
        self,
        model: TruckModel,
        weights: RideWeights = RideWeights(),
        sample_time: float = defaults.SAMPLE_TIME,
        road: RoadDisturbance | None = None,
    ) -> None:
        self.weights = weights
        self.lqr = lqr_design(model, weights, road)
        self.design = self.lqr.plant
        self.K, self.poles = self.lqr.K, self.lqr.poles
        meas = (
            state_names(model)
            + (list(ROAD_STATE_SIGNALS) if road is not None else [])
            + (["seat_acc"] if weights.wk_shaping else [])
        )
        super().__init__(model, meas, sample_time)
        self.state_feedback = StateFeedback(self.lqr, self.sample_time)
        self.reset()

    def reset_state(self) -> None:
        self.state_feedback.reset()

    def update(self, t, y):
        n = self.design.n_measured
        a = self.state_feedback.forces(y[:n])
        if self.weights.wk_shaping:
            self.state_feedback.take_in(y[n])
        return a

    def linear_form(self) -> LinearFeedback:
        sf, n = self.state_feedback, self.design.n_measured
        K = self.lqr.K
        ny = len(self.measurements)
        D = np.zeros((self.model.n_a, ny))
        D[:, :n] = -K[:, :n]
        if sf.comfort_filter is None:
            return LinearFeedback.build(self.measurements, self.model.n_a, D=D)
        f = sf.comfort_filter
        B = np.zeros((f.n_states, ny))
        B[:, n] = f.B
        return LinearFeedback.build(self.measurements, self.model.n_a, A=f.A, B=B, C=-K[:, n:], D=D)

    def closed_loop(self) -> control.StateSpace:
        """Linear closed loop from the disturbances to performance outputs and forces."""
        dp = self.design
        A = dp.A - dp.B @ self.K
        C = np.vstack([dp.Cz - dp.Dz @ self.K, -self.K])
        D = np.vstack([dp.Fz, np.zeros((self.model.n_a, dp.E.shape[1]))])
        outputs = ["z_" + n for n in PERFORMANCE_OUTPUTS] + [f"a{e}" for e in self.model.actuators]
        return control.ss(
            A, dp.E, C, D, inputs=dp.disturbances, outputs=outputs, name="lqr_closed_loop"
        )
