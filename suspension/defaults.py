"""The toolkit's defaults, each in one place.

Closed loops, scorecards, scenario files and the command line all take
their defaults from here, so a Python run and a command-line run of the same
experiment score the same thing.
"""

from __future__ import annotations

#: Actuator force limit (N), the same for every controller.
FORCE_LIMIT = 30e3
#: Suspension travel allowed each way from the design height (m).
TRAVEL_LIMIT = 0.1
#: Seconds at the start of a run left out of the scores (lead-in transients).
SCORING_SKIP = 2.0
#: The scoring window never drops more than this share of a run.
SCORING_SKIP_MAX_FRACTION = 0.2
#: Controller sample time (s), for every design but the MPC.
SAMPLE_TIME = 0.01
#: The MPC's sample time (s), also its collocation interval.
MPC_SAMPLE_TIME = 0.02
#: Output interval of open-loop simulations (s).
OUTPUT_INTERVAL = 0.01
#: Output interval of closed-loop runs (s): 500 Hz for the ISO 2631 weighting.
CLOSED_LOOP_OUTPUT_INTERVAL = 0.002
#: Most output points a run may have: its time histories must fit in memory.
MAX_OUTPUT_POINTS = 5_000_000
#: The fastest a road may be driven (m/s, 216 km/h): a truck goes a third of that;
#: beyond it a road's content moves past the tyre's filtering into the integrator's
#: step (1e6 m/s ran 70 s per second of a passive run, to a flat-road answer).
MAX_SPEED = 60.0
#: Plant formulation of closed-loop runs.
CLOSED_LOOP_FORMULATION = "ggl"
#: A loop at the force limit in more than this share of its samples is held by the
#: saturation, not by its design: it is reported infeasible, never scored.
MAX_SATURATED_FRACTION = 0.05
#: A peak suspension travel beyond this many travel limits is no truck's: the loop diverged.
DIVERGED_TRAVEL_FACTOR = 3.0
#: A velocity estimate off by more than this RMS (m/s) is no estimate of the truck: the
#: loop diverged (a working estimator's error is of the order of 0.01–0.1 m/s).
DIVERGED_ESTIMATION_ERROR = 1.0
#: Tolerances of closed-loop runs.
CLOSED_LOOP_RTOL = 1e-5
CLOSED_LOOP_ATOL = 1e-7


def scoring_skip(duration: float, skip: float | None = None) -> float:
    """Seconds left out of the scores of a run of ``duration`` seconds.

    Without ``skip`` the toolkit's rule: :data:`SCORING_SKIP`, but never more
    than :data:`SCORING_SKIP_MAX_FRACTION` of the run, so short runs keep
    most of their samples.  A ``skip`` asked for is taken as it is, if it
    leaves something to score.
    """
    if skip is None:
        return min(SCORING_SKIP, SCORING_SKIP_MAX_FRACTION * float(duration))
    skip = float(skip)
    if not (0 <= skip < duration):
        raise ValueError(f"skip must be a number of seconds in [0, {duration:g}), got {skip!r}")
    return skip
