"""Single road events: a cosine bump and a pothole."""

from __future__ import annotations

import math

import casadi as ca

from suspension.roads.base import Road
from suspension.validation import check_positive, is_number


class CosineBump(Road):
    """A single smooth bump z = h/2 (1 − cos(2π (x − x0)/L)) on x0 ≤ x ≤ x0 + L.

    Parameters
    ----------
    height : float
        Bump height h (m); a negative height gives a dip.
    length : float
        Bump length L along the road (m).
    start : float
        Distance x0 at which the bump begins (m).
    speed : float
        Forward speed (m/s).
    """

    def __init__(
        self, height: float = 0.05, length: float = 2.0, start: float = 10.0, speed: float = 20.0
    ) -> None:
        super().__init__(speed)
        if not (is_number(height) and height != 0):
            raise ValueError(f"height must be a finite, non-zero number of metres, got {height!r}")
        self.bump_height = float(height)
        self.length = check_positive("length", length, "m")
        self.start = check_positive("start", start, "m", allow_zero=True)

    def feature_length(self) -> float:
        return self.length

    def profile(self, x):
        s = (x - self.start) / self.length
        inside = ca.logic_and(s >= 0, s <= 1)
        return ca.if_else(inside, 0.5 * self.bump_height * (1 - ca.cos(2 * math.pi * s)), 0)

    def describe(self) -> str:
        return (
            f"cosine bump {self.bump_height * 1000:g} mm high, {self.length:g} m long, "
            f"at {self.start:g} m, driven at {self.speed:g} m/s"
        )


class Pothole(Road):
    """A pothole: a flat-bottomed dip with half-cosine edges.

    Parameters
    ----------
    depth : float
        Depth (m), > 0.
    length : float
        Total length along the road, edges included (m).
    edge : float
        Length of each sloping edge (m), at most length/2.
    start : float
        Distance at which the pothole begins (m).
    speed : float
        Forward speed (m/s).
    """

    def __init__(
        self,
        depth: float = 0.04,
        length: float = 0.8,
        edge: float = 0.15,
        start: float = 10.0,
        speed: float = 20.0,
    ) -> None:
        super().__init__(speed)
        self.depth = check_positive("depth", depth, "m")
        self.length = check_positive("length", length, "m")
        self.edge = check_positive("edge", edge, "m")
        if 2 * self.edge > self.length:
            raise ValueError(f"edge must be at most length/2 = {self.length / 2:g} m, got {edge!r}")
        self.start = check_positive("start", start, "m", allow_zero=True)

    def feature_length(self) -> float:
        return self.edge

    def profile(self, x):
        s = x - self.start
        L, e = self.length, self.edge
        ramp_in = 0.5 * (1 - ca.cos(math.pi * s / e))
        ramp_out = 0.5 * (1 - ca.cos(math.pi * (L - s) / e))
        shape = ca.if_else(s < e, ramp_in, ca.if_else(s > L - e, ramp_out, 1))
        return ca.if_else(ca.logic_and(s >= 0, s <= L), -self.depth * shape, 0)

    def describe(self) -> str:
        return (
            f"pothole {self.depth * 1000:g} mm deep, {self.length:g} m long, "
            f"at {self.start:g} m, driven at {self.speed:g} m/s"
        )
