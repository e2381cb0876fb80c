"""The interface every controller implements, and the baseline controllers."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Sequence

import numpy as np

from suspension import TruckModel


def check_sample_time(sample_time: float) -> float:
    if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time)
            and sample_time > 0):
        raise ValueError(f"sample_time must be a finite number > 0 s, got {sample_time!r}")
    return float(sample_time)


class Controller(ABC):
    """A sampled controller of the truck's actuator forces.

    Every ``sample_time`` seconds the closed-loop runner hands it the
    measured signals named in ``measurements`` (see
    :mod:`suspension.signals`) and holds the forces it returns, one per
    actuator of ``model``, until the next sample.

    Attributes
    ----------
    name : str
        Short label for tables and plots.
    model : TruckModel
        The plant it was designed for (its actuators).
    measurements : tuple of str
        Signal names it reads.
    sample_time : float
        Sampling interval (s).
    """

    name: str = "controller"

    def __init__(self, model: TruckModel, measurements: Sequence[str],
                 sample_time: float) -> None:
        if not isinstance(model, TruckModel):
            raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
        self.model = model
        self.measurements = tuple(measurements)
        self.sample_time = check_sample_time(sample_time)

    def reset(self) -> None:
        """Forget any internal state (called at the start of every run)."""

    @abstractmethod
    def update(self, t: float, y: np.ndarray) -> np.ndarray:
        """Actuator forces (N) for measurements ``y`` taken at time ``t``."""

    def applied(self, forces: np.ndarray) -> None:
        """The forces actually applied after ``update`` (saturated); observers use them."""

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, sample_time={self.sample_time:g}, "
                f"measurements={len(self.measurements)})")


class Passive(Controller):
    """No actuator force: the passive truck."""

    name = "passive"

    def __init__(self, model: TruckModel, sample_time: float = 0.01) -> None:
        super().__init__(model, (), sample_time)

    def update(self, t, y):
        return np.zeros(self.model.n_a)


class Skyhook(Controller):
    """Skyhook damping: each actuator pushes against the absolute velocity of
    the chassis above it, a = c_sky · v_chassis (a positive force pulls the
    chassis down towards the axle).

    Parameters
    ----------
    model : TruckModel
        Its actuators must be the pneumatic springs 13 and/or 23.
    c_sky : float or sequence of float
        Skyhook damping (N s/m), one value for all actuators or one each.
    sample_time : float
        Sampling interval (s).
    """

    name = "skyhook"
    _VELOCITY = {"13": "chassis_vel_rear", "23": "chassis_vel_front"}

    def __init__(self, model: TruckModel, c_sky: float | Sequence[float] = 30e3,
                 sample_time: float = 0.01) -> None:
        bad = [e for e in model.actuators if e not in self._VELOCITY]
        if bad:
            raise ValueError(f"skyhook needs actuators on elements 13/23 only, got {bad}")
        super().__init__(model, [self._VELOCITY[e] for e in model.actuators], sample_time)
        c = np.broadcast_to(np.asarray(c_sky, dtype=float), (model.n_a,)).copy()
        if not np.all(np.isfinite(c) & (c >= 0)):
            raise ValueError(f"c_sky must be finite and >= 0 N s/m, got {c_sky!r}")
        self.c_sky = c

    def update(self, t, y):
        return self.c_sky * np.asarray(y)
