"""A run plan: what a comparison runs once arguments have overridden a scenario.

The precedence rule — every argument given replaces the scenario's value —
and the checks that the result can run (known controllers, none twice, a
duration within the output-point limit, sample times that fit the output
interval and the run) live here, so Python and the command line apply the
same ones.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers import design_names, get_design
from controllers.design_sources import DesignSourceError, find_design
from scenarios.loop.runner import samples_per_period
from suspension.roads import Road
from suspension.validation import check_positive


class PlanError(ValueError):
    """A run plan that cannot be run; ``parameter`` names the setting at fault."""

    def __init__(self, parameter: str, message: str) -> None:
        super().__init__(message)
        self.parameter = parameter


def check_run_plan(
    controllers, duration: float, sample_time: float | None, force_limit: float, travel_limit: float
) -> tuple[str, ...]:
    """The controller names as a tuple if the plan can run; else a PlanError.

    Names must be designs (registered, an installed package's entry point, or
    ``module:attribute``: :func:`controllers.design_sources.find_design`), at least
    one and none twice; the duration within
    the output-point limit; every controller's sample time (``sample_time``
    or its design's default) a multiple of the output interval and shorter
    than the run; the limits finite and positive.
    """
    if isinstance(controllers, str):
        controllers = [controllers]
    if not controllers or any(not isinstance(n, str) for n in controllers):
        raise PlanError(
            "controllers",
            f"controllers must be some of {', '.join(design_names())}, got {list(controllers)}",
        )
    try:  # spelled as make_controller takes them: case and surrounding blanks do not matter
        names = [find_design(n).name for n in controllers]
    except DesignSourceError as exc:
        raise PlanError("controllers", str(exc)) from None
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise PlanError("controllers", f"controllers names {repeated} more than once")
    for key, value in (("force_limit", force_limit), ("travel_limit", travel_limit)):
        try:
            check_positive(key, value)
        except ValueError as exc:
            raise PlanError(key, str(exc)) from None
    for name in names:
        design = get_design(name)
        period = sample_time if sample_time is not None else design.sample_time
        try:
            samples_per_period(duration, period, who=name)
        except ValueError as exc:
            text = str(exc)
            # the duration's fault, unless the error is the rate's or a run too short for
            # a sample time that was given
            given_rate = sample_time is not None and "not longer than the sample" in text
            key = "duration" if text.startswith("t_end") and not given_rate else "sample_time"
            raise PlanError(key, text.replace("t_end", "duration")) from None
        try:
            design.check_rate(period)
        except ValueError as exc:
            raise PlanError("sample_time", str(exc)) from None
    return tuple(names)


def check_conditions(plan: RunPlan, conditions, equal_effort: float | None) -> None:
    """A PlanError when ``plan`` cannot run under ``conditions`` (and ``equal_effort``, N)."""
    if plan.sample_time is not None:
        try:
            conditions.check_latency_fits(plan.sample_time, "sample_time")
        except ValueError as exc:
            raise PlanError("sample_time", f"{exc} (--ideal)") from None
    if equal_effort is None:
        return
    weighted = [n for n in design_names() if get_design(n).has_effort_weight]
    if not any(n in weighted for n in plan.controllers):
        raise PlanError(
            "equal_effort",
            f"none of the controllers {', '.join(plan.controllers)} has an effort weight to "
            f"tune (choose from {', '.join(weighted)})",
        )
    if equal_effort >= plan.force_limit:
        raise PlanError(
            "equal_effort",
            f"{equal_effort / 1e3:g} kN must be below the force limit (--force-limit) of "
            f"{plan.force_limit / 1e3:g} kN: an RMS force cannot reach the clip",
        )


@dataclass(frozen=True)
class RunPlan:
    """A comparison to run: road, controllers and run settings, overrides applied."""

    label: str
    road: Road
    controllers: tuple[str, ...]
    duration: float
    sample_time: float | None
    force_limit: float
    travel_limit: float
    skip: float
    formulation: str | None  # None: the engine's own
    actuators: tuple[str, ...]

    @property
    def title(self) -> str:
        """One line naming the road and the duration."""
        return f"{self.label}: {self.road.describe()}, {self.duration:g} s"

    def run_options(self) -> dict:
        """Keyword arguments of :func:`~scenarios.experiments.compare.compare` but road,
        names and duration."""
        return {
            "sample_time": self.sample_time,
            "force_limit": self.force_limit,
            "travel_limit": self.travel_limit,
            "skip": self.skip,
            "formulation": self.formulation,
        }
