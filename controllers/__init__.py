"""Active suspension controllers for the truck.

Every controller implements :class:`~controllers.base.Controller` (reset,
sample time, measured signals in, actuator forces out, events and timing),
so the closed-loop runner in ``scenarios`` treats all alike.  Controllers
use the plant in ``suspension``; the runs in ``scenarios`` use them.
"""

from __future__ import annotations

from .base import Controller, ControllerEvent, Passive, Skyhook
from .cost import PERFORMANCE_OUTPUTS, RideWeights
from .design import ComfortFilter, DesignPlant, design_plant
from .ekf import ExtendedKalmanFilter
from .estimation import DEFAULT_NOISE, DEFAULT_SENSORS
from .factory import (
    CONTROLLERS,
    DEFAULT_SAMPLE_TIMES,
    DEFAULT_WEIGHTS,
    EKF_SENSORS,
    ROAD_SENSORS,
    make_controller,
)
from .hinf import HINF_WEIGHTS, HInfinity, HInfShaping
from .lqg import LQG
from .lqr import LQR, LQRDesign, StateFeedback, lqr_design
from .mpc import MPC, MPC_WEIGHTS, MPCSettings
from .preview_lq import PREVIEW_SENSORS, LQPreview, preview_lq_design
from .road_knowledge import ExactRoad, MeasuredRoad, RoadKnowledge
from .road_model import RoadDisturbance

__all__ = [
    "CONTROLLERS",
    "DEFAULT_NOISE",
    "DEFAULT_SAMPLE_TIMES",
    "DEFAULT_SENSORS",
    "DEFAULT_WEIGHTS",
    "EKF_SENSORS",
    "HINF_WEIGHTS",
    "LQG",
    "LQR",
    "MPC",
    "MPC_WEIGHTS",
    "PERFORMANCE_OUTPUTS",
    "PREVIEW_SENSORS",
    "ROAD_SENSORS",
    "ComfortFilter",
    "Controller",
    "ControllerEvent",
    "DesignPlant",
    "ExactRoad",
    "ExtendedKalmanFilter",
    "HInfShaping",
    "HInfinity",
    "LQPreview",
    "LQRDesign",
    "MPCSettings",
    "MeasuredRoad",
    "Passive",
    "RideWeights",
    "RoadDisturbance",
    "RoadKnowledge",
    "Skyhook",
    "StateFeedback",
    "design_plant",
    "lqr_design",
    "make_controller",
    "preview_lq_design",
]
