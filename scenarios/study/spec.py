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
:mod:`suspension.truck.payload`), ``<controller>.<weight>`` (a
:class:`~controllers.RideWeights` field of one design, e.g. ``lqr.comfort``)
``run.<key>`` (``force_limit``, ``travel_limit``), ``conditions.<setting>``
(a realism setting of :mod:`scenarios.loop.settings`: ``latency``,
``actuator_bandwidth``, ``accelerometer_bias``, ``preview_range``,
``design_latency`` …) and ``plant.<parameter>`` / ``plant.payload`` (how
the plant differs from the truck its designs are told of: a relative
parameter error, a payload they do not know).  An axis is a list of
values, ``{from, to}`` (integers, inclusive), ``{low, high, n}`` (n evenly or,
with ``log = true``, logarithmically spaced values) or ``{low, high}`` for
random and Latin-hypercube sampling.  Every controller runs at every point,
on the same road realisation: comparisons between controllers are paired.

A ``[cases]`` table instead of (or besides) a product of axes runs named
cases, each a table of parameter paths and values — a one-at-a-time
robustness study::

    [cases]
    nominal = {}
    "dampers +20 %" = { "plant.d13" = 0.2, "plant.d23" = 0.2 }
    "latency +10 ms" = { "conditions.latency" = 0.02, "conditions.design_latency" = 0.01 }

Every case runs at every point of the grid of ``[axes]`` (e.g. the road
seeds); the results carry the case's name in the ``case`` column.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers import DESIGNS
from scenarios.experiments.scenario_file import load_scenario, scenario_tables

#: Where the shipped study files live.
STUDY_LIBRARY = Path(__file__).resolve().parents[1] / "library" / "studies"
SAMPLING_METHODS = ("grid", "random", "lhs")
RUN_KEYS = ("duration", "skip", "engine", "force_limit", "travel_limit", "sample_time", "mode")
ENGINES = ("fixed-step", "adaptive")
#: Most runs one study may hold.
MAX_RUNS = 100_000
#: The payload axes besides the TruckParameters fields.
PAYLOAD_AXES = ("load_mass", "payload", "levelled")
_TOP_KEYS = ("description", "scenario", "controllers", "run", "axes", "sampling", "cases")
#: The results' column of a case's name (studies with a [cases] table).
CASE_COLUMN = "case"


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
    cases: tuple[tuple[str, dict], ...] = ()

    def points(self) -> list[dict]:
        """Every point of the study: {axis path: value}, in a fixed order.

        With cases, every case at every point of the axes: the case's name
        under :data:`CASE_COLUMN` and every path any case sets (None where this
        case leaves it at the scenario's value).
        """
        if not self.cases:
            return self._axis_points()
        paths = list(dict.fromkeys(p for _, values in self.cases for p in values))
        return [
            {CASE_COLUMN: name, **dict.fromkeys(paths), **values, **point}
            for name, values in self.cases
            for point in self._axis_points()
        ]

    def _axis_points(self) -> list[dict]:
        if not self.axes:
            return [{}]
        if self.method == "grid":
            combos = itertools.product(*(a.values for a in self.axes))
            return [dict(zip((a.path for a in self.axes), c)) for c in combos]
        if self.method == "random":
            u = np.random.default_rng(self.seed).random((self.samples, len(self.axes)))
        else:
            from scipy.stats import qmc  # SciPy's statistics load only for this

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
        data = scenario_tables(base_scenario)
        # a worker runs the task's controller: the scenario's list (and the design files
        # it names, relative to a folder the worker may not have) is no part of the run
        sample_time = data.get("controllers", {}).get("sample_time")
        data["controllers"] = {} if sample_time is None else {"sample_time": sample_time}
        scenario = {"name": base_scenario.name, "data": data}
        # a design of the user's travels with its tasks: a worker process knows only the
        # toolkit's own (Dask pickles it, a build function in a notebook included)
        shipped = {n: DESIGNS[n] for n in self.controllers if DESIGNS[n].origin != "builtin"}
        identity = {n: design_identity(DESIGNS[n]) for n in self.controllers}
        out = []
        for point in self.points():
            for name in self.controllers:
                used = {
                    a: v
                    for a, v in point.items()
                    if a.split(".")[0] not in DESIGNS or a.split(".")[0] == name
                }
                key = run_key(base, used, name, identity[name])
                out.append(
                    {
                        "key": key,
                        "point": point,
                        "controller": name,
                        "design": shipped.get(name),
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


def run_key(base: str, point: dict, controller: str, design: str = "") -> str:
    """The identity of one run: base settings, point, controller (``design``: what a
    design of the user's is, :func:`design_identity`) and the toolkit's version."""
    from suspension import __version__

    fields = {"base": base, "point": point, "controller": controller, "version": __version__}
    if design:
        fields["design"] = design
    text = json.dumps(fields, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def design_identity(design) -> str:
    """What a design of the user's is, for run keys ("" for a built-in one): its
    origin, defaults and rate, and the text of the module its builder is in, so that
    an edited design is run again rather than read from an older run's file."""
    if design.origin == "builtin":
        return ""
    owner = design.build
    if isinstance(owner, functools.partial):  # a Controller subclass's builder
        owner = owner.args[0] if owner.args else owner.func
    builtin = design.builds_as is not None and DESIGNS.get(design.builds_as, design).origin == (
        "builtin"
    )
    source = "" if builtin else _source_text(owner)
    text = json.dumps(
        [design.origin, design.builds_as, repr(design.weights), design.sample_time, source],
        default=str,
    )
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _source_text(owner) -> str:
    """The text of the module ``owner`` is defined in, else its own code's."""
    try:
        return inspect.getsource(inspect.getmodule(owner) or owner)
    except (OSError, TypeError):  # defined in a notebook or a console
        try:
            return inspect.getsource(owner)
        except (OSError, TypeError):
            return getattr(getattr(owner, "__code__", None), "co_code", b"").hex()


def _from_unit(axis: Axis, u: float):
    """The axis value at position u in [0, 1) of its range."""
    if axis.values:
        return axis.values[min(int(u * len(axis.values)), len(axis.values) - 1)]
    if axis.log:
        return float(np.exp(np.log(axis.low) + u * (np.log(axis.high) - np.log(axis.low))))
    value = axis.low + u * (axis.high - axis.low)
    return int(np.floor(value)) if axis.integer else float(value)
