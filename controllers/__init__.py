"""Active suspension controllers for the truck.

Every controller implements :class:`~controllers.base.Controller` (reset,
sample time, measured signals in, actuator forces out, events and timing),
so the closed-loop runner in ``scenarios`` treats all alike.  Controllers
use the plant in ``suspension``; the runs in ``scenarios`` use them.
"""

from __future__ import annotations

from suspension import TruckModel, defaults
from suspension.roads import Road

from .base import Controller, ControllerEvent, Passive, Skyhook
from .cost import PERFORMANCE_OUTPUTS, RideWeights
from .design import ComfortFilter, DesignPlant, design_plant
from .estimation import DEFAULT_NOISE, DEFAULT_SENSORS
from .hinf import HINF_WEIGHTS, HInfinity, HInfShaping
from .lqg import LQG
from .lqr import LQR, LQRDesign, StateFeedback, lqr_design
from .mpc import MPC, MPC_WEIGHTS, MPCSettings
from .road_model import RoadDisturbance

CONTROLLERS = ("passive", "skyhook", "lqr", "lqg", "hinf", "mpc", "mpc-no-preview")
#: Sample times of the default designs (s): MPC at 50 Hz, the others at 100 Hz.
DEFAULT_SAMPLE_TIMES = {"mpc": defaults.MPC_SAMPLE_TIME, "mpc-no-preview": defaults.MPC_SAMPLE_TIME}


#: The ride-cost weights of each design by default (designs without weights are absent).
DEFAULT_WEIGHTS = {
    "lqr": RideWeights(),
    "lqg": LQG.DEFAULT_WEIGHTS,
    "hinf": HINF_WEIGHTS,
    "mpc": MPC_WEIGHTS,
    "mpc-no-preview": MPC_WEIGHTS,
}


def make_controller(
    name: str,
    model: TruckModel,
    sample_time: float | None = None,
    road: Road | None = None,
    force_limit: float | None = None,
    weights: RideWeights | None = None,
    disturbance: RoadDisturbance | None = None,
) -> Controller:
    """A controller by name, with the toolkit's default design for ``road``.

    ``road`` is the road the run drives on: the LQG and H-infinity designs
    take their road disturbance model from it (its ISO class and speed), the
    MPC previews it.  ``force_limit`` is the MPC's hard force bound (the
    runner saturates every controller at its own limit).  Without
    ``sample_time`` each design uses its default (MPC 0.02 s, others 0.01 s);
    without ``weights`` its default ride cost (:data:`DEFAULT_WEIGHTS`).
    ``disturbance`` overrides the road model of LQG and H-infinity
    (default :meth:`RoadDisturbance.for_road` of ``road``).
    """
    key = str(name).strip().lower()
    if key not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    if weights is not None and key not in DEFAULT_WEIGHTS:
        raise ValueError(f"controller {key!r} has no ride-cost weights to set")
    weights = DEFAULT_WEIGHTS.get(key) if weights is None else weights
    if sample_time is None:
        sample_time = DEFAULT_SAMPLE_TIMES.get(key, defaults.SAMPLE_TIME)
    if key in ("mpc", "mpc-no-preview"):
        limit = {} if force_limit is None else {"force_limit": force_limit}
        return MPC(
            model,
            road,
            MPCSettings(weights=weights, **limit),
            preview=key == "mpc",
            sample_time=sample_time,
        )
    if key == "passive":
        return Passive(model, sample_time)
    if key == "skyhook":
        return Skyhook(model, sample_time=sample_time)
    if key == "lqr":
        return LQR(model, weights, sample_time=sample_time)
    if disturbance is None:
        disturbance = RoadDisturbance.for_road(road)
    if key == "lqg":
        return LQG(model, weights, road=disturbance, sample_time=sample_time)
    return HInfinity(model, weights, road=disturbance, sample_time=sample_time)


__all__ = [
    "CONTROLLERS",
    "DEFAULT_NOISE",
    "DEFAULT_SENSORS",
    "DEFAULT_WEIGHTS",
    "HINF_WEIGHTS",
    "LQG",
    "LQR",
    "MPC",
    "MPC_WEIGHTS",
    "PERFORMANCE_OUTPUTS",
    "ComfortFilter",
    "Controller",
    "ControllerEvent",
    "DesignPlant",
    "HInfShaping",
    "HInfinity",
    "LQRDesign",
    "MPCSettings",
    "Passive",
    "RideWeights",
    "RoadDisturbance",
    "Skyhook",
    "StateFeedback",
    "design_plant",
    "lqr_design",
    "make_controller",
]
