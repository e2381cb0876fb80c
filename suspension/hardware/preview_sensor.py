"""The preview sensor: the only way a controller learns the road ahead.

A look-ahead sensor (a laser or camera on the cab) reports road heights up
to ``look_ahead`` metres in front of the front wheel, with height noise,
a latency and positions from the truck's own odometry, whose speed is off
by ``speed_error``.  With ``look_ahead = 0`` it is the wheelbase preview
every truck has without extra hardware: the road under the front wheel,
estimated from the front axle's own measurements, which the rear wheel
meets one wheelbase later.

The sensor reads the plant's road; what it hands out is a
:class:`PreviewReading` — measured positions and heights — never the road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from suspension.roads import Road
from suspension.validation import check_positive, check_seed, is_number


@dataclass(frozen=True)
class PreviewSpec:
    """What the preview sensor is.

    Attributes
    ----------
    look_ahead : float
        Range ahead of the front wheel (m), >= 0; 0 is wheelbase preview only.
    height_noise : float
        Standard deviation of each height point (m), >= 0.
    latency : float
        Age of a reading when it reaches the controller (s), >= 0.
    speed_error : float
        Relative error of the odometry speed, |e| < 0.5 (0.01: 1 % fast).
    resolution : float
        Spacing of the height points along the road (m), > 0.
    """

    look_ahead: float = 10.0
    height_noise: float = 1e-3
    latency: float = 0.0
    speed_error: float = 0.0
    resolution: float = 0.1

    def __post_init__(self) -> None:
        check_positive("look_ahead", self.look_ahead, "m", allow_zero=True)
        check_positive("height_noise", self.height_noise, "m", allow_zero=True)
        check_positive("latency", self.latency, "s", allow_zero=True)
        if not (is_number(self.speed_error) and abs(self.speed_error) < 0.5):
            raise ValueError(
                "speed_error must be a finite number with |speed_error| < 0.5 (relative "
                f"odometry speed error, 0.01: 1 % fast), got {self.speed_error!r}"
            )
        check_positive("resolution", self.resolution, "m")


@dataclass(frozen=True)
class PreviewReading:
    """Road heights measured since the last reading, in the odometry frame.

    ``positions`` (m) are distances travelled by the front wheel as the
    odometry counts them (true distance × (1 + speed error)); ``speed`` is
    the odometry's speed (m/s); ``taken`` the time the heights were measured.
    """

    taken: float
    positions: np.ndarray
    heights: np.ndarray
    speed: float


class PreviewSensor:
    """A preview sensor on one truck over one road, with its own seeded noise.

    Parameters
    ----------
    road : Road
        The road the plant drives on (read here, never handed out).
    spec : PreviewSpec
        Range, noise, latency, odometry error, resolution.
    seed : int
        Seed of the height noise, >= 0.
    """

    def __init__(self, road: Road, spec: PreviewSpec = PreviewSpec(), seed: int = 0) -> None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a Road, got {type(road).__name__}")
        if not isinstance(spec, PreviewSpec):
            raise TypeError(f"spec must be a PreviewSpec, got {type(spec).__name__}")
        check_seed(seed)
        self._road, self.spec, self.seed = road, spec, int(seed)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng([self.seed, 0x9E71])
        self._covered = 0.0  # true distance up to which heights have been reported

    @property
    def look_ahead(self) -> float:
        return self.spec.look_ahead

    def read(self, t: float) -> PreviewReading:
        """The reading that reaches the controller at time ``t`` (s)."""
        if not is_number(t):
            raise ValueError(f"t must be a finite number of seconds, got {t!r}")
        spec, v = self.spec, self._road.speed
        taken = float(t) - spec.latency
        reach = v * taken + spec.look_ahead  # true distance the sensor sees to
        n = int(math.floor((reach - self._covered) / spec.resolution + 1e-9))
        if taken < 0 or n < 1:
            return PreviewReading(taken, np.zeros(0), np.zeros(0), v * (1 + spec.speed_error))
        x = self._covered + spec.resolution * np.arange(1, n + 1)
        self._covered = float(x[-1])
        z, _ = self._road.height(x)
        z = z + spec.height_noise * self._rng.standard_normal(x.size)
        scale = 1 + spec.speed_error
        return PreviewReading(taken, x * scale, z, v * scale)
