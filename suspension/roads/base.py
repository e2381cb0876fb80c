"""What a road is: a height profile in space, driven at a constant speed.

A road is a height profile z(x) over the distance x travelled (z = 0 before
the start, x < 0) and the speed v it is driven at.  Where the wheels are is
the truck's business: the front wheel sees u_front(t) = z(v t) and the rear
wheel, one wheelbase L behind, u_rear(t) = z(v (t − L/v)).  The wheelbase is
therefore an argument of every method that places the wheels, taken from
the truck (:attr:`suspension.TruckModel.wheelbase`), never stored here.

Each profile is written once as a CasADi expression: the plant's integrator
uses it symbolically, plots and tables evaluate the same expression
numerically, and u̇ = v z'(x) comes from its exact derivative.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import casadi as ca
import numpy as np

from suspension import defaults
from suspension.validation import InvalidValue, check_positive


class Road(ABC):
    """A road profile z(x) driven at ``speed``: the complete road interface.

    Subclasses provide :meth:`profile`; they may refine :meth:`breakpoints`,
    :meth:`feature_length` and :meth:`describe`.  The simulator and the
    controllers use nothing else.

    Parameters
    ----------
    speed : float
        Forward speed v in (0, :data:`~suspension.defaults.MAX_SPEED`] (m/s).
    """

    def __init__(self, speed: float) -> None:
        self.speed = check_positive("speed", speed, "m/s")
        if self.speed > defaults.MAX_SPEED:
            raise InvalidValue("speed", f"a speed in (0, {defaults.MAX_SPEED:g}] m/s", speed)
        self._fn: ca.Function | None = None
        self._maps: dict[int, ca.Function] = {}

    # -- what a profile provides ---------------------------------------------
    @abstractmethod
    def profile(self, x: ca.SX) -> ca.SX:
        """Height z (m) at distance x ≥ 0 (m), as a CasADi expression."""

    def breakpoints(self) -> tuple[float, ...]:
        """Distances (m) where the slope of the profile jumps.

        There u̇ and with it the damper forces and accelerations jump, and the
        simulator restarts its integrator, as a BDF code must at a
        discontinuity.
        """
        return ()

    def feature_length(self) -> float:
        """Shortest length (m) over which the profile changes appreciably (inf: none)."""
        return math.inf

    def describe(self) -> str:
        """One line saying what this road is."""
        return f"{type(self).__name__} at {self.speed:g} m/s"

    # -- derived ---------------------------------------------------------------
    def delay(self, wheelbase: float) -> float:
        """Time τ = wheelbase / speed by which the rear wheel follows the front (s)."""
        return check_positive("wheelbase", wheelbase, "m") / self.speed

    def kink_times(self, wheelbase: float) -> list[float]:
        """Times (s) at which either wheel passes a breakpoint of the profile."""
        tau = self.delay(wheelbase)
        return sorted({x / self.speed + lag for x in self.breakpoints() for lag in (0.0, tau)})

    def max_step(self) -> float | None:
        """A quarter of the time a wheel takes to cross the shortest feature (s).

        The simulator keeps its steps below it so that no bump is stepped
        over; None when the profile has no features.
        """
        feature = self.feature_length()
        return feature / self.speed / 4 if math.isfinite(feature) else None

    @property
    def _height_function(self) -> ca.Function:
        if self._fn is None:
            x = ca.SX.sym("x")
            z = ca.if_else(x >= 0, self.profile(x), 0)
            self._fn = ca.Function("road_height", [x], [z, ca.jacobian(z, x)], ["x"], ["z", "dzdx"])
        return self._fn

    def height(self, x: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Height z (m) and slope dz/dx at distances ``x`` (m)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if not np.isfinite(x).all():
            raise ValueError(f"x must be finite distances (m), got {x[~np.isfinite(x)][:3]}")
        if x.size not in self._maps:
            self._maps[x.size] = self._height_function.map(x.size)
        z, dz = self._maps[x.size](x.reshape(1, -1))
        return np.array(z).ravel(), np.array(dz).ravel()

    def wheel_inputs(self, t, wheelbase: float):
        """Road inputs ``(u_rear, u_front, u_rear_dot, u_front_dot)`` at time ``t``.

        With a CasADi symbol ``t`` this returns the 4×1 expression the plant's
        integrator uses; with numbers, an array of shape (N, 4).  ``wheelbase``
        is the truck's (m).
        """
        v, tau = self.speed, self.delay(wheelbase)
        if isinstance(t, (ca.SX, ca.MX)):
            z_r, dz_r = self._height_function(v * (t - tau))
            z_f, dz_f = self._height_function(v * t)
            return ca.vertcat(z_r, z_f, v * dz_r, v * dz_f)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.isfinite(t).all():  # NaN read as x < 0: a flat road, without a word
            raise ValueError(f"t must be finite times (s), got {t[~np.isfinite(t)][:3]}")
        z_r, dz_r = self.height(v * (t - tau))
        z_f, dz_f = self.height(v * t)
        return np.column_stack([z_r, z_f, v * dz_r, v * dz_f])

    def __repr__(self) -> str:
        return self.describe()


class FlatRoad(Road):
    """A perfectly flat road: the truck stays at rest."""

    def __init__(self, speed: float = 20.0) -> None:
        super().__init__(speed)

    def profile(self, x):
        return 0 * x

    def describe(self) -> str:
        return f"flat road at {self.speed:g} m/s"
