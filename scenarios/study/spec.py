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
radius of gyration as the paper's), ``<controller>.<weight>`` (a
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
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import qmc

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from controllers import CONTROLLERS, DEFAULT_WEIGHTS, RideWeights
from suspension import TruckParameters

from ..scenario import ROAD_KEYS, ScenarioError, load_scenario

#: Where the shipped study files live.
STUDY_LIBRARY = Path(__file__).resolve().parents[1] / "studies"
SAMPLING_METHODS = ("grid", "random", "lhs")
RUN_KEYS = ("duration", "skip", "engine", "force_limit", "travel_limit", "sample_time")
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
        """One task per point and controller, each with a key that identifies its result."""
        base = self.base_hash()
        # the scenario travels as data, so that remote workers need no file
        source = load_scenario(self.scenario).source
        scenario = {"name": source.stem, "data": tomllib.loads(source.read_text(encoding="utf-8"))}
        out = []
        for point in self.points():
            for name in self.controllers:
                key = run_key(base, point, name)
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
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise StudyError(f"{path.name}: not a UTF-8 TOML file: {exc}") from None
    return study_from_dict(data, path.stem, where=path.name)


def study_from_dict(data: dict, name: str = "study", where: str = "study") -> StudySpec:
    """A :class:`StudySpec` from the tables of a study file, every key checked."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise StudyError(f"{where}: unknown key(s) {unknown}; allowed are {list(_TOP_KEYS)}")
    scenario_name = data.get("scenario", "iso-c-20")
    try:
        scenario = load_scenario(scenario_name)
    except ScenarioError as exc:
        raise StudyError(f"{where}: scenario: {exc}") from None
    names = data.get("controllers", list(scenario.controllers))
    if (
        not isinstance(names, list)
        or not names
        or any(n not in CONTROLLERS for n in names)
        or len(set(names)) != len(names)
    ):
        raise StudyError(
            f"{where}: controllers must be a list of distinct names from "
            f"{list(CONTROLLERS)}, got {names!r}"
        )
    run = _run_table(data.get("run", {}), where)
    axes_table = data.get("axes", {})
    if not isinstance(axes_table, dict) or not axes_table:
        raise StudyError(f"{where}: an [axes] table with at least one axis is required")
    kind = _road_type(scenario.road)
    axes = tuple(_axis(path, spec, kind, names, where) for path, spec in axes_table.items())
    method, samples, seed = _sampling(data.get("sampling", {}), axes, where)
    spec = StudySpec(
        name=name,
        scenario=str(scenario_name),
        controllers=tuple(names),
        axes=axes,
        run=run,
        method=method,
        samples=samples,
        seed=seed,
        description=str(data.get("description", "")),
    )
    n_runs = (
        len(list(itertools.product(*(a.values for a in axes)))) if method == "grid" else samples
    ) * len(names)
    if n_runs > MAX_RUNS:
        raise StudyError(f"{where}: {n_runs} runs is more than the {MAX_RUNS} a study may hold")
    return spec


def _road_type(road) -> str:
    from ..scenario import ROAD_CLASSES

    return next(k for k, cls in ROAD_CLASSES.items() if type(road) is cls)


def _run_table(table, where: str) -> dict:
    if not isinstance(table, dict):
        raise StudyError(f"{where}: [run] must be a table")
    unknown = sorted(set(table) - set(RUN_KEYS))
    if unknown:
        raise StudyError(
            f"{where}: unknown key(s) {unknown} in [run]; allowed are {list(RUN_KEYS)}"
        )
    run = {"engine": "fixed-step", **table}
    if run["engine"] not in ENGINES:
        raise StudyError(
            f"{where}: run.engine must be one of {list(ENGINES)}, got {run['engine']!r}"
        )
    for key in ("duration", "force_limit", "travel_limit", "sample_time"):
        v = run.get(key)
        if v is not None and not (
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0
        ):
            raise StudyError(f"{where}: run.{key} must be a finite number > 0, got {v!r}")
    return run


def _axis(path: str, spec, road_type: str, names, where: str) -> Axis:
    """One axis from its path and value specification, both checked."""
    head, _, tail = path.partition(".")
    valid = (
        (head == "road" and tail in ROAD_KEYS[road_type])
        or (head == "truck" and (tail == "load_mass" or tail in TruckParameters.describe()))
        or (head in DEFAULT_WEIGHTS and tail in _WEIGHT_FIELDS and head in names)
        or (head == "run" and tail in ("force_limit", "travel_limit"))
    )
    if not valid:
        raise StudyError(
            f"{where}: axis {path!r} is not a parameter: use road.<key> (for a "
            f"{road_type!r} road: {sorted(ROAD_KEYS[road_type])}), truck.<parameter>"
            f" or truck.load_mass, <controller>.<weight> for a controller of the "
            f"study ({list(_WEIGHT_FIELDS)}), or run.force_limit/run.travel_limit"
        )
    if isinstance(spec, list):
        if not spec:
            raise StudyError(f"{where}: axis {path!r} has no values")
        return Axis(path, tuple(spec))
    if not isinstance(spec, dict):
        raise StudyError(f"{where}: axis {path!r} must be a list or a table, got {spec!r}")
    if set(spec) == {"from", "to"}:
        lo, hi = spec["from"], spec["to"]
        if not (isinstance(lo, int) and isinstance(hi, int) and lo <= hi):
            raise StudyError(f"{where}: axis {path!r}: from and to must be integers, from <= to")
        return Axis(path, tuple(range(lo, hi + 1)), low=lo, high=hi + 1, integer=True)
    keys = set(spec) - {"log"}
    lo, hi = spec.get("low"), spec.get("high")
    if not (
        keys in ({"low", "high"}, {"low", "high", "n"})
        and all(isinstance(v, (int, float)) and np.isfinite(v) for v in (lo, hi))
        and lo < hi
    ):
        raise StudyError(
            f"{where}: axis {path!r} must be a list, {{from, to}}, {{low, high}} or "
            f"{{low, high, n}} with low < high, got {spec!r}"
        )
    if "n" not in spec:
        return Axis(path, (), low=float(lo), high=float(hi))
    n = spec["n"]
    if not (isinstance(n, int) and n >= 2):
        raise StudyError(f"{where}: axis {path!r}: n must be an integer >= 2, got {n!r}")
    grid = np.geomspace(lo, hi, n) if spec.get("log") else np.linspace(lo, hi, n)
    return Axis(path, tuple(float(g) for g in grid), low=float(lo), high=float(hi))


def _sampling(table, axes, where: str) -> tuple[str, int, int]:
    if not isinstance(table, dict):
        raise StudyError(f"{where}: [sampling] must be a table")
    method = table.get("method", "grid")
    if method not in SAMPLING_METHODS:
        raise StudyError(
            f"{where}: sampling.method must be one of {list(SAMPLING_METHODS)}, got {method!r}"
        )
    samples, seed = table.get("samples", 0), table.get("seed", 0)
    if method == "grid":
        open_axes = [a.path for a in axes if a.sampled]
        if open_axes:
            raise StudyError(
                f"{where}: a grid needs values on every axis; {open_axes} give only "
                "a range (add n, or sample randomly)"
            )
    elif not (isinstance(samples, int) and samples >= 1):
        raise StudyError(
            f"{where}: sampling.samples must be an integer >= 1 for {method!r} "
            f"sampling, got {samples!r}"
        )
    if not (isinstance(seed, int) and seed >= 0):
        raise StudyError(f"{where}: sampling.seed must be an integer >= 0, got {seed!r}")
    return method, samples, seed
