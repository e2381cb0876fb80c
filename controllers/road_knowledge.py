"""What a controller knows of the road: exact (ideal mode) or measured.

Controllers that use the road ahead ask a road knowledge for the road
inputs (u_rear, u_front, u̇_rear, u̇_front) at future times.
:class:`MeasuredRoad` builds them from preview-sensor readings alone; the
rear wheel's road is the front wheel's, one wheelbase back, so even a
sensor with no look-ahead (wheelbase preview) tells the rear axle what
comes.  :class:`ExactRoad` is the ideal-mode knowledge: the road itself.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from suspension.hardware.preview_sensor import PreviewReading
from suspension.roads import Road
from suspension.validation import check_number

#: Road kept behind the rear wheel (m) besides the smoothing window.
KEEP_BEHIND = 20.0


def _length(name: str, value, *, allow_zero: bool = False) -> float:
    """``value`` as a float if a finite length > 0 m (>= 0 with ``allow_zero``)."""
    return check_number(name, value, "m", low=0.0, open_low=not allow_zero)


class RoadKnowledge(ABC):
    """Road inputs at the wheels at given times, as far as the controller knows."""

    #: How far ahead of the front wheel the knowledge reaches (m); inf: everywhere.
    look_ahead: float = 0.0

    def observe(self, reading: PreviewReading) -> None:
        """Take in a preview reading (exact knowledge ignores it)."""

    def reset(self) -> None:
        """Forget the past run."""

    @abstractmethod
    def wheel_inputs(self, times: np.ndarray) -> np.ndarray:
        """Road inputs, shape (len(times), 4): u_rear, u_front, u̇_rear, u̇_front."""


class ExactRoad(RoadKnowledge):
    """The road itself: exact preview of everything (ideal mode only)."""

    look_ahead = np.inf

    def __init__(self, road: Road, wheelbase: float) -> None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a Road, got {type(road).__name__}")
        self.road, self.wheelbase = road, _length("wheelbase", wheelbase)

    def wheel_inputs(self, times):
        return np.asarray(self.road.wheel_inputs(np.atleast_1d(times), self.wheelbase))


class MeasuredRoad(RoadKnowledge):
    """The road as the preview sensor measured it, smoothed.

    Heights are kept by odometry position; a query takes a moving average
    over ``smoothing`` metres (the point noise would otherwise make the
    slopes, and with them the tyre damper forces, useless) and the slope
    across the same window.  Beyond what was measured the last height is
    held, flat; before the start the road is flat at zero.

    Parameters
    ----------
    wheelbase : float
        The truck's wheelbase (m): where the rear wheel is.
    look_ahead : float
        How far ahead of the front wheel (m) it uses the readings; points
        measured further ahead wait until they are within range (0:
        wheelbase preview only, whatever the sensor's range).
    smoothing : float
        Length of the moving average (m), > 0.
    """

    def __init__(self, wheelbase: float, look_ahead: float, smoothing: float = 0.5) -> None:
        self.wheelbase = _length("wheelbase", wheelbase)
        self.look_ahead = _length("look_ahead", look_ahead, allow_zero=True)
        self.smoothing = _length("smoothing", smoothing)
        # the moving average's sample points, relative to the query
        self._offsets = np.linspace(-smoothing / 2, smoothing / 2, 9)
        self._shifts = np.array([0.0, smoothing / 2, -smoothing / 2])  # centre, ahead, behind
        self.reset()

    def reset(self) -> None:
        self._x = np.zeros(1)  # odometry positions (m), the start flat at 0
        self._z = np.zeros(1)
        self._reach = self._front = 0.0  # the furthest position it may use; the front wheel
        self.speed: float | None = None

    def observe(self, reading: PreviewReading) -> None:
        if not isinstance(reading, PreviewReading):
            raise TypeError(f"reading must be a PreviewReading, got {type(reading).__name__}")
        self.speed = reading.speed
        self._front = reading.speed * max(reading.taken, 0.0)
        if reading.positions.size:
            self._x = np.r_[self._x, reading.positions]
            self._z = np.r_[self._z, reading.heights]
            # keep a wheelbase and a smoothing window behind the rear wheel, counted from
            # the front wheel: the sensor may see further ahead than this knowledge uses
            behind = 2 * self.wheelbase + self.smoothing + KEEP_BEHIND
            keep = self._x >= self._front - behind
            keep[-2:] = True
            self._x, self._z = self._x[keep], self._z[keep]
        self._reach = min(float(self._x[-1]), self._front + self.look_ahead)

    def _height(self, x: np.ndarray) -> np.ndarray:
        """Moving average over the smoothing window of the piecewise-linear profile (any
        shape of ``x``)."""
        xs = x[..., None] + self._offsets
        np.minimum(xs, self._reach, out=xs)
        z = np.interp(xs, self._x, self._z, left=0.0)
        z[xs < 0] = 0.0
        return z.mean(axis=-1)

    def wheel_inputs(self, times):
        if self.speed is None:
            raise RuntimeError("MeasuredRoad has had no preview reading yet")
        t = np.atleast_1d(np.asarray(times, dtype=float))
        front = self.speed * t
        x = np.stack([front - self.wheelbase, front])  # rear, front
        # heights at the wheels and half a window either side, in one evaluation
        z = self._height(x + self._shifts[:, None, None])
        slope = (z[1] - z[2]) / self.smoothing
        slope[x > self._reach] = 0.0  # beyond what was measured the road is held flat
        return np.concatenate([z[0], self.speed * slope]).T
