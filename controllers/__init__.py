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
from .mpc import MPC, MPCSettings

CONTROLLERS = ("passive", "skyhook", "lqr", "lqg", "hinf", "mpc", "mpc-no-preview")
#: Sample times of the default designs (s): MPC at 50 Hz, the others at 100 Hz.
DEFAULT_SAMPLE_TIMES = {"mpc": 0.02, "mpc-no-preview": 0.02}


def make_controller(name: str, model, sample_time: float | None = None,
                    road=None, force_limit: float | None = None) -> Controller:
    """A controller by name, with the toolkit's default design.

    ``road`` is the road the MPC previews and ``force_limit`` its hard force
    bound (both ignored by the others); without ``sample_time`` each design
    uses its default (MPC 0.02 s, others 0.01 s).
    """
    key = name.strip().lower()
    if sample_time is None:
        sample_time = DEFAULT_SAMPLE_TIMES.get(key, 0.01)
    if key in ("mpc", "mpc-no-preview"):
        settings = MPCSettings() if force_limit is None else MPCSettings(force_limit=force_limit)
        return MPC(model, road, settings, preview=key == "mpc", sample_time=sample_time)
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
           "HInfinity", "LQG", "LQR", "MPC", "MPCSettings", "Passive", "RideWeights",
           "RoadDisturbance", "Skyhook", "make_controller"]
