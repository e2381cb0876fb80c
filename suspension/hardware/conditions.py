"""The conditions of a closed loop: what stands between a controller and the truck.

:class:`Conditions` is plain data — the sensors and their noise, the preview
sensor, the actuator and its latency, the plant's tyre law, the one sample
rate — the same for every controller of a comparison.  A design is made for
conditions (:func:`controllers.make_controller`) and run under the same
ones (:func:`scenarios.loop.run_closed_loop` refuses others).

Conditions also keep apart what the plant is from what its designs are
told: ``plant`` is how the truck on the road differs from the truck the
designs are made for (parameter errors, another payload), ``assumed`` what
the designs assume of the loop where that is not its truth (latency,
actuator bandwidth, road class and speed).  :meth:`Conditions.told` is
what a design is told; no design reads ``plant``.

:data:`REALISTIC` is the default of every entry point; :data:`IDEAL` (exact
state, the road itself, instant forces, two-way linear tyres, no end stops,
each design at its own rate) is asked for by name.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation, Actuator
from suspension.hardware.design_assumptions import TRUTH, DesignAssumptions
from suspension.hardware.preview_sensor import BODY_MOUNTED_PREVIEW, PreviewSpec
from suspension.hardware.sensors import SensorSet
from suspension.truck.end_stops import EndStops
from suspension.truck.model import TYRE_CONTACTS
from suspension.truck.variation import NO_VARIATION, PlantVariation
from suspension.validation import check_sample_time

#: Sample time of every controller in realistic mode (s): one rate for all, 50 Hz.
REALISTIC_SAMPLE_TIME = 0.02
#: Range of the default preview sensor ahead of the front wheel (m).
PREVIEW_RANGE = 15.0
#: The named conditions (:func:`conditions_for`).
MODES = ("realistic", "ideal")
#: The realistic hardware: every sensor of the catalogue, a 15 m body-mounted preview sensor,
#: the default actuator (10 Hz, rate-limited) with 10 ms latency; the plant has end stops.
DEFAULT_SENSORS = SensorSet()
#: The preview sensor rides on the chassis: its readings are compensated for the body's
#: motion by its own IMU, drift 2 mm and lose 1 % of their points (suspension.hardware.
#: preview_sensor.BODY_MOUNTED_PREVIEW).  ABSOLUTE_PREVIEW is the idealised sensor of
#: earlier versions, which reads absolute road heights.
DEFAULT_PREVIEW = BODY_MOUNTED_PREVIEW
ABSOLUTE_PREVIEW = PreviewSpec(look_ahead=PREVIEW_RANGE)
DEFAULT_ACTUATION = Actuation()
#: The road class the realistic designs are made for, whatever road the truck then drives:
#: a design team designs once for its typical road (the speed it knows from the odometry).
DESIGN_ROAD_CLASS = "C"
DEFAULT_ASSUMED = DesignAssumptions(road_class=DESIGN_ROAD_CLASS)
#: The realistic plant's end stops (their defaults and sources: suspension.truck.end_stops).
DEFAULT_END_STOPS = EndStops()


@dataclass(frozen=True)
class Conditions:
    """The conditions of a closed loop, the same for every controller.

    Attributes
    ----------
    sensors : SensorSet or None
        What controllers measure (noisy); None: the exact state (ideal).
    preview : PreviewSpec or None
        The preview sensor; None: designs that preview read the road itself (ideal).
    actuation : Actuation
        Actuator dynamics and latency (``IDEAL_ACTUATION``: none).
    tyre_contact : str
        The plant's tyre law, ``"lift-off"`` or ``"linear"``.
    sample_time : float or None
        Every controller's sample time (s); None: each design's own.
    plant : PlantVariation
        How the plant differs from the truck the designs are made for
        (:data:`~suspension.truck.variation.NO_VARIATION`: not at all).
    assumed : DesignAssumptions
        What the designs assume of the loop where it is not the truth:
        realistic, the road class :data:`DESIGN_ROAD_CLASS` whatever the road
        (:data:`~suspension.hardware.design_assumptions.TRUTH`: nothing, the
        ideal loop's).
    end_stops : EndStops or None
        The plant's bump and rebound stops at the travel limit
        (:class:`~suspension.truck.end_stops.EndStops`, realistic); None: the
        paper's truck without (ideal).  No design models them: they are not
        engaged about the equilibrium the designs linearise at.
    """

    sensors: SensorSet | None = DEFAULT_SENSORS
    preview: PreviewSpec | None = DEFAULT_PREVIEW
    actuation: Actuation = DEFAULT_ACTUATION
    tyre_contact: str = "lift-off"
    sample_time: float | None = REALISTIC_SAMPLE_TIME
    plant: PlantVariation = NO_VARIATION
    assumed: DesignAssumptions = DEFAULT_ASSUMED
    end_stops: EndStops | None = DEFAULT_END_STOPS

    def __post_init__(self) -> None:
        kinds = (
            ("sensors", SensorSet),
            ("preview", PreviewSpec),
            ("plant", PlantVariation),
            ("assumed", DesignAssumptions),
            ("end_stops", EndStops),
        )
        for name, kind in kinds:
            value = getattr(self, name)
            optional = name in ("sensors", "preview", "end_stops")
            if not isinstance(value, kind) and not (optional and value is None):
                raise TypeError(
                    f"{name} must be a {kind.__name__}{' or None' if optional else ''}, "
                    f"got {type(value).__name__}"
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
            # a latency of a sample or more is a plant the loop can run; a design
            # that cannot model it says so (check_latency_fits, at design time)
            check_sample_time(self.sample_time)

    @property
    def mode(self) -> str:
        """``"realistic"``, ``"ideal"`` or ``"partly realistic"``: how much realism applies."""
        realism = (
            not self.actuation.ideal,
            self.sensors is not None,
            self.preview is not None,
            self.tyre_contact == "lift-off",
            self.end_stops is not None,
        )
        return "realistic" if all(realism) else "partly realistic" if any(realism) else "ideal"

    def check_latency_fits(self, sample_time: float, flag: str) -> None:
        """A ValueError naming ``flag`` when ``sample_time`` is within the latency.

        The estimators predict across the latency to the next sample, so a
        design must be told a latency shorter than a sample (the plant may
        have a longer one: :func:`controllers.make_controller`'s
        ``design_conditions``).
        """
        # the latency the designs are told of: the assumed one where the conditions set it
        latency = self.actuation.latency if self.assumed.latency is None else self.assumed.latency
        if self.sensors is not None and latency > 0 and sample_time <= latency:
            raise ValueError(
                f"{flag} = {sample_time:g} s must be longer than the {latency:g} s latency "
                f"the designs are told of in the realistic loop: a latency below "
                f"{sample_time:g} s (--latency, or --design-latency for what the designs "
                f"assume), a longer {flag} such as {2 * latency:g} s, or the ideal mode"
            )

    def told(self) -> Conditions:
        """What a design is told of these conditions: the loop as it assumes it.

        The latency and actuator bandwidth are the assumed ones where
        ``assumed`` sets them; the plant's variation is not told (the
        result's ``plant`` is :data:`NO_VARIATION`); the road assumptions
        are left in ``assumed``, for the road model
        (:meth:`controllers.RoadDisturbance.for_road`).
        """
        a = self.assumed
        actuation = self.actuation
        if not actuation.ideal and (a.latency is not None or a.actuator_bandwidth is not None):
            actuator = actuation.actuator
            if a.actuator_bandwidth is not None:
                actuator = Actuator(a.actuator_bandwidth, actuator.rate_limit)
            latency = actuation.latency if a.latency is None else a.latency
            actuation = dataclasses.replace(actuation, actuator=actuator, latency=latency)
        road_only = DesignAssumptions(road_class=a.road_class, speed=a.speed)
        return dataclasses.replace(self, actuation=actuation, plant=NO_VARIATION, assumed=road_only)

    def replace(self, **changes) -> Conditions:
        """These conditions with ``changes`` (field names as keywords)."""
        return dataclasses.replace(self, **changes)


REALISTIC = Conditions()
IDEAL = Conditions(
    sensors=None,
    preview=None,
    actuation=IDEAL_ACTUATION,
    tyre_contact="linear",
    sample_time=None,
    end_stops=None,
    assumed=TRUTH,
)


def check_conditions(conditions) -> Conditions:
    """``conditions`` if it is a :class:`Conditions`, else a TypeError naming the parameter."""
    if not isinstance(conditions, Conditions):
        raise TypeError(
            "conditions must be a Conditions (REALISTIC, IDEAL or your own), "
            f"got {type(conditions).__name__}"
        )
    return conditions


def conditions_for(mode: str | Conditions) -> Conditions:
    """:data:`REALISTIC` or :data:`IDEAL` by name (Conditions are returned as given)."""
    if isinstance(mode, Conditions):
        return mode
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return REALISTIC if mode == "realistic" else IDEAL
