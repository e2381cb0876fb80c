"""Active suspension controllers for the truck, and the registry of designs.

Where they sit in the loop::

    road ──► truck (suspension) ──► sensors ──► estimator ─┐
      │                 ▲                                   ▼
      └─► preview ──────┼──────────────────────────► Controller.update(t, y)
          sensor        └──── actuator ◄── latency ◄── forces

Every controller implements :class:`Controller` (sample time, measured
signals in, actuator forces out, events and timing), so the closed-loop
runner in :mod:`scenarios.loop` treats all alike.  :data:`DESIGNS` holds
every design by name (:func:`register_design` adds yours);
:func:`make_controller` designs one under
:class:`~suspension.hardware.Conditions`, realistic by default.  The
families: :class:`Passive` and :class:`Skyhook`, :class:`LQR`, :class:`LQG`,
:class:`HInfinity`, :class:`LQPreview`, :class:`MPC`; the synthesis helpers
are in :mod:`controllers.design`, the estimators in
:mod:`controllers.estimation`.
"""

from __future__ import annotations

# the toolkit's designs register themselves in the registry; installed packages' designs
# are found by name through their entry points
import controllers.builtin_designs
import controllers.design_sources  # noqa: F401
from controllers.baselines import Passive, Skyhook
from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.ekf import ExtendedKalmanFilter
from controllers.hinf import HInfinity
from controllers.interface import Controller, ControllerEvent
from controllers.lq_preview import LQPreview
from controllers.lqg import LQG
from controllers.lqr import LQR
from controllers.mpc import MPC, MPCSettings
from controllers.registry import (
    DESIGNS,
    ROAD_KNOWLEDGE,
    Design,
    DesignFailed,
    DesignRequest,
    design_names,
    get_design,
    make_controller,
    register_design,
    unregister_design,
)
from controllers.road_knowledge import ExactRoad, MeasuredRoad, RoadKnowledge

__all__ = [
    "DESIGNS",
    "LQG",
    "LQR",
    "MPC",
    "ROAD_KNOWLEDGE",
    "Controller",
    "ControllerEvent",
    "Design",
    "DesignFailed",
    "DesignRequest",
    "ExactRoad",
    "ExtendedKalmanFilter",
    "HInfinity",
    "LQPreview",
    "MPCSettings",
    "MeasuredRoad",
    "Passive",
    "RideWeights",
    "RoadDisturbance",
    "RoadKnowledge",
    "Skyhook",
    "design_names",
    "get_design",
    "make_controller",
    "register_design",
    "unregister_design",
]
