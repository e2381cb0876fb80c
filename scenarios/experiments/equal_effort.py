"""Controllers compared at equal effort: each tuned to the same actuator RMS force.

A controller that uses more force buys comfort with it; comparing a_w
at equal effort takes that away.  :func:`tune_effort` scales one
controller's effort weight (the ``effort`` of its
:class:`~controllers.RideWeights`) until its closed loop's actuator RMS
force is the target, with SciPy's Brent root finder on the logarithm of
the scale; every evaluation is a closed loop on the nonlinear truck.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass

from scipy.optimize import brentq

from controllers import RideWeights, design_names, get_design
from scenarios.loop import REALISTIC, Conditions, design_and_run
from scenarios.loop.runner import ClosedLoopResult
from suspension import TruckModel, defaults
from suspension.hardware.conditions import check_conditions
from suspension.metrics import ImplausibleResultWarning
from suspension.roads import Road
from suspension.validation import check_positive, check_seed

#: The search brackets the scale by factors of this from 1, at most MAX_BRACKET times.
BRACKET_FACTOR = 4.0
MAX_BRACKET = 3
#: Relative tolerance on the actuator RMS force.
FORCE_RTOL = 0.02


@dataclass
class EffortTuning:
    """The outcome of :func:`tune_effort` for one controller."""

    controller: str
    scale: float  # factor on the default effort weight
    weights: RideWeights
    run: ClosedLoopResult
    reached: bool  # whether the target RMS was met within FORCE_RTOL
    evaluations: int


def tune_effort(
    name: str,
    target_rms: float,
    road: Road,
    t_end: float,
    *,
    model: TruckModel | None = None,
    conditions: Conditions = REALISTIC,
    seed: int = 0,
    sample_time: float | None = None,
    **run_options,
) -> EffortTuning:
    """Scale ``name``'s effort weight until its actuator RMS force is ``target_rms`` (N).

    Raises ValueError for a controller without ride-cost weights, a
    target that is not a finite force > 0 below the force limit, or a seed
    that is not an integer >= 0; TypeError for a ``road`` or ``conditions``
    of the wrong type.  All of them before the first closed loop.
    """
    name = _check_inputs(name, target_rms, road, conditions, seed, run_options)
    model = TruckModel() if model is None else model
    base = get_design(name).default_weights(conditions)
    runs: dict[float, ClosedLoopResult] = {}

    def miss(log_scale: float) -> float:
        scale = math.exp(log_scale)
        weights = base.replace(effort=base.effort * scale)
        with warnings.catch_warnings():  # the chosen run lists its own (.implausible)
            warnings.simplefilter("ignore", ImplausibleResultWarning)
            runs[scale] = design_and_run(
                name,
                model,
                road,
                t_end,
                conditions,
                seed=seed,
                weights=weights,
                sample_time=sample_time,
                **run_options,
            )
        # a loop that uses no force at all (a flat road) is as far below as can be
        rms = max(runs[scale].scorecard.actuator_rms, 1e-12 * target_rms)
        return math.log(rms / target_rms)

    # too much force (miss > 0) wants a larger effort weight, and the other way round
    a, f_a = 0.0, miss(0.0)
    step = math.log(BRACKET_FACTOR) * (1 if f_a > 0 else -1)
    b, f_b = a, f_a
    for _ in range(MAX_BRACKET):
        if f_a * f_b <= 0 and b != a:
            break
        a, f_a = b, f_b
        b = a + step
        f_b = miss(b)
    if f_a * f_b > 0:  # out of reach: keep the end closest to the target
        best = a if abs(f_a) < abs(f_b) else b
    else:
        best = brentq(miss, min(a, b), max(a, b), xtol=FORCE_RTOL / 4, rtol=1e-6)
    scale = math.exp(best)
    if scale not in runs:
        miss(best)  # brentq's answer is a point it evaluated; this is for safety
    run = runs[scale]
    reached = abs(run.scorecard.actuator_rms / target_rms - 1) <= FORCE_RTOL
    return EffortTuning(
        name, scale, base.replace(effort=base.effort * scale), run, reached, len(runs)
    )


def _check_inputs(name, target_rms, road, conditions, seed, run_options) -> str:
    """The controller's key; the errors of :func:`tune_effort`'s arguments."""
    key = str(name).strip().lower()
    weighted = [n for n in design_names() if get_design(n).has_effort_weight]
    if key not in weighted:
        raise ValueError(
            f"controller {name!r} has no effort weight to tune; choose from {', '.join(weighted)}"
        )
    check_positive("target_rms", target_rms, "N")
    limit = run_options.get("force_limit")
    limit = defaults.FORCE_LIMIT if limit is None else limit
    if isinstance(limit, numbers.Real) and target_rms >= limit:
        raise ValueError(
            f"target_rms = {target_rms:g} N can never be reached: every force is clipped "
            f"at force_limit = {limit:g} N, so the RMS force stays below it"
        )
    if not isinstance(road, Road):
        raise TypeError(f"road must be a Road, got {type(road).__name__}")
    check_conditions(conditions)
    check_seed(seed)
    return key
