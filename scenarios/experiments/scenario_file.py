"""Named scenarios: road, speed, duration, actuators and controller settings as TOML files.

The files shipped with the toolkit live in ``scenarios/library/scenarios/``; any other
file can be loaded by path.  Every key is checked: an unknown key or a bad
value is refused with the file, the key and what is allowed.

Example (``iso-c-20.toml``)::

    description = "ISO 8608 class C random road at 20 m/s"
    [road]
    type = "iso"
    class = "C"
    speed = 20.0
    [run]
    duration = 20.0

``[controllers]`` names the controllers (``names``: built-in names, a design
of yours by ``module:attribute``, design files such as the ``tuned.toml`` a
tune writes) and may define designs of its own, each a
``[[controllers.design]]`` table (:mod:`scenarios.experiments.design_files`).

An optional ``[conditions]`` table changes the realistic loop by the
settings of :mod:`scenarios.loop.settings` (``latency = 0.02``,
``accelerometer_bias = 0.05``, ``"plant.d13" = 0.2`` or a
``[conditions.plant]`` table with ``payload`` and parameter errors).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from scenarios import toml_tables as tables
from scenarios.experiments.design_files import controller_names, design_tables
from scenarios.experiments.run_plan import PlanError, RunPlan, check_run_plan
from scenarios.loop.settings import PLANT, apply_settings
from suspension import defaults
from suspension.hardware.conditions import REALISTIC, Conditions
from suspension.roads import CosineBump, FlatRoad, ISO8608Road, PaperRoad, Pothole, Road
from suspension.validation import is_number

LIBRARY = Path(__file__).resolve().parents[1] / "library" / "scenarios"
DEFAULT_SCENARIO = "iso-c-20"

#: Road types and their keys (besides ``type``): constructor argument and value type.
ROAD_KEYS: dict[str, dict[str, tuple[str, type]]] = {
    "paper": {
        "speed": ("speed", float),
        "sample_interval": ("sample_interval", float),
        "unit": ("unit", float),
        "envelope_rate": ("envelope_rate", float),
        "reference_speed": ("reference_speed", float),
    },
    "iso": {
        "class": ("road_class", str),
        "speed": ("speed", float),
        "length": ("length", float),
        "seed": ("seed", int),
        "n_waves": ("n_waves", int),
        "taper": ("taper", float),
    },
    "bump": {
        "height": ("height", float),
        "length": ("length", float),
        "start": ("start", float),
        "speed": ("speed", float),
    },
    "pothole": {
        "depth": ("depth", float),
        "length": ("length", float),
        "edge": ("edge", float),
        "start": ("start", float),
        "speed": ("speed", float),
    },
    "flat": {"speed": ("speed", float)},
}
ROAD_CLASSES = {
    "paper": PaperRoad,
    "iso": ISO8608Road,
    "bump": CosineBump,
    "pothole": Pothole,
    "flat": FlatRoad,
}
RUN_KEYS = {
    "duration": 20.0,
    "force_limit": defaults.FORCE_LIMIT,
    "travel_limit": defaults.TRAVEL_LIMIT,
    "skip": None,  # the toolkit's scoring rule (defaults.scoring_skip)
    "formulation": None,  # the engine's own: the DAE (GGL) adaptive, the ODE fixed-step
}
CONTROLLER_KEYS = ("names", "sample_time", "design")
TOP_KEYS = ("description", "road", "run", "model", "controllers", "conditions")
#: Longest closed-loop run a scenario may ask for (s): its time histories must fit in memory.
MAX_DURATION = defaults.MAX_OUTPUT_POINTS * defaults.CLOSED_LOOP_OUTPUT_INTERVAL


class ScenarioError(ValueError):
    """A scenario file that cannot be used, and why."""


@dataclass
class Scenario:
    """A named experiment: which road, how long, which actuators and controllers."""

    name: str
    description: str
    road: Road
    duration: float = 20.0
    force_limit: float = defaults.FORCE_LIMIT
    travel_limit: float = defaults.TRAVEL_LIMIT
    skip: float | None = None  # None: the toolkit's scoring rule
    formulation: str | None = None  # None: the engine's own (ENGINE_FORMULATIONS)
    actuators: tuple[str, ...] = ("13", "23")
    controllers: tuple[str, ...] = ("passive", "skyhook", "lqr", "lqg", "hinf", "lq-preview", "mpc")
    sample_time: float | None = None
    source: Path | None = field(default=None, repr=False)
    conditions: dict = field(default_factory=dict)  # realism settings by name (settings.py)

    def conditions_for(self, base: Conditions) -> Conditions:
        """``base`` (REALISTIC or IDEAL) with this scenario's ``[conditions]`` settings."""
        try:
            return apply_settings(base, self.conditions)
        except ValueError as exc:
            raise ScenarioError(f"{self.name}: [conditions]: {exc}") from None

    def plan(
        self,
        *,
        road: Road | None = None,
        controllers=None,
        duration: float | None = None,
        sample_time: float | None = None,
        force_limit: float | None = None,
        travel_limit: float | None = None,
        label: str | None = None,
    ) -> RunPlan:
        """What to run: this scenario with the given overrides.

        Every argument that is not None replaces the scenario's value (the
        command line's options map onto these); the scoring window is the
        scenario's ``skip`` under the toolkit's rule
        (:func:`suspension.defaults.scoring_skip`).
        """
        duration = self.duration if duration is None else duration
        names = self.controllers if controllers is None else controllers
        sample_time = self.sample_time if sample_time is None else sample_time
        force_limit = self.force_limit if force_limit is None else force_limit
        travel_limit = self.travel_limit if travel_limit is None else travel_limit
        names = check_run_plan(names, duration, sample_time, force_limit, travel_limit)
        return RunPlan(
            label=label or (f"scenario {self.name}" if road is None else "custom road"),
            road=self.road if road is None else road,
            controllers=names,
            duration=float(duration),
            sample_time=sample_time,
            force_limit=float(force_limit),
            travel_limit=float(travel_limit),
            skip=_plan_skip(duration, self.skip),
            formulation=self.formulation,
            actuators=self.actuators,
        )

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        path = Path(path)
        data = tables.read_toml(path, "scenario", ScenarioError)
        return cls.from_dict(data, name=path.stem, source=path)

    @classmethod
    def from_dict(cls, data: dict, name: str = "scenario", source: Path | None = None) -> Scenario:
        """A scenario from the tables of a scenario file (every key and value checked)."""
        where = source.name if source else name
        tables.check_keys(data, TOP_KEYS, where, "top level", ScenarioError)
        road = road_from_table(data.get("road"), where)
        run = _run(data.get("run", {}), where)
        model = data.get("model", {})
        tables.check_keys(model, ("actuators",), where, "[model]", ScenarioError)
        from suspension.truck.model import ELEMENTS

        actuators = model.get("actuators", ("13", "23"))
        actuators = tables.distinct_names(
            actuators, "model.actuators", ELEMENTS, where, ScenarioError
        )
        ctrl = data.get("controllers", {})
        tables.check_keys(ctrl, CONTROLLER_KEYS, where, "[controllers]", ScenarioError)
        names = controller_names(
            ctrl.get("names", list(cls.controllers)),
            design_tables(ctrl, where, ScenarioError),
            "controllers.names",
            where,
            ScenarioError,
            folder=None if source is None else source.parent,
        )
        sample_time = ctrl.get("sample_time")
        if sample_time is not None:
            sample_time = tables.positive(
                sample_time, "controllers.sample_time", where, ScenarioError
            )
        description = tables.string(
            data.get("description", ""), "description", where, ScenarioError
        )
        conditions = conditions_table(data.get("conditions", {}), where)
        try:
            check_run_plan(
                names, run["duration"], sample_time, run["force_limit"], run["travel_limit"]
            )
        except PlanError as exc:
            key = {"sample_time": "controllers.sample_time", "controllers": "controllers.names"}
            raise ScenarioError(
                f"{where}: {key.get(exc.parameter, 'run.' + exc.parameter)}: {exc}"
            ) from None
        return cls(
            name=name,
            description=description,
            road=road,
            **run,
            actuators=actuators,
            controllers=names,
            sample_time=sample_time,
            source=source,
            conditions=conditions,
        )


def conditions_table(table, where: str) -> dict:
    """The ``[conditions]`` table as flat settings, each checked on the realistic loop."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: [conditions] must be a table of settings, got {table!r}")
    flat = {}
    for key, value in table.items():
        if key == "plant" and isinstance(value, dict):
            flat.update({f"{PLANT}{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    try:
        apply_settings(REALISTIC, flat)
    except ValueError as exc:
        raise ScenarioError(f"{where}: [conditions]: {exc}") from None
    return flat


def _plan_skip(duration: float, skip: float | None) -> float:
    """The scoring window of a plan; a scenario's own skip must fit an overridden duration."""
    try:
        return defaults.scoring_skip(duration, skip)
    except ValueError:
        raise PlanError(
            "duration",
            f"duration = {duration:g} s is not longer than the scenario's skip = {skip:g} s",
        ) from None


#: The reader of each value type of a road key.
_READERS = {float: tables.number, int: tables.integer, str: tables.string}


def check_skip(skip, duration: float, where: str, error: type[ValueError]) -> float:
    """``run.skip`` as a float if a number in [0, ``duration``): something is left to score."""
    if not (is_number(skip) and 0 <= skip < duration):
        raise error(
            f"{where}: run.skip must be a number in [0, run.duration = "
            f"{duration:g}) s, got {skip!r}"
        )
    return float(skip)


def road_from_table(table, where: str) -> Road:
    """The road of a scenario file's [road] table (``where`` names the file in errors)."""
    if not isinstance(table, dict) or "type" not in table:
        raise ScenarioError(
            f"{where}: a [road] table with a 'type' key is required (one of {sorted(ROAD_KEYS)})"
        )
    kind = tables.one_of(table["type"], "road.type", sorted(ROAD_KEYS), where, ScenarioError)
    allowed = ROAD_KEYS[kind]
    options = {k: v for k, v in table.items() if k != "type"}
    tables.check_keys(options, tuple(allowed), where, f"[road] of type {kind!r}", ScenarioError)
    kwargs = {
        allowed[k][0]: _READERS[allowed[k][1]](v, f"road.{k}", where, ScenarioError)
        for k, v in options.items()
    }
    try:
        return ROAD_CLASSES[kind](**kwargs)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"{where}: [road]: {exc}") from None


def _run(table, where: str) -> dict:
    """The [run] table's values, defaults filled in, as Scenario fields."""
    tables.check_keys(table, tuple(RUN_KEYS), where, "[run]", ScenarioError)
    values = {**RUN_KEYS, **table}
    for key in ("duration", "force_limit", "travel_limit"):
        values[key] = tables.positive(values[key], f"run.{key}", where, ScenarioError)
    if values["duration"] > MAX_DURATION:
        raise ScenarioError(
            f"{where}: run.duration = {values['duration']:g} s is longer than "
            f"the {MAX_DURATION:g} s a run may last (its time histories at "
            f"{1 / defaults.CLOSED_LOOP_OUTPUT_INTERVAL:g} Hz must fit in memory)"
        )
    # an explicit skip must leave something to score; the default follows the scoring rule
    if "skip" in table:
        values["skip"] = check_skip(table["skip"], values["duration"], where, ScenarioError)
    from suspension import FORMULATIONS

    if values["formulation"] is not None:
        values["formulation"] = tables.one_of(
            values["formulation"], "run.formulation", sorted(FORMULATIONS), where, ScenarioError
        )
    return values


def available() -> list[str]:
    """Names of the shipped scenarios."""
    return tables.shipped(LIBRARY)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (e.g. ``"iso-c-20"``) or any scenario file by path."""
    data, path = tables.load_table_file(name_or_path, LIBRARY, "scenario", ScenarioError)
    return Scenario.from_dict(data, name=path.stem, source=path)


def scenario_tables(scenario) -> dict:
    """The tables of a scenario's file, as read (what a study's runs are built from)."""
    if scenario.source is None:
        raise ScenarioError(f"scenario {scenario.name!r} has no file to read")
    return tables.read_toml(scenario.source, "scenario", ScenarioError)
