"""Whether a run is a performance figure: one that diverged or is held by the saturation is not."""

from __future__ import annotations

import numpy as np

from suspension import defaults
from suspension.metrics import RideScorecard


def infeasibility(
    card: RideScorecard, saturated_fraction: float, estimation_error: dict | None = None
) -> str | None:
    """Why a run's scores are no performance figure, or None when they are one.

    A loop that diverged (a score not finite, a travel beyond
    :data:`~suspension.defaults.DIVERGED_TRAVEL_FACTOR` travel limits (or default strokes,
    :data:`~suspension.defaults.TRAVEL_LIMIT`, where the limit is tighter), or an
    estimator whose velocity estimate is off by more than
    :data:`~suspension.defaults.DIVERGED_ESTIMATION_ERROR` RMS: its forces act on
    a truck that is not there) or that
    is held only by the saturation (at the force limit in more than
    :data:`~suspension.defaults.MAX_SATURATED_FRACTION` of its samples) is
    infeasible: its a_w says nothing of the design.
    """
    travel = max(card.travel_peak_rear, card.travel_peak_front)
    if not all(np.isfinite(v) for v in (card.a_w, travel, card.actuator_rms)):
        return "diverged: a score is not finite"
    # against the truck's own stroke where the run asks for less: a run over a tighter
    # limit than the truck's breaks that limit, it has not diverged
    stroke = max(card.travel_limit, defaults.TRAVEL_LIMIT)
    if travel > defaults.DIVERGED_TRAVEL_FACTOR * stroke:
        what = "limit" if stroke == card.travel_limit else "stroke"
        return (
            f"diverged: {1e3 * travel:.0f} mm of travel, beyond "
            f"{defaults.DIVERGED_TRAVEL_FACTOR:g} x the {1e3 * stroke:.0f} mm {what}"
        )
    errors = estimation_error or {}
    # a NaN error is the worst of all (max() would pass it over)
    worst = next(((k, v) for k, v in errors.items() if not np.isfinite(v)), None) or max(
        errors.items(), key=lambda kv: kv[1], default=None
    )
    if worst is not None and not worst[1] <= defaults.DIVERGED_ESTIMATION_ERROR:
        return (
            f"diverged: the estimate of {worst[0]} is off by {worst[1]:.3g} m/s RMS, beyond "
            f"{defaults.DIVERGED_ESTIMATION_ERROR:g} m/s"
        )
    if saturated_fraction > defaults.MAX_SATURATED_FRACTION:
        return (
            f"held by the saturation: at the force limit in {100 * saturated_fraction:.1f} % "
            f"of the samples (more than {100 * defaults.MAX_SATURATED_FRACTION:g} %)"
        )
    return None
