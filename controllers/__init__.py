"""Active suspension controllers for the truck.

Every controller implements :class:`~controllers.base.Controller` (reset,
sample time, measured signals in, actuator forces out), so the closed-loop
runner in ``scenarios`` treats all alike.  Controllers use the plant in
``suspension``; the runs in ``scenarios`` use them.
"""

from .base import Controller, Passive, Skyhook
from .estimation import DEFAULT_NOISE, DEFAULT_SENSORS, RoadDisturbance
from .hinf import HInfinity, HInfWeights
from .lqr import LQG, LQR, RideWeights

CONTROLLERS = ("passive", "skyhook", "lqr", "lqg", "hinf")


def make_controller(name: str, model, sample_time: float = 0.01) -> Controller:
    """A controller by name, with the toolkit's default design."""
    key = name.strip().lower()
    if key == "passive":
        return Passive(model, sample_time)
    if key == "skyhook":
        return Skyhook(model, sample_time=sample_time)
    if key == "lqr":
        return LQR(model, sample_time=sample_time)
    if key == "lqg":
        return LQG(model, LQG.DEFAULT_WEIGHTS, sample_time=sample_time)
    if key == "hinf":
        return HInfinity(model, sample_time=sample_time)
    raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")


__all__ = ["CONTROLLERS", "Controller", "DEFAULT_NOISE", "DEFAULT_SENSORS", "HInfWeights",
           "HInfinity", "LQG", "LQR", "Passive", "RideWeights", "RoadDisturbance", "Skyhook",
           "make_controller"]
