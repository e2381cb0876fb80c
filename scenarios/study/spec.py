"""What a study is: a base scenario, axes over its parameters, how to sample them.

A study file (TOML) names a base scenario, the controllers, run settings,
and axes: each axis a parameter path and the values it takes.

    description = "20 road seeds of ISO C at 20 m/s, every controller"
    scenario = "iso-c-20"
    controllers = ["passive", "skyhook", "lqr", "lqg", "hinf", "mpc"]
    [run]
    duration = 20.0
    engine = "fixed-step"
    [axes]
    "road.seed" = { from = 0, to = 19 }
    [sampling]
    method = "grid"          # grid | random | lhs

Parameter paths: ``road.<key>`` (any key of the scenario's road type:
``seed``, ``speed``, ``class`` …), ``truck.<parameter>`` (any
:class:`~suspension.TruckParameters` field, and ``truck.load_mass``: the
loading area + load mass m7 with its pitch inertia I7 scaled by the same
radius of gyration as the paper's; ``truck.payload``, the same in the
payload range 2 500–11 515 kg, and ``truck.levelled``, true or false: see
:mod:`suspension.payload`), ``<controller>.<weight>`` (a
:class:`~controllers.RideWeights` field of one design, e.g. ``lqr.comfort``)
and ``run.<key>`` (``force_limit``, ``travel_limit``).  An axis is a list of
values, ``{from, to}`` (integers, inclusive), ``{low, high, n}`` (n evenly or,
with ``log = true``, logarithmically spaced values) or ``{low, high}`` for
random and Latin-hypercube sampling.  Every controller runs at every point,
on the same road realisation: comparisons between controllers are paired.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import qmc

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from controllers import DEFAULT_WEIGHTS, RideWeights
from suspension import TruckParameters

from ..scenario import ROAD_KEYS, ScenarioError, check_keys, load_scenario
from .worker import PAYLOAD_AXES

#: Where the shipped study files live.
STUDY_LIBRARY = Path(__file__).resolve().parents[1] / "studies"
SAMPLING_METHODS = ("grid", "random", "lhs")
RUN_KEYS = ("duration", "skip", "engine", "force_limit", "travel_limit", "sample_time", "mode")
ENGINES = ("fixed-step", "adaptive")
#: Most runs one study may hold.
MAX_RUNS = 100_000
_TOP_KEYS = ("description", "scenario", "controllers", "run", "axes", "sampling")
_WEIGHT_FIELDS = tuple(f.name for f in dataclasses.fields(RideWeights) if f.name != "wk_shaping")


class StudyError(ValueError):
    """A study file or specification that cannot be run, and why."""


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its path and the values it takes (or a range to sample)."""

    path: str
    values: tuple = ()
    low: float | None = None
    high: float | None = None
    integer: bool = False
    log: bool = False  # sample a range evenly in its logarithm

    @property
    def sampled(self) -> bool:
        """Whether the axis is a range for random or Latin-hypercube sampling."""
        return not self.values


@dataclass
class StudySpec:
    """A study: base scenario, controllers, run settings, axes and sampling."""

    name: str
    scenario: str
    controllers: tuple[str, ...]
    axes: tuple[Axis, ...]
    run: dict = field(default_factory=dict)
    method: str = "grid"
    samples: int = 0
    seed: int = 0
    description: str = ""

    def points(self) -> list[dict]:
        """Every point of the study: {axis path: value}, in a fixed order."""
        if self.method == "grid":
            combos = itertools.product(*(a.values for a in self.axes))
            return [dict(zip((a.path for a in self.axes), c)) for c in combos]
        if self.method == "random":
            u = np.random.default_rng(self.seed).random((self.samples, len(self.axes)))
        else:
            u = qmc.LatinHypercube(d=len(self.axes), seed=self.seed).random(self.samples)
        return [{a.path: _from_unit(a, ui) for a, ui in zip(self.axes, row)} for row in u]

    def tasks(self) -> list[dict]:
        """One task per point and controller, each with a key that identifies its result.

        The key leaves out the axes a controller does not use (another design's
        weights): tasks that would repeat the same run share their key, and the
        run is made once.
        """
        base = self.base_hash()
        # the scenario travels as data, so that remote workers need no file
        base_scenario = load_scenario(self.scenario)
        scenario = {"name": base_scenario.name, "data": scenario_tables(base_scenario)}
        out = []
        for point in self.points():
            for name in self.controllers:
                used = {
                    a: v
                    for a, v in point.items()
                    if a.split(".")[0] not in DEFAULT_WEIGHTS or a.split(".")[0] == name
                }
                key = run_key(base, used, name)
                out.append(
                    {
                        "key": key,
                        "point": point,
                        "controller": name,
                        "scenario": scenario,
                        "run": dict(self.run),
                    }
                )
        return out

    def base_hash(self) -> str:
        """A digest of everything that fixes a run besides its point and controller:
        the base scenario file's text and the run settings."""
        source = load_scenario(self.scenario).source
        text = (source.read_text(encoding="utf-8") if source else self.scenario) + json.dumps(
            self.run, sort_keys=True
        )
        return hashlib.sha1(text.encode()).hexdigest()[:16]


def scenario_tables(scenario) -> dict:
    """The tables of a scenario's file, as read (what a study's runs are built from)."""
    if scenario.source is None:
        raise StudyError(f"scenario {scenario.name!r} has no file to read")
    return tomllib.loads(scenario.source.read_text(encoding="utf-8"))


def run_key(base: str, point: dict, controller: str) -> str:
    """The identity of one run: base settings, point, controller and the toolkit's version."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        toolkit = version("truck-suspension")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        toolkit = "source"
    text = json.dumps(
        {"base": base, "point": point, "controller": controller, "version": toolkit},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def _from_unit(axis: Axis, u: float):
    """The axis value at position u in [0, 1) of its range."""
    if axis.values:
        return axis.values[min(int(u * len(axis.values)), len(axis.values) - 1)]
    if axis.log:
        return float(np.exp(np.log(axis.low) + u * (np.log(axis.high) - np.log(axis.low))))
    value = axis.low + u * (axis.high - axis.low)
    return int(np.floor(value)) if axis.integer else float(value)


def available_studies() -> list[str]:
    """Names of the shipped study files."""
    return sorted(p.stem for p in STUDY_LIBRARY.glob("*.toml"))


def load_study(name_or_path: str | Path) -> StudySpec:
    """A shipped study by name (e.g. ``"seeds-iso-c"``) or any study file by path."""
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        path = STUDY_LIBRARY / f"{name_or_path}.toml"
        if not path.exists():
            raise StudyError(
                f"unknown study {str(name_or_path)!r}; shipped are "
                f"{', '.join(available_studies())}, or give a path to a .toml file"
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"study file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise StudyError(f"study file {str(path)!r} is a folder") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise StudyError(f"{path.name}: not a UTF-8 TOML file: {exc}") from None
    return study_from_dict(data, path.stem, where=path.name)


def study_from_dict(data: dict, name: str = "study", where: str = "study") -> StudySpec:
    """A :class:`StudySpec` from the tables of a study file, every key and value checked.

    Everything a run could trip over is checked here, before any run starts:
    the run settings against the scenario's, every value of every axis with
    the validators the runs would use, and the study's size.
    """
    from . import checks

    check_keys(data, _TOP_KEYS, where, "top level", StudyError)
    scenario_name = data.get("scenario", "iso-c-20")
    if not isinstance(scenario_name, str):
        raise StudyError(
            f"{where}: scenario must be a shipped scenario's name or a path to a "
            f".toml file, got {scenario_name!r}"
        )
    try:
        scenario = load_scenario(scenario_name)
    except ScenarioError as exc:
        raise StudyError(f"{where}: scenario: {exc}") from None
    description = data.get("description", "")
    if not isinstance(description, str):
        raise StudyError(f"{where}: description must be a string, got {description!r}")
    names = checks.controller_names(data.get("controllers", list(scenario.controllers)), where)
    run = checks.run_table(data.get("run", {}), scenario, names, where)
    axes_table = checks.axes_table(data.get("axes", {}), where)
    kind = _road_type(scenario.road)
    axes = tuple(_axis(path, spec, kind, names, where) for path, spec in axes_table.items())
    method, samples, seed = checks.sampling(data.get("sampling", {}), axes, where)
    n_points = math.prod(len(a.values) for a in axes) if method == "grid" else samples
    if n_points * len(names) > MAX_RUNS:
        raise StudyError(
            f"{where}: {n_points * len(names)} runs is more than the {MAX_RUNS} a study may hold"
        )
    for axis in axes:
        checks.axis_values(axis, scenario, where)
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
    )


def _road_type(road) -> str:
    from ..scenario import ROAD_CLASSES

    return next(k for k, cls in ROAD_CLASSES.items() if type(road) is cls)


def _axis(path: str, spec, road_type: str, names, where: str) -> Axis:
    """One axis from its path and value specification (shape checked; values later)."""
    head, _, tail = path.partition(".")
    valid = (
        (head == "road" and tail in ROAD_KEYS[road_type])
        or (head == "truck" and (tail in PAYLOAD_AXES or tail in TruckParameters.describe()))
        or (head in DEFAULT_WEIGHTS and tail in _WEIGHT_FIELDS and head in names)
        or (head == "run" and tail in ("force_limit", "travel_limit"))
    )
    if not valid:
        raise StudyError(
            f"{where}: axis {path!r} is not a parameter: use road.<key> (for a "
            f"{road_type!r} road: {sorted(ROAD_KEYS[road_type])}), truck.<parameter>"
            f", truck.payload, truck.levelled or truck.load_mass, <controller>.<weight>"
            f" for a controller of the study ({list(_WEIGHT_FIELDS)}), or "
            "run.force_limit/run.travel_limit"
        )
    if isinstance(spec, list):
        if not spec:
            raise StudyError(f"{where}: axis {path!r} has no values")
        return Axis(path, tuple(spec))
    if not isinstance(spec, dict):
        raise StudyError(f"{where}: axis {path!r} must be a list or a table, got {spec!r}")
    from .checks import axis_range

    return axis_range(path, spec, where, MAX_RUNS)
