"""The baselines that need no model of the truck: the passive truck and skyhook damping."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from controllers.interface import Controller
from suspension import TruckModel, defaults
from suspension.simulation.engine import LinearFeedback
from suspension.validation import check_positive


class Passive(Controller):
    """No actuator force: the passive truck."""

    name = "passive"

    def __init__(self, model: TruckModel, sample_time: float = defaults.SAMPLE_TIME) -> None:
        super().__init__(model, (), sample_time)

    def update(self, t, y):
        return np.zeros(self.model.n_a)

    def linear_form(self) -> LinearFeedback:
        return LinearFeedback.build((), self.model.n_a)


@dataclass(frozen=True)
class SkyhookGains:
    """Skyhook's gains, what a tuner varies for it (N s/m, >= 0).

    Attributes
    ----------
    rear, front : float
        Skyhook damping of the actuator at the rear (element 13) and at the
        front (23).
    """

    rear: float = 30e3
    front: float = 30e3

    def __post_init__(self) -> None:
        for name in ("rear", "front"):
            check_positive(name, getattr(self, name), "N s/m", allow_zero=True)

    def replace(self, **changes) -> SkyhookGains:
        """A copy with some gains changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)

    def for_actuators(self, actuators: Sequence[str]) -> tuple[float, ...]:
        """The gain of each actuator, by element (13: rear, 23: front)."""
        return tuple(self.rear if e == "13" else self.front for e in actuators)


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
    _VELOCITY: ClassVar[dict[str, str]] = {"13": "chassis_vel_rear", "23": "chassis_vel_front"}

    def __init__(
        self,
        model: TruckModel,
        c_sky: float | Sequence[float] = 30e3,
        sample_time: float = defaults.SAMPLE_TIME,
    ) -> None:
        if not model.actuators:  # as every model-based design says
            raise ValueError(
                "model has no actuators (actuators=()): skyhook has no force to command; "
                "build it with actuators, e.g. TruckModel(actuators=('13', '23')), or run "
                "'passive'"
            )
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

    def linear_form(self) -> LinearFeedback:
        return LinearFeedback.build(self.measurements, self.model.n_a, D=np.diag(self.c_sky))
