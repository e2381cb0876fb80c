"""The checks of a study file: everything a run could trip over, found before any run.

Each check raises :class:`~scenarios.study.spec.StudyError` naming the file
and the key (or axis and value) at fault, with the validators the runs
themselves use — so a typo is reported at once, not as thousands of failed
runs on a cluster.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controllers import DESIGNS
from scenarios import toml_tables as tables
from scenarios.experiments import design_files
from scenarios.experiments.design_files import design_tables
from scenarios.experiments.run_plan import PlanError, check_run_plan
from scenarios.experiments.scenario_file import Scenario, check_skip, road_from_table
from scenarios.loop import MODES, conditions_for
from scenarios.loop.settings import apply_settings
from scenarios.study.spec import ENGINES, RUN_KEYS, SAMPLING_METHODS, Axis, StudyError
from scenarios.study.worker import truck_parameters
from suspension import defaults
from suspension.validation import check_positive, is_integer, is_number

_SAMPLING_KEYS = ("method", "samples", "seed")


def controller_names(value, where: str, folder: Path | None = None) -> tuple[str, ...]:
    """The study's controllers, distinct registered names: ``controllers`` is a list
    (names, ``module:attribute``, design files), or a table with ``names`` and
    ``[[controllers.design]]`` tables (:mod:`scenarios.experiments.design_files`)."""
    if isinstance(value, dict):
        tables.check_keys(value, ("names", "design"), where, "[controllers]", StudyError)
        items = value.get("names", [])
        entries = design_tables(value, where, StudyError)
    else:
        items, entries = value, []
    return design_files.controller_names(items, entries, "controllers", where, StudyError, folder)


def users_designs(names, scenario: Scenario, run: dict, where: str) -> None:
    """Each design of the user's built once on the scenario: one that raises, samples at
    another rate than asked or reads what no sensor gives is refused before any run."""
    from controllers import make_controller
    from suspension import TruckModel

    users = [n for n in names if DESIGNS[n].origin != "builtin"]
    if not users:
        return
    conditions = scenario.conditions_for(conditions_for(run.get("mode", "realistic")))
    model = TruckModel(actuators=scenario.actuators)
    for name in users:
        try:
            make_controller(
                name,
                model,
                scenario.road,
                conditions=conditions,
                sample_time=run.get("sample_time", scenario.sample_time),
                # as the study's runs build it: a design may size itself by the limit
                force_limit=run.get("force_limit", scenario.force_limit),
            )
        except (TypeError, ValueError, RuntimeError) as exc:
            raise StudyError(f"{where}: controller {name!r}: {exc}") from None


def run_table(table, scenario: Scenario, names, where: str) -> dict:
    """The [run] table, typed and checked against the scenario it overrides."""
    tables.check_keys(table, RUN_KEYS, where, "[run]", StudyError)
    run = {"engine": "fixed-step", **table}
    tables.one_of(run["engine"], "run.engine", ENGINES, where, StudyError)
    tables.one_of(run.get("mode", "realistic"), "run.mode", MODES, where, StudyError)
    if is_number(run.get("sample_time")):
        try:
            conditions_for(run.get("mode", "realistic")).check_latency_fits(
                run["sample_time"], "run.sample_time"
            )
        except ValueError as exc:
            raise StudyError(f'{where}: {exc} (run.mode = "ideal")') from None
    for key in ("duration", "force_limit", "travel_limit", "sample_time"):
        if key in run:
            tables.positive(run[key], f"run.{key}", where, StudyError)
    duration = run.get("duration", scenario.duration)
    if "skip" in run:
        check_skip(run["skip"], duration, where, StudyError)
    try:
        check_run_plan(
            names,
            duration,
            run.get("sample_time", scenario.sample_time),
            run.get("force_limit", scenario.force_limit),
            run.get("travel_limit", scenario.travel_limit),
        )
    except PlanError as exc:
        raise StudyError(f"{where}: run.{exc.parameter}: {exc}") from None
    return run


def axes_table(table, where: str, optional: bool = False) -> dict:
    """The [axes] table: dotted parameter paths, written in quotes (``optional``: may be empty,
    a study of [cases])."""
    if not isinstance(table, dict) or not (table or optional):
        raise StudyError(
            f"{where}: an [axes] table with at least one axis (or a [cases] table) is required"
        )
    for path, spec in table.items():
        if (
            "." not in path
            and isinstance(spec, dict)
            and spec
            and not set(spec) & {"from", "to", "low", "high", "n", "log"}
        ):
            first = next(iter(spec))
            raise StudyError(
                f"{where}: axis {path}.{first}: write the parameter path in quotes, "
                f'"{path}.{first}" = ..., or TOML reads it as a table {path!r}'
            )
    return table


def axis_range(path: str, spec: dict, where: str, max_runs: int) -> Axis:
    """An axis given as ``{from, to}``, ``{low, high}`` or ``{low, high, n[, log]}``."""
    if set(spec) == {"from", "to"}:
        lo, hi = spec["from"], spec["to"]
        if not (is_integer(lo) and is_integer(hi) and lo <= hi):
            raise StudyError(
                f"{where}: axis {path!r}: from and to must be integers, from <= to, got {spec!r}"
            )
        if hi - lo + 1 > max_runs:
            raise StudyError(
                f"{where}: axis {path!r} has {hi - lo + 1} values, more than the "
                f"{max_runs} runs a study may hold"
            )
        return Axis(path, tuple(range(lo, hi + 1)), low=lo, high=hi + 1, integer=True)
    keys = set(spec) - {"log"}
    lo, hi, log = spec.get("low"), spec.get("high"), spec.get("log", False)
    if not (
        keys in ({"low", "high"}, {"low", "high", "n"})
        and is_number(lo)
        and is_number(hi)
        and lo < hi
    ):
        raise StudyError(
            f"{where}: axis {path!r} must be a list, {{from, to}}, {{low, high}} or "
            f"{{low, high, n}} with finite low < high, got {spec!r}"
        )
    if not isinstance(log, bool) or (log and lo <= 0):
        raise StudyError(
            f"{where}: axis {path!r}: log must be true or false, and log spacing "
            f"needs low > 0; got log = {log!r}, low = {lo!r}"
        )
    if "n" not in spec:
        return Axis(path, (), low=float(lo), high=float(hi), log=log)
    n = tables.integer(spec["n"], f"axis {path!r}: n", where, StudyError, low=2, high=max_runs)
    grid = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return Axis(path, tuple(float(g) for g in grid), low=float(lo), high=float(hi))


def sampling(table, axes, where: str) -> tuple[str, int, int]:
    """(method, samples, seed) of the [sampling] table."""
    tables.check_keys(table, _SAMPLING_KEYS, where, "[sampling]", StudyError)
    method = table.get("method", "grid")
    tables.one_of(method, "sampling.method", SAMPLING_METHODS, where, StudyError)
    samples, seed = table.get("samples", 0), table.get("seed", 0)
    if method == "grid":
        if "samples" in table:
            raise StudyError(
                f"{where}: sampling.samples is for random or lhs sampling; a grid "
                "runs every combination of the axes' values"
            )
        open_axes = [a.path for a in axes if a.sampled]
        if open_axes:
            raise StudyError(
                f"{where}: a grid needs values on every axis; {open_axes} give only "
                "a range (add n, or sample randomly)"
            )
    elif "samples" not in table:
        raise StudyError(f"{where}: {method} sampling needs sampling.samples, an integer >= 1")
    else:
        samples = tables.integer(samples, "sampling.samples", where, StudyError, low=1)
    seed = tables.integer(seed, "sampling.seed", where, StudyError, low=0)
    return method, samples, seed


def _loop_settings(scenario: Scenario, mode: str, settings: dict) -> None:
    """``settings`` over the scenario's loop in ``mode``, checked as a run would meet them:
    applied (a latency needs the realistic loop), told to a design (its assumed actuator
    in range), and the latency on the output grid."""
    conditions = apply_settings(scenario.conditions_for(conditions_for(mode)), settings)
    conditions.told()
    conditions.actuation.delay_intervals(defaults.CLOSED_LOOP_OUTPUT_INTERVAL)


def axis_values(axis: Axis, scenario: Scenario, where: str, mode: str = "realistic") -> None:
    """Every value of ``axis`` checked by the validator a run would use.

    For a range only its ends are checked (sampled values lie between them),
    and so for a long list of numbers (:func:`_representatives`).
    """
    head, _, tail = axis.path.partition(".")
    values = axis.values or (axis.low, axis.high - (1 if axis.integer else 0))
    road_table = _road_table(scenario)
    for value in _representatives(values):
        if isinstance(value, (list, dict)) or value is None:
            raise StudyError(
                f"{where}: axis {axis.path!r}: a value must be a number or a string, got {value!r}"
            )
        try:
            if head == "road":
                road_from_table({**road_table, tail: value}, where)
            elif head == "truck":
                truck_parameters({axis.path: value})
            elif head == "conditions":
                _loop_settings(scenario, mode, {tail: value})
            elif head == "plant":
                _loop_settings(scenario, mode, {axis.path: value})
            elif head in DESIGNS:
                _weight_value(DESIGNS[head].weights, tail, value)
            else:  # run.force_limit, run.travel_limit
                check_positive(tail, value)
        except (ValueError, TypeError) as exc:
            message = str(exc).replace(f"{where}: ", "")
            raise StudyError(f"{where}: axis {axis.path!r} = {value!r}: {message}") from None


def _weight_value(weights, field: str, value) -> None:
    """``value`` for a design's weight ``field``: of the default's type (a number for a
    number, whatever a design of the user's validates), then as its ``replace`` takes it."""
    default = getattr(weights, field)
    number = isinstance(default, (int, float)) and not isinstance(default, bool)
    if number and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ValueError(f"{field} must be a number, got {value!r}")
    if number and not math.isfinite(value):  # as a design table refuses it
        raise ValueError(f"{field} must be finite, got {value!r}")
    weights.replace(**{field: value})


#: Above this many numbers on an axis only representatives are checked.
CHECK_EVERY_VALUE_UP_TO = 32


def _representatives(values) -> list:
    """The values to check: all of a short axis or of one with other than numbers;
    of a long axis of numbers its least and greatest, and its first value that is
    not an integer, if any.

    Every check of a number is a range, an integer requirement or both, so these
    stand for the rest: a 50 000-seed axis is checked in milliseconds, not by
    building 50 000 roads.
    """
    values = list(values)
    if len(values) <= CHECK_EVERY_VALUE_UP_TO or not all(is_number(v) for v in values):
        return values
    fraction = next((v for v in values if not is_integer(v)), None)
    return [min(values), max(values), *([] if fraction is None else [fraction])]


def _road_table(scenario: Scenario) -> dict:
    """The scenario file's [road] table (the one the study's road axes change)."""
    from scenarios.experiments.scenario_file import scenario_tables

    return scenario_tables(scenario)["road"]
