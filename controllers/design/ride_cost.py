"""The ride cost every design shares: which signals count, how they are
normalised, and the weights on them.

All designs weigh the same normalised performance signals
(:data:`PERFORMANCE_OUTPUTS`): the seat acceleration (through ISO 2631-1
W_k) and the cabin acceleration per 1 m/s², the dynamic tyre loads per static
load, the suspension deflections per ``travel_scale``, and the actuator
forces per ``force_scale``.  The quadratic designs (LQR, LQG, MPC) put the
weights on the squares of these signals; H-infinity uses them as gains on
the signals themselves.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from suspension import TruckModel, defaults

#: Performance signals of every design, in the order of :meth:`RideWeights.output_weights`.
PERFORMANCE_OUTPUTS = ("seat_acc", "cabin_acc", "tyre_force_rear", "tyre_force_front", "x13", "x23")


@dataclass(frozen=True)
class RideWeights:
    """Weights of the ride cost, on normalised signals.

    For the quadratic designs
    J = ∫ comfort·(W_k a_seat)² + cabin·a_cabin² + road_holding·Σ(ΔF_tyre/F_static)²
        + travel·Σ(x/travel_scale)² + effort·Σ(a/force_scale)² dt
    (accelerations per 1 m/s²), and the MPC adds rate·Σ(Δa per sample / rate limit)².

    Attributes
    ----------
    comfort, cabin, road_holding, travel, rate : float
        Non-negative weights.
    effort : float
        Weight on the actuator force, > 0 (it keeps the designs proper).
    travel_scale : float
        Suspension deflection that counts as 1 (m).
    force_scale : float
        Actuator force that counts as 1 (N).
    wk_shaping : bool
        Weight the seat acceleration through ISO 2631-1 W_k (the controller
        then runs the weighting filter on the measured seat acceleration).
    """

    comfort: float = 10.0
    cabin: float = 0.0
    road_holding: float = 1.0
    travel: float = 10.0
    effort: float = 0.1
    rate: float = 0.0
    travel_scale: float = defaults.TRAVEL_LIMIT  # the travel limit counts as 1
    force_scale: float = 1e4
    wk_shaping: bool = True

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "wk_shaping":
                if not isinstance(self.wk_shaping, bool):
                    raise ValueError(f"wk_shaping must be True or False, got {self.wk_shaping!r}")
                continue
            v = getattr(self, f.name)
            strict = f.name in ("effort", "travel_scale", "force_scale")
            ok = (
                isinstance(v, numbers.Real)
                and not isinstance(v, bool)
                and math.isfinite(v)
                and (v > 0 if strict else v >= 0)
            )
            if not ok:
                raise ValueError(
                    f"{f.name} must be a finite number {'>' if strict else '>='} 0, got {v!r}"
                )

    def replace(self, **changes) -> RideWeights:
        """A copy with some weights changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)

    def output_weights(self) -> np.ndarray:
        """Weight of each of :data:`PERFORMANCE_OUTPUTS`."""
        return np.array(
            [
                self.comfort,
                self.cabin,
                self.road_holding,
                self.road_holding,
                self.travel,
                self.travel,
            ]
        )


def performance_scales(model: TruckModel, weights: RideWeights) -> np.ndarray:
    """What counts as 1 for each of :data:`PERFORMANCE_OUTPUTS` (SI units).

    1 m/s² for the accelerations, the static tyre loads, ``travel_scale``.
    """
    rest = model.equilibrium.rest_forces
    return np.array(
        [1.0, 1.0, -rest["10"], -rest["20"], weights.travel_scale, weights.travel_scale]
    )
