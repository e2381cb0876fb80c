"""Realistic or ideal: what stands between a controller and the truck.

:class:`Conditions` bundles everything that makes a closed loop honest —
sensors with noise, a preview sensor instead of the road itself, latency,
actuator dynamics, tyres that lift off — and builds the plant, the
controllers and the runs under them, the same for every controller.
:data:`REALISTIC` is the default everywhere a closed loop runs;
:data:`IDEAL` reproduces the toolkit's ideal numbers (exact state, exact
road, instant forces, two-way tyres).  :func:`decomposition_steps` adds one
realism at a time, to show where a controller's advantage goes.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass

from controllers import Controller, make_controller
from controllers.base import check_sample_time
from suspension import TruckModel
from suspension.actuator import IDEAL_ACTUATION, Actuation
from suspension.model import TYRE_CONTACTS
from suspension.preview import PreviewSpec
from suspension.roads import Road
from suspension.sensors import SensorSet

from .closed_loop import ClosedLoopResult, run_closed_loop

#: Sample time of every controller in realistic mode (s): one rate for all, 50 Hz.
REALISTIC_SAMPLE_TIME = 0.02
#: Range of the default preview sensor ahead of the front wheel (m).
PREVIEW_RANGE = 15.0
MODES = ("realistic", "ideal")
#: The plant of each design model under another tyre law: {model: {tyre_contact: plant}}.
_PLANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: The realistic defaults: every sensor of the catalogue, a 15 m preview sensor,
#: the default actuator (10 Hz, rate-limited) with 10 ms latency.
DEFAULT_SENSOR_SET = SensorSet()
DEFAULT_PREVIEW = PreviewSpec(look_ahead=PREVIEW_RANGE)
DEFAULT_ACTUATION = Actuation()


@dataclass(frozen=True)
class Conditions:
    """The conditions of a closed loop, the same for every controller.

    Attributes
    ----------
    sensors : SensorSet or None
        What controllers measure (noisy); None: the exact state (ideal).
    preview : PreviewSpec or None
        The preview sensor; None: the MPC reads the road itself (ideal).
    actuation : Actuation
        Actuator dynamics and latency.
    tyre_contact : str
        The plant's tyre law, ``"lift-off"`` or ``"linear"``.
    sample_time : float or None
        Every controller's sample time; None: each design's default.
    """

    sensors: SensorSet | None = DEFAULT_SENSOR_SET
    preview: PreviewSpec | None = DEFAULT_PREVIEW
    actuation: Actuation = DEFAULT_ACTUATION
    tyre_contact: str = "lift-off"
    sample_time: float | None = REALISTIC_SAMPLE_TIME

    def __post_init__(self) -> None:
        kinds = (("sensors", SensorSet), ("preview", PreviewSpec))
        for name, kind in kinds:
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise TypeError(
                    f"{name} must be a {kind.__name__} or None, got {type(value).__name__}"
                )
        if not isinstance(self.actuation, Actuation):
            raise TypeError(
                f"actuation must be an Actuation (IDEAL_ACTUATION for none), "
                f"got {type(self.actuation).__name__}"
            )
        if self.tyre_contact not in TYRE_CONTACTS:
            raise ValueError(
                f"tyre_contact must be one of {TYRE_CONTACTS}, got {self.tyre_contact!r}"
            )
        if self.sample_time is not None:
            check_sample_time(self.sample_time)
            self.check_latency_fits(self.sample_time, "sample_time")

    def check_latency_fits(self, sample_time: float, flag: str) -> None:
        """A ValueError naming ``flag`` when ``sample_time`` is within the latency.

        The estimators predict across the latency to the next sample, so it
        must be shorter than a sample.
        """
        latency = self.actuation.latency
        if self.sensors is not None and latency > 0 and sample_time <= latency:
            raise ValueError(
                f"{flag} = {sample_time:g} s must be longer than the {latency:g} s latency "
                f"of the realistic loop; use {flag} = {2 * latency:g} or the ideal mode"
            )

    def replace(self, **changes) -> Conditions:
        return dataclasses.replace(self, **changes)

    def plant(self, model: TruckModel) -> TruckModel:
        """``model`` with this tyre law (the same model if it has it already).

        Built once per model and law, so the engines' compiled functions,
        kept per plant, are built once too.
        """
        if model.tyre_contact == self.tyre_contact:
            return model
        plants = _PLANTS.setdefault(model, {})
        if self.tyre_contact not in plants:
            plants[self.tyre_contact] = TruckModel(
                model.parameters, model.actuators, model.f11_arm, self.tyre_contact
            )
        return plants[self.tyre_contact]

    def controller(
        self, name: str, model: TruckModel, road: Road, sample_time: float | None = None, **kw
    ) -> Controller:
        """Controller ``name`` designed for ``road`` under these conditions."""
        if sample_time is not None:
            self.check_latency_fits(sample_time, "sample_time")
        preview_m = None if self.preview is None else self.preview.look_ahead
        return make_controller(
            name,
            model,
            sample_time if sample_time is not None else self.sample_time,
            road=road,
            sensors=self.sensors,
            preview_m=preview_m,
            actuation=None if self.actuation.ideal else self.actuation,
            **kw,
        )

    def run(
        self,
        model: TruckModel,
        road: Road,
        controller: Controller,
        t_end: float,
        seed: int = 0,
        **options,
    ) -> ClosedLoopResult:
        """:func:`run_closed_loop` under these conditions (noise seeded by ``seed``)."""
        result = run_closed_loop(
            self.plant(model),
            road,
            controller,
            t_end,
            actuation=self.actuation,
            sensors=self.sensors,
            preview=self.preview,
            seed=seed,
            **options,
        )
        return result


REALISTIC = Conditions()
IDEAL = Conditions(
    sensors=None, preview=None, actuation=IDEAL_ACTUATION, tyre_contact="linear", sample_time=None
)


def conditions_for(mode: str) -> Conditions:
    """:data:`REALISTIC` or :data:`IDEAL` by name."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return REALISTIC if mode == "realistic" else IDEAL


def decomposition_steps(realistic: Conditions = REALISTIC) -> list[tuple[str, Conditions]]:
    """From ideal to ``realistic``, one realism added at each step.

    Every step runs every controller at ``realistic``'s one sample time, so
    the steps show what the realism costs, not the sample rate.
    """
    same_rate = IDEAL.replace(sample_time=realistic.sample_time)
    sensed = same_rate.replace(sensors=realistic.sensors)
    previewed = sensed.replace(preview=realistic.preview)
    delayed = previewed.replace(
        actuation=dataclasses.replace(IDEAL_ACTUATION, latency=realistic.actuation.latency)
    )
    actuated = delayed.replace(actuation=realistic.actuation)
    return [
        ("ideal", same_rate),
        ("+ sensors and estimator", sensed),
        ("+ preview sensor", previewed),
        ("+ latency", delayed),
        ("+ actuator dynamics", actuated),
        ("+ tyre lift-off", actuated.replace(tyre_contact=realistic.tyre_contact)),
    ]
