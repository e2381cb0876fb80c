"""What the designs assume of the loop where a design team would not know the truth.

A design is made before the truck drives: its team assumes a latency, an
actuator bandwidth, a road class and a speed.  :class:`DesignAssumptions`
holds those assumptions where they differ from the loop's truth (None:
the truth — what a team that measured its hardware and knows its route
would assume).  :class:`~suspension.hardware.Conditions` carries one, and
:meth:`~suspension.hardware.Conditions.told` is what every design is told.
"""

from __future__ import annotations

from dataclasses import dataclass

from suspension.roads import ISO8608_CLASSES
from suspension.validation import check_positive


@dataclass(frozen=True)
class DesignAssumptions:
    """The loop as the designs assume it, where that is not the truth.

    Attributes
    ----------
    latency : float or None
        The latency (s) the designs account for, >= 0 (None: the loop's).
    actuator_bandwidth : float or None
        The actuator bandwidth (Hz) the designs assume, > 0 (None: the loop's);
        the rate limit stays the loop's.
    road_class : str or None
        The ISO 8608 class ("A".."H") the road-model designs (LQG, H∞) assume
        (None: the run road's class; a road that is no ISO road counts as C).
    speed : float or None
        The speed (m/s) the road model assumes, > 0 (None: the run's).
    """

    latency: float | None = None
    actuator_bandwidth: float | None = None
    road_class: str | None = None
    speed: float | None = None

    def __post_init__(self) -> None:
        check_positive("latency", self.latency, "s", allow_zero=True, allow_none=True)
        check_positive("actuator_bandwidth", self.actuator_bandwidth, "Hz", allow_none=True)
        check_positive("speed", self.speed, "m/s", allow_none=True)
        if self.road_class is not None:
            if (
                not isinstance(self.road_class, str)
                or self.road_class.upper() not in ISO8608_CLASSES
            ):
                raise ValueError(
                    f"road_class must be None or an ISO 8608 class, one of "
                    f"{', '.join(ISO8608_CLASSES)}, got {self.road_class!r}"
                )
            object.__setattr__(self, "road_class", self.road_class.upper())


#: Designs told the loop's truth.
TRUTH = DesignAssumptions()
