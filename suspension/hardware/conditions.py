"""The conditions of a closed loop: what stands between a controller and the truck.

:class:`Conditions` is plain data — the sensors and their noise, the preview
sensor, the actuator and its latency, the plant's tyre law, the one sample
rate — the same for every controller of a comparison.  A design is made for
conditions (:func:`controllers.make_controller`) and run under the same
ones (:func:`scenarios.loop.run_closed_loop` refuses others).

:data:`REALISTIC` is the default of every entry point; :data:`IDEAL` (exact
state, the road itself, instant forces, two-way linear tyres, each design at
its own rate) is asked for by name.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation
from suspension.hardware.preview_sensor import PreviewSpec
from suspension.hardware.sensors import SensorSet
from suspension.truck.model import TYRE_CONTACTS
from suspension.validation import check_sample_time

#: Sample time of every controller in realistic mode (s): one rate for all, 50 Hz.
REALISTIC_SAMPLE_TIME = 0.02
#: Range of the default preview sensor ahead of the front wheel (m).
PREVIEW_RANGE = 15.0
#: The named conditions (:func:`conditions_for`).
MODES = ("realistic", "ideal")
#: The realistic hardware: every sensor of the catalogue, a 15 m preview sensor,
#: the default actuator (10 Hz, rate-limited) with 10 ms latency.
DEFAULT_SENSORS = SensorSet()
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
        The preview sensor; None: designs that preview read the road itself (ideal).
    actuation : Actuation
        Actuator dynamics and latency (``IDEAL_ACTUATION``: none).
    tyre_contact : str
        The plant's tyre law, ``"lift-off"`` or ``"linear"``.
    sample_time : float or None
        Every controller's sample time (s); None: each design's own.
    """

    sensors: SensorSet | None = DEFAULT_SENSORS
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
        )
        return "realistic" if all(realism) else "partly realistic" if any(realism) else "ideal"

    def check_latency_fits(self, sample_time: float, flag: str) -> None:
        """A ValueError naming ``flag`` when ``sample_time`` is within the latency.

        The estimators predict across the latency to the next sample, so a
        design must be told a latency shorter than a sample (the plant may
        have a longer one: :func:`controllers.make_controller`'s
        ``design_conditions``).
        """
        latency = self.actuation.latency
        if self.sensors is not None and latency > 0 and sample_time <= latency:
            raise ValueError(
                f"{flag} = {sample_time:g} s must be longer than the {latency:g} s latency "
                f"of the realistic loop; use {flag} = {2 * latency:g} or the ideal mode"
            )

    def replace(self, **changes) -> Conditions:
        """These conditions with ``changes`` (field names as keywords)."""
        return dataclasses.replace(self, **changes)


REALISTIC = Conditions()
IDEAL = Conditions(
    sensors=None, preview=None, actuation=IDEAL_ACTUATION, tyre_contact="linear", sample_time=None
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
