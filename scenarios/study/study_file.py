"""Reading a study file: every key and value checked before any run.

:func:`load_study` finds a shipped study by name or reads a file;
:func:`study_from_dict` turns its tables into a
:class:`~scenarios.study.spec.StudySpec`, with the checks of
:mod:`scenarios.study.preflight`.
"""

from __future__ import annotations

import math
from pathlib import Path

from controllers import DESIGNS
from controllers.registry import weight_fields
from scenarios import toml_tables as tables
from scenarios.experiments.scenario_file import (
    DEFAULT_SCENARIO,
    ROAD_KEYS,
    ScenarioError,
    load_scenario,
)
from scenarios.loop.settings import PLANT, SETTINGS, setting
from scenarios.study import preflight as checks
from scenarios.study.preflight import axis_range
from scenarios.study.spec import (
    _TOP_KEYS,
    MAX_RUNS,
    PAYLOAD_AXES,
    STUDY_LIBRARY,
    Axis,
    StudyError,
    StudySpec,
)
from suspension import TruckParameters


def available_studies() -> list[str]:
    """Names of the shipped study files."""
    return tables.shipped(STUDY_LIBRARY)


def load_study(name_or_path: str | Path) -> StudySpec:
    """A shipped study by name (e.g. ``"seeds-iso-c"``) or any study file by path."""
    data, path = tables.load_table_file(name_or_path, STUDY_LIBRARY, "study", StudyError)
    return study_from_dict(data, path.stem, where=path.name, folder=path.parent)


def study_from_dict(
    data: dict, name: str = "study", where: str = "study", folder: Path | None = None
) -> StudySpec:
    """A :class:`StudySpec` from the tables of a study file, every key and value checked.

    Everything a run could trip over is checked here, before any run starts:
    the run settings against the scenario's, every value of every axis with
    the validators the runs would use, and the study's size.  ``folder`` is
    where design files the controllers name are looked for (default: the
    working directory).
    """
    tables.check_keys(data, _TOP_KEYS, where, "top level", StudyError)
    scenario_name = data.get("scenario", DEFAULT_SCENARIO)
    if not isinstance(scenario_name, str):
        raise StudyError(
            f"{where}: scenario must be a shipped scenario's name or a path to a "
            f".toml file, got {scenario_name!r}"
        )
    try:
        scenario = load_scenario(scenario_name)
    except ScenarioError as exc:
        raise StudyError(f"{where}: scenario: {exc}") from None
    description = tables.string(data.get("description", ""), "description", where, StudyError)
    names = checks.controller_names(
        data.get("controllers", list(scenario.controllers)), where, folder
    )
    run = checks.run_table(data.get("run", {}), scenario, names, where)
    checks.users_designs(names, scenario, run, where)
    kind = _road_type(scenario.road)
    cases = _cases(data.get("cases"), scenario, kind, names, where, run.get("mode", "realistic"))
    axes_table = checks.axes_table(data.get("axes", {}), where, optional=bool(cases))
    axes = tuple(_axis(path, spec, kind, names, where) for path, spec in axes_table.items())
    method, samples, seed = checks.sampling(data.get("sampling", {}), axes, where)
    if cases and method != "grid":
        raise StudyError(f"{where}: [cases] run on a grid of the axes; sampling.method = 'grid'")
    n_points = math.prod(len(a.values) for a in axes) if method == "grid" else samples
    n_points *= max(len(cases), 1)
    if n_points * len(names) > MAX_RUNS:
        raise StudyError(
            f"{where}: {n_points * len(names)} runs is more than the {MAX_RUNS} a study may hold"
        )
    mode = run.get("mode", "realistic")  # the loop the axes' settings are checked in
    for axis in axes:
        checks.axis_values(axis, scenario, where, mode)
    return StudySpec(
        name=name,
        scenario=scenario_name,
        controllers=names,
        axes=axes,
        run=run,
        method=method,
        samples=samples,
        seed=seed,
        description=description,
        cases=cases,
    )


def _cases(
    table, scenario, road_type: str, names, where: str, mode: str = "realistic"
) -> tuple[tuple[str, dict], ...]:
    """The [cases] table: named cases, each {parameter path: value}, every value checked."""
    if table is None:
        return ()
    if not isinstance(table, dict) or not table:
        raise StudyError(f"{where}: [cases] must be a table of named cases, got {table!r}")
    out = []
    for name, values in table.items():
        if not isinstance(values, dict):
            raise StudyError(
                f"{where}: case {name!r} must be a table of parameter paths and values "
                f'(e.g. {{ "plant.d13" = 0.2 }}; {{}} for the scenario as it is), got {values!r}'
            )
        for path, value in values.items():
            axis = _axis(path, [value], road_type, names, f"{where}: case {name!r}")
            checks.axis_values(axis, scenario, f"{where}: case {name!r}", mode)
        out.append((str(name), dict(values)))
    return tuple(out)


def _road_type(road) -> str:
    from scenarios.experiments.scenario_file import ROAD_CLASSES

    return next(k for k, cls in ROAD_CLASSES.items() if type(road) is cls)


def _is_setting(name: str) -> bool:
    try:
        setting(name)
    except ValueError:
        return False
    return True


def _study_weights(names) -> str:
    """The weights each controller of the study takes, as ``name.{a, b}``; or "none"."""
    parts = [
        f"{n}.{{{', '.join(weight_fields(DESIGNS[n].weights))}}}"
        for n in names
        if DESIGNS[n].weights is not None
    ]
    return "; ".join(parts) or "none of them takes weights"


def _axis(path: str, spec, road_type: str, names, where: str) -> Axis:
    """One axis from its path and value specification (shape checked; values later)."""
    head, _, tail = path.partition(".")
    if head.lower() in names:  # a controller's name in any case, as everywhere else
        head = head.lower()
        path = f"{head}.{tail}"
    valid = (
        (head == "road" and tail in ROAD_KEYS[road_type])
        or (head == "truck" and (tail in PAYLOAD_AXES or tail in TruckParameters.describe()))
        or (
            head in names
            and DESIGNS[head].weights is not None
            and tail in weight_fields(DESIGNS[head].weights)
        )
        or (head == "run" and tail in ("force_limit", "travel_limit"))
        or (head == "conditions" and tail in SETTINGS and not tail.startswith(PLANT))
        or (head == "plant" and _is_setting(path))
    )
    if not valid:
        raise StudyError(
            f"{where}: axis {path!r} is not a parameter: use road.<key> (for a "
            f"{road_type!r} road: {sorted(ROAD_KEYS[road_type])}), truck.<parameter>"
            f", truck.payload, truck.levelled or truck.load_mass, <controller>.<weight>"
            f" for a controller of the study ({_study_weights(names)}), "
            "run.force_limit/run.travel_limit, conditions.<setting> (one of "
            f"{[n for n in SETTINGS if not n.startswith(PLANT)]}), plant.payload or "
            "plant.<parameter> (a relative error of a truck parameter)"
        )
    if isinstance(spec, list):
        if not spec:
            raise StudyError(f"{where}: axis {path!r} has no values")
        repeated = [v for i, v in enumerate(spec) if v in spec[:i] and not isinstance(v, bool)]
        if repeated:  # the same run again, counted as another point
            raise StudyError(
                f"{where}: axis {path!r} repeats {repeated[0]!r}: give each value once"
            )
        return Axis(path, tuple(spec))
    if not isinstance(spec, dict):
        raise StudyError(f"{where}: axis {path!r} must be a list or a table, got {spec!r}")
    return axis_range(path, spec, where, MAX_RUNS)
