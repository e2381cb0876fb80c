"""The road as a random disturbance: what the linear designs assume of it."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from suspension.roads import ISO8608_CLASSES, ISO8608_N0, ISO8608Road, Road, iso8608_gd0

#: The class designs assume when the road they are given is not an ISO 8608 road.
DEFAULT_ROAD_CLASS = "C"


@dataclass(frozen=True)
class RoadDisturbance:
    """An ISO 8608 road seen as coloured noise at the wheels.

    The road velocity under each wheel is white with one-sided PSD
    (2π n0)² Gd(n0) v; the displacement is its integral, with a slow leak
    (corner ``leak_hz``) so that the design plant stays stabilisable.  The
    rear wheel's delay is ignored (the two wheels are taken as independent).
    """

    gd0: float = ISO8608_CLASSES[DEFAULT_ROAD_CLASS]  # Gd(n0) (m³)
    speed: float = 20.0  # m/s
    leak_hz: float = 0.05

    def __post_init__(self) -> None:
        for name in ("gd0", "speed", "leak_hz"):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")

    @classmethod
    def for_road(cls, road: Road | None, **options) -> RoadDisturbance:
        """The disturbance model of ``road``: its ISO class and speed.

        A road that is not an ISO 8608 road (a bump, the paper's road) is
        modelled as class :data:`DEFAULT_ROAD_CLASS` at its own speed; None
        as that class at the default speed.
        """
        if road is None:
            return cls(**options)
        gd0 = road.gd0 if isinstance(road, ISO8608Road) else iso8608_gd0(DEFAULT_ROAD_CLASS)
        return cls(gd0=gd0, speed=road.speed, **options)

    @property
    def velocity_psd(self) -> float:
        """One-sided PSD of the road velocity at a wheel ((m/s)²/Hz)."""
        return (2 * np.pi * ISO8608_N0) ** 2 * self.gd0 * self.speed

    @property
    def intensity(self) -> float:
        """Two-sided white-noise intensity of the road velocity ((m/s)²·s)."""
        return self.velocity_psd / 2

    def augment(self, A: np.ndarray, E: np.ndarray, C: np.ndarray, F: np.ndarray):
        """Turn the four road inputs of a linear model into two states and white noise.

        ``E`` and ``F`` are the state and output matrices of the road inputs
        (u_rear, u_front, u̇_rear, u̇_front).  With u̇ = w − leak·u the model
        becomes ẋ = A' x' + G w, y = C' x' + F_w w, x' = (x, u_rear, u_front).

        Returns
        -------
        A', G, C', F_w
        """
        n, leak = A.shape[0], 2 * np.pi * self.leak_hz
        Eu, Ev, Fu, Fv = E[:, :2], E[:, 2:], F[:, :2], F[:, 2:]
        A_aug = np.block([[A, Eu - leak * Ev], [np.zeros((2, n)), -leak * np.eye(2)]])
        return A_aug, np.vstack([Ev, np.eye(2)]), np.hstack([C, Fu - leak * Fv]), Fv
