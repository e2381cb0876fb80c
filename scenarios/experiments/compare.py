"""Compare controllers on one road: the runs, their scorecard table and records."""

from __future__ import annotations

from collections.abc import Sequence

from tqdm.auto import tqdm

from controllers import get_design
from controllers.registry import name_list
from scenarios.experiments.equal_effort import tune_effort
from scenarios.loop import REALISTIC, Conditions, DesignCache, design_and_run
from scenarios.loop.interrupts import InterruptGuard
from scenarios.loop.runner import ClosedLoopResult, ControllerFailed
from suspension import SimulationError, TruckModel
from suspension.hardware.conditions import check_conditions
from suspension.roads import Road
from suspension.tables import Table
from suspension.validation import check_number

#: Scorecard columns of the comparison table: (key, header, scale, format).
TABLE_COLUMNS = (
    ("a_w", "a_w m/s²", 1.0, ".4f"),
    ("vdv", "VDV", 1.0, ".3f"),
    ("mtvv", "MTVV", 1.0, ".3f"),
    ("tyre_load_rms_rear", "tyre rms R", 1.0, ".3f"),
    ("tyre_load_rms_front", "tyre rms F", 1.0, ".3f"),
    ("tyre_load_min_rear", "min load R kN", 1e-3, ".1f"),
    ("tyre_load_min_front", "min load F kN", 1e-3, ".1f"),
    ("travel_peak_rear", "travel R mm", 1e3, ".1f"),
    ("travel_peak_front", "travel F mm", 1e3, ".1f"),
    ("stop_impacts", "stop impacts", 1.0, ".0f"),
    ("stop_force_peak", "stop peak kN", 1e-3, ".1f"),
    ("actuator_rms", "force rms kN", 1e-3, ".2f"),
    ("actuator_peak", "force peak kN", 1e-3, ".2f"),
    ("actuator_power_mean", "power kW", 1e-3, ".2f"),
)


class ComparisonInterrupted(KeyboardInterrupt):
    """Ctrl-C during a comparison; ``runs`` holds the controllers that finished."""

    def __init__(self, runs: dict[str, ClosedLoopResult], planned: Sequence[str]) -> None:
        super().__init__(f"interrupted after {len(runs)} of {len(planned)} controllers")
        self.runs = runs
        self.planned = list(planned)


def compare(
    road: Road,
    controllers: Sequence[str],
    t_end: float,
    *,
    model: TruckModel | None = None,
    sample_time: float | None = None,
    progress: bool = True,
    conditions: Conditions = REALISTIC,
    seed: int = 0,
    equal_effort: float | None = None,
    **run_options,
) -> dict[str, ClosedLoopResult]:
    """Run each named controller on ``road``; returns the runs by name.

    Every controller is designed for this road under the same ``conditions``
    (:data:`~scenarios.loop.REALISTIC` by default,
    :data:`~scenarios.loop.IDEAL` for the ideal loop); ``seed`` seeds the
    sensor noise; ``run_options`` go to
    :func:`~scenarios.loop.runner.run_closed_loop`.  With ``equal_effort``
    (N) every controller with an effort weight is tuned to that actuator RMS
    force first (:func:`~scenarios.experiments.equal_effort.tune_effort`); its run
    records the scale in ``conditions["effort_scale"]``.

    Raises
    ------
    ComparisonInterrupted
        On Ctrl-C, at the next controller sample, with the runs finished so far.
    SimulationError
        When a run fails, its message naming the controller.
    """
    model = TruckModel() if model is None else model
    check_conditions(conditions)
    check_number("equal_effort", equal_effort, "N", low=0.0, open_low=True, allow_none=True)
    runs: dict[str, ClosedLoopResult] = {}
    names = name_list(controllers)
    if not names:
        raise ValueError("controllers must name at least one controller, got none")
    designs = _users_designs_built(names, model, road, conditions, sample_time, run_options)
    bar = tqdm(names, desc="closed-loop runs", unit="controller", disable=not progress)
    with InterruptGuard() as guard:
        try:
            for name in bar:
                bar.set_postfix_str(name)
                guard.check()
                if equal_effort is not None and get_design(name).has_effort_weight:
                    runs[name] = _at_effort(
                        name,
                        equal_effort,
                        road,
                        t_end,
                        model,
                        conditions,
                        seed,
                        guard,
                        {"sample_time": sample_time, **run_options},
                    )
                    continue
                runs[name] = design_and_run(
                    name,
                    model,
                    road,
                    t_end,
                    conditions,
                    seed=seed,
                    sample_time=sample_time,
                    interrupt=guard,
                    designs=designs,
                    **run_options,
                )
        except KeyboardInterrupt:
            raise ComparisonInterrupted(runs, names) from None
        except SimulationError as exc:
            if not isinstance(exc, ControllerFailed):  # that one names its controller
                # which run failed: the integrator's message does not say
                exc.args = (f"the run of {name!r}: {exc}",)
            raise
        finally:
            bar.close()
    return runs


def _users_designs_built(names, model, road, conditions, sample_time, run_options) -> DesignCache:
    """The designs of the user's among ``names``, built before the first run: one that
    fails to build, samples at another rate or reads what no sensor gives is refused
    before any run, not after the built-in ones have run."""
    designs = DesignCache()
    for name in names:
        if get_design(name).origin != "builtin":
            options = {"sample_time": sample_time, "weights": None}
            options["force_limit"] = run_options.get("force_limit")
            designs.controller(name, model, road, conditions, **options)
    return designs


def _at_effort(name, target, road, t_end, model, conditions, seed, guard, run_options):
    """The run of ``name`` tuned to actuator RMS ``target`` (N), the scale recorded."""
    tuned = tune_effort(
        name,
        target,
        road,
        t_end,
        model=model,
        conditions=conditions,
        seed=seed,
        interrupt=guard,
        **run_options,
    )
    tuned.run.conditions.update(
        effort_scale=tuned.scale, effort_target_n=target, effort_reached=tuned.reached
    )
    return tuned.run


#: A weighted acceleration below this (m/s²) is numerical noise: no relative change of it.
NOISE_A_W = 1e-6
#: What the table shows instead of an a_w change for an infeasible run.
INFEASIBLE = "infeasible"
#: Mark of a value beyond its limit in the table.
BEYOND_LIMIT = " !"


def relative_change(value: float, reference: float, noise: float = NOISE_A_W) -> str:
    """``value`` against ``reference`` in per cent, or "—" when both are noise."""
    if abs(reference) < noise:
        return "—"
    return f"{100 * (value / reference - 1):+.0f} %"


def scorecard_table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> Table:
    """The scorecards as a :class:`~suspension.tables.Table`, with the a_w change
    against ``reference``, tyre tension ("lift-off"), the saturated share, the
    fallback count and the updates past the deadline ("late", for controllers
    that time theirs); a travel beyond its limit is marked with "!"."""
    heads = (
        ["controller"]
        + [h for _, h, _, _ in TABLE_COLUMNS]
        + ["Δa_w", "lift-off", "sat %", "fallback", "late"]
    )
    table = Table(heads, align_first_left=True)
    ref = runs.get(reference) if reference else None
    for name, run in runs.items():
        sc = run.scorecard.as_dict()
        row = [name]
        for k, _, s, f in TABLE_COLUMNS:
            beyond = k.startswith("travel_peak") and sc[k] > sc["travel_limit"]
            value = round(sc[k] * s, 9) + 0.0  # no "-0.00" for a rounding-level negative
            row.append(format(value, f) + (BEYOND_LIMIT if beyond else ""))
        if run.infeasible:  # no performance figure: the flag, never a percentage
            row.append(INFEASIBLE)
        else:
            row.append(relative_change(sc["a_w"], ref.scorecard.a_w) if ref else "")
        row.append(
            f"{100 * sc['lift_off_fraction']:.1f} %" + BEYOND_LIMIT if sc["lift_off"] else "no"
        )
        row.append(f"{100 * run.saturated_fraction:.1f}")
        row.append(str(len(run.events)))
        late = run.solve_times.get("deadline_misses")
        row.append("—" if late is None else str(late))
        table.add(row)
    return table


def warnings_for(runs: dict[str, ClosedLoopResult]) -> list[str]:
    """One line for every score that is not what a real truck would see."""
    out = []
    for name, run in runs.items():
        sc = run.scorecard
        out += [f"{name}: {line}" for line in run.implausible]
        if run.infeasible:
            out.append(f"{name}: infeasible, {run.infeasible}: no performance figure")
        for line in run.conditions.get("outside_design_range") or ():
            out.append(f"{name}: {line}: outside what it was designed for")
        if run.conditions.get("effort_reached") is False:
            target = run.conditions["effort_target_n"]
            out.append(
                f"{name}: equal effort not reached ({sc.actuator_rms / 1e3:.2f} kN RMS "
                f"for {target / 1e3:.2f} kN)"
            )
    return out


def table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> str:
    """The scorecards as aligned text (see :func:`scorecard_table`)."""
    return scorecard_table(runs, reference).text()


def to_records(runs: dict[str, ClosedLoopResult]) -> list[dict]:
    """One flat dict per run: the scorecard and the loop's bookkeeping."""
    return [
        {
            "controller": name,
            **run.scorecard.as_dict(),
            "saturated_fraction": run.saturated_fraction,
            "wall_s": run.wall_s,
            "controller_time_s": run.controller_time_s,
            "integrator_steps": run.result.stats.steps,
            "fallback_steps": len(run.events),
            "skip_s": run.skip,
            **run.conditions,
            "estimation_error_rms": run.estimation_error_rms,
            # why the run is no performance figure (null: it is one)
            "infeasible": run.infeasible,
            # null for controllers that do not time their updates
            **{f"solve_{k}_s": run.solve_times.get(k) for k in ("median", "p95", "p99", "max")},
            # updates over the sample time less the margin, for controllers that time them:
            # by the clock that decided the run, and as measured
            "deadline_misses": run.solve_times.get("deadline_misses"),
            "wall_clock_misses": run.solve_times.get("wall_clock_misses"),
        }
        for name, run in runs.items()
    ]
