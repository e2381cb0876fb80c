"""Whether a run is a performance figure: one that diverged or is held by the saturation is not."""

from __future__ import annotations

import numpy as np

from suspension import defaults
from suspension.metrics import RideScorecard


def infeasibility(card: RideScorecard, saturated_fraction: float) -> str | None:
    """Why a run's scores are no performance figure, or None when they are one.

    A loop that diverged (a score not finite, or a travel beyond
    :data:`~suspension.defaults.DIVERGED_TRAVEL_FACTOR` travel limits) or that
    is held only by the saturation (at the force limit in more than
    :data:`~suspension.defaults.MAX_SATURATED_FRACTION` of its samples) is
    infeasible: its a_w says nothing of the design.
    """
    travel = max(card.travel_peak_rear, card.travel_peak_front)
    if not all(np.isfinite(v) for v in (card.a_w, travel, card.actuator_rms)):
        return "diverged: a score is not finite"
    if travel > defaults.DIVERGED_TRAVEL_FACTOR * card.travel_limit:
        return (
            f"diverged: {1e3 * travel:.0f} mm of travel, beyond "
            f"{defaults.DIVERGED_TRAVEL_FACTOR:g} x the {1e3 * card.travel_limit:.0f} mm limit"
        )
    if saturated_fraction > defaults.MAX_SATURATED_FRACTION:
        return (
            f"held by the saturation: at the force limit in {100 * saturated_fraction:.1f} % "
            f"of the samples (more than {100 * defaults.MAX_SATURATED_FRACTION:g} %)"
        )
    return None
