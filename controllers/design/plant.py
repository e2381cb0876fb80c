"""The design plant: the linearised truck prepared for synthesis, built once.

:func:`design_plant` stacks, in one place, what every linear design needs —
the linearisation at rest, the performance outputs scaled as
:mod:`controllers.design.ride_cost` says, optionally the road as a disturbance model
(:class:`~controllers.estimation.kalman.RoadDisturbance`), optionally the ISO 2631-1
W_k weight on the seat acceleration, and the sensor outputs — as
python-control's ``augw`` does for H-infinity.  LQR, LQG, H-infinity and the
MPC's terminal cost all start from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.design.ride_cost import PERFORMANCE_OUTPUTS, RideWeights, performance_scales
from controllers.design.road_model import RoadDisturbance
from suspension import ISO2631Weighting, TruckModel
from suspension.analysis.linearization import linearize
from suspension.lazy_modules import control


def comfort_weight() -> control.StateSpace:
    """ISO 2631-1 W_k without band limiting: the comfort weight of every design."""
    return ISO2631Weighting("k", band_limiting=False).state_space()


class ComfortFilter:
    """The comfort weight W_k run on the measured seat acceleration, discretised (ZOH).

    Controllers whose gain acts on the weight's states keep one of these;
    ``state`` is the filter state before the sample's measurement is taken
    in, and :meth:`advance` takes it in.
    """

    def __init__(self, sample_time: float) -> None:
        d = control.c2d(comfort_weight(), sample_time, method="zoh")
        self.A, self.B = np.asarray(d.A), np.asarray(d.B).ravel()
        self.n_states = self.A.shape[0]
        self.reset()

    def reset(self) -> None:
        self.state = np.zeros(self.n_states)

    def advance(self, seat_acc: float) -> None:
        """Take in the seat acceleration measured at this sample."""
        self.state = self.A @ self.state + self.B * seat_acc


@dataclass(frozen=True)
class DesignPlant:
    """The linearised truck augmented for design.

    ẋ = A x + B a + E d,  z = Cz x + Dz a + Fz d,  y = Cy x + Dy a + Fy d,

    with a the actuator forces (N), d the disturbances (the four road inputs,
    or the two white road velocities when the road is modelled), z the
    normalised performance outputs (:data:`~controllers.design.ride_cost.PERFORMANCE_OUTPUTS`,
    the seat acceleration W_k-weighted) and y the sensors (SI units).
    State order: truck (20), road (2, with a road model), actuator forces
    (n_a, with an actuator lag; then a is the command), W_k filter.
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    Fz: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray
    Fy: np.ndarray
    n_truck: int
    n_road: int
    n_filter: int
    sensors: tuple[str, ...]
    linear: control.StateSpace
    n_actuator: int = 0

    @property
    def n_measured(self) -> int:
        """Truck, road and actuator states: what a gain acts on besides the filter."""
        return self.n_truck + self.n_road + self.n_actuator

    @property
    def disturbances(self) -> list[str]:
        """Names of the disturbance inputs d."""
        return (
            ["w_rear", "w_front"]
            if self.n_road
            else list(self.linear.input_labels[self.B.shape[1] :])
        )


def design_plant(
    model: TruckModel,
    weights: RideWeights,
    road: RoadDisturbance | None = None,
    sensors: Sequence[str] = (),
    actuator_tau: float = 0.0,
) -> DesignPlant:
    """The linearised truck for design (see :class:`DesignPlant`).

    Parameters
    ----------
    model : TruckModel
        The plant; its actuators are the inputs a.
    weights : RideWeights
        Sets the output scaling and whether W_k is appended.
    road : RoadDisturbance, optional
        Model the road displacements as states driven by white road velocity,
        so that a gain or an estimator can act on the tyre deflection.
    sensors : sequence of str
        Signals measured, from :mod:`suspension.truck.signals`.
    actuator_tau : float
        Time constant (s) of a first-order actuator lag, >= 0: its forces
        become states and the input a is their command (0: ideal actuator).
    """
    if not (np.isfinite(actuator_tau) and actuator_tau >= 0):
        raise ValueError(f"actuator_tau must be a finite number >= 0 s, got {actuator_tau!r}")
    if model.n_a == 0:
        raise ValueError(
            "model has no actuators (actuators=()): there is no force to design; build it "
            "with actuators, e.g. TruckModel(actuators=('13', '23')), or run 'passive'"
        )
    sensors = tuple(sensors)
    names = list(dict.fromkeys(PERFORMANCE_OUTPUTS + sensors))
    lin = linearize(model, outputs=names, road_inputs=True)
    n_a, nz = model.n_a, len(PERFORMANCE_OUTPUTS)
    rows = [names.index(n) for n in PERFORMANCE_OUTPUTS + sensors]
    scale = np.r_[performance_scales(model, weights), np.ones(len(sensors))][:, None]
    A, B, C, D = (np.asarray(M) for M in (lin.A, lin.B, lin.C, lin.D))
    Ba, E = B[:, :n_a], B[:, n_a:]
    C, Da, F = C[rows] / scale, D[rows, :n_a] / scale, D[rows, n_a:] / scale
    n_truck, n_road = A.shape[0], 0
    if road is not None:
        A, E, C, F = road.augment(A, E, C, F)
        Ba = np.vstack([Ba, np.zeros((2, n_a))])
        n_road = 2
    n_actuator = 0
    if actuator_tau > 0:
        A, Ba, E, C, Da = _append_actuator_lag(A, Ba, E, C, Da, actuator_tau, weights.force_scale)
        n_actuator = n_a
    n_filter = 0
    if weights.wk_shaping:
        A, Ba, E, C, Da, F, n_filter = _append_comfort_weight(A, Ba, E, C, Da, F)
    return DesignPlant(
        A,
        Ba,
        E,
        C[:nz],
        Da[:nz],
        F[:nz],
        C[nz:],
        Da[nz:],
        F[nz:],
        n_truck,
        n_road,
        n_filter,
        sensors,
        lin,
        n_actuator,
    )


def _append_actuator_lag(A, B, E, C, D, tau: float, scale: float):
    """Forces f with ḟ = (a − f)/τ as states: the truck feels f, the input a commands it.

    The states are f / ``scale`` (N), so that the Riccati equations stay well scaled.
    """
    n, n_a = A.shape[0], B.shape[1]
    A = np.block([[A, B * scale], [np.zeros((n_a, n)), -np.eye(n_a) / tau]])
    B = np.vstack([np.zeros((n, n_a)), np.eye(n_a) / (tau * scale)])
    E = np.vstack([E, np.zeros((n_a, E.shape[1]))])
    C = np.hstack([C, D * scale])
    return A, B, E, C, np.zeros_like(D)


def _append_comfort_weight(A, B, E, C, D, F):
    """W_k on output row 0 (the seat acceleration): its states after the others."""
    W = comfort_weight()
    Aw, Bw, Cw, Dw = (np.asarray(M) for M in (W.A, W.B, W.C, W.D))
    n, nw = A.shape[0], Aw.shape[0]
    A = np.block([[A, np.zeros((n, nw))], [Bw @ C[:1], Aw]])
    B = np.vstack([B, Bw @ D[:1]])
    E = np.vstack([E, Bw @ F[:1]])
    C = np.vstack([np.hstack([Dw @ C[:1], Cw]), np.hstack([C[1:], np.zeros((C.shape[0] - 1, nw))])])
    D = np.vstack([Dw @ D[:1], D[1:]])
    F = np.vstack([Dw @ F[:1], F[1:]])
    return A, B, E, C, D, F, nw
