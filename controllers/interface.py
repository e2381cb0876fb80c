"""The interface every controller implements: sample time, measurements in, forces out."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.road_knowledge import RoadKnowledge
from suspension import TruckModel
from suspension.hardware.conditions import Conditions
from suspension.hardware.preview_sensor import PreviewReading
from suspension.simulation.engine import LinearFeedback
from suspension.validation import check_sample_time


@dataclass(frozen=True)
class ControllerEvent:
    """A sample at which a controller did not apply its own fresh decision."""

    t: float  # sample time (s)
    action: str  # what it did instead, e.g. "shifted plan", "LQR fallback"
    reason: str  # why


class Controller(ABC):
    """A sampled controller of the truck's actuator forces.

    Every ``sample_time`` seconds the closed-loop runner hands it the
    measured signals named in ``measurements`` (see
    :mod:`suspension.truck.signals`), holds the forces it returns, one per actuator
    of ``model``, until the next sample, and tells it what was applied.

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
    events : list of ControllerEvent
        Samples of the present run where it fell back, and why.
    solve_times : list of float
        Wall time (s) of each optimisation, for controllers that solve one.
    road_knowledge : RoadKnowledge or None
        What it knows of the road ahead, if it uses it; the runner feeds it
        the preview sensor's readings through :meth:`observe_road`.
    estimator_name : str or None
        The state estimator it runs on its measurements, if any.
    conditions : Conditions or None
        The conditions it was designed for (set by
        :func:`~controllers.registry.make_controller`); the runner refuses to
        run it under others.  None: made by hand, runs under any conditions
        whose sensors give what it reads.
    """

    name: str = "controller"
    road_knowledge: RoadKnowledge | None = None
    estimator_name: str | None = None
    conditions: Conditions | None = None
    #: What its design was told (make_controller sets it; None: not made by it).
    design_conditions: Conditions | None = None
    #: The trucks its design declares it is made for (None: any).
    design_range: object | None = None

    def __init__(self, model: TruckModel, measurements: Sequence[str], sample_time: float) -> None:
        if not isinstance(model, TruckModel):
            raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
        self.model = model
        self.measurements = tuple(measurements)
        self.sample_time = check_sample_time(sample_time)
        self.events: list[ControllerEvent] = []
        self.solve_times: list[float] = []

    def designed_as(self, name: str, conditions: Conditions | None) -> Controller:
        """Record the design name it was made under and its conditions; returns itself."""
        self.name = str(name)
        self.conditions = conditions
        return self

    def reset(self) -> None:
        """Forget the past run: events, timings, road knowledge and internal state."""
        self.events = []
        self.solve_times = []
        if self.road_knowledge is not None:
            self.road_knowledge.reset()
        self.reset_state()

    def reset_state(self) -> None:
        """Forget any internal state (filters, estimates, warm starts)."""

    @abstractmethod
    def update(self, t: float, y: np.ndarray) -> np.ndarray:
        """Actuator forces (N) for measurements ``y`` taken at time ``t``."""

    def applied(self, forces: np.ndarray) -> None:
        """The forces actually applied after ``update`` (saturated); observers use them."""

    def observe_road(self, reading: PreviewReading) -> None:
        """Take in a preview-sensor reading, before :meth:`update` at the same sample."""
        if self.road_knowledge is not None:
            self.road_knowledge.observe(reading)

    def estimate(self) -> dict[str, float] | None:
        """Its present estimate of key states by signal name (p3, v3, …), or None.

        The runner compares it with the plant's exact values to report the
        estimation error.
        """
        return None

    def linear_form(self) -> LinearFeedback | None:
        """The controller as a discrete linear system, if it is one (else None).

        Engines that know the form run the whole closed loop in compiled code
        (:class:`~suspension.simulation.fixed_step.FixedStepEngine`); the result is the same as
        sampling :meth:`update` (a test holds the two together).
        """
        return None

    def timing(self) -> dict[str, float]:
        """Median, 95th and 99th percentile and maximum of ``solve_times`` (s); empty if none."""
        t = np.asarray(self.solve_times)
        if t.size == 0:
            return {}
        return {
            "median": float(np.median(t)),
            "p95": float(np.percentile(t, 95)),
            "p99": float(np.percentile(t, 99)),
            "max": float(t.max()),
        }

    def record(self, t: float, action: str, reason: str) -> None:
        """Note a sample at which the controller fell back."""
        self.events.append(ControllerEvent(float(t), action, reason))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, sample_time={self.sample_time:g}, "
            f"measurements={len(self.measurements)})"
        )
