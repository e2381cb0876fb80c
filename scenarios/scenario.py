"""Named scenarios: road, speed, duration, actuators and controller settings as TOML files.

The files shipped with the toolkit live in ``scenarios/library/``; any other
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
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .roads import CosineBump, FlatRoad, ISO8608Road, PaperRoad, Pothole, Road

LIBRARY = Path(__file__).with_name("library")
DEFAULT_SCENARIO = "iso-c-20"

#: Road types and the keys each takes (besides ``type``), mapped to constructor arguments.
ROAD_KEYS = {
    "paper": {"speed": "speed", "sample_interval": "sample_interval", "unit": "unit",
              "envelope_rate": "envelope_rate", "reference_speed": "reference_speed"},
    "iso": {"class": "road_class", "speed": "speed", "length": "length", "seed": "seed",
            "n_waves": "n_waves", "taper": "taper"},
    "bump": {"height": "height", "length": "length", "start": "start", "speed": "speed"},
    "pothole": {"depth": "depth", "length": "length", "edge": "edge", "start": "start",
                "speed": "speed"},
    "flat": {"speed": "speed"},
}
_ROAD_CLASSES = {"paper": PaperRoad, "iso": ISO8608Road, "bump": CosineBump,
                 "pothole": Pothole, "flat": FlatRoad}
RUN_KEYS = {"duration": 20.0, "force_limit": 30e3, "travel_limit": 0.1, "skip": 2.0,
            "formulation": "ggl"}
CONTROLLER_KEYS = ("names", "sample_time")
TOP_KEYS = ("description", "road", "run", "model", "controllers")


class ScenarioError(ValueError):
    """A scenario file that cannot be used, and why."""


@dataclass
class Scenario:
    """A named experiment: which road, how long, which actuators and controllers."""

    name: str
    description: str
    road: Road
    duration: float = 20.0
    force_limit: float = 30e3
    travel_limit: float = 0.1
    skip: float = 2.0
    formulation: str = "ggl"
    actuators: tuple[str, ...] = ("13", "23")
    controllers: tuple[str, ...] = ("passive", "skyhook", "lqr", "lqg", "hinf", "mpc")
    sample_time: float | None = None
    source: Path | None = field(default=None, repr=False)

    @classmethod
    def from_file(cls, path: str | Path) -> "Scenario":
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ScenarioError(f"scenario file {str(path)!r} does not exist") from None
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path.name}: not valid TOML: {exc}") from None
        return cls.from_dict(data, name=path.stem, source=path)

    @classmethod
    def from_dict(cls, data: dict, name: str = "scenario",
                  source: Path | None = None) -> "Scenario":
        where = source.name if source else name
        _only(data, TOP_KEYS, where, "top level")
        road_table = data.get("road")
        if not isinstance(road_table, dict) or "type" not in road_table:
            raise ScenarioError(f"{where}: a [road] table with a 'type' key is required "
                                f"(one of {sorted(ROAD_KEYS)})")
        kind = road_table["type"]
        if kind not in ROAD_KEYS:
            raise ScenarioError(f"{where}: road.type must be one of {sorted(ROAD_KEYS)}, "
                                f"got {kind!r}")
        allowed = ROAD_KEYS[kind]
        _only({k: v for k, v in road_table.items() if k != "type"}, tuple(allowed), where,
              f"[road] of type {kind!r}")
        kwargs = {allowed[k]: v for k, v in road_table.items() if k != "type"}
        try:
            road = _ROAD_CLASSES[kind](**kwargs)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{where}: [road]: {exc}") from None
        run = data.get("run", {})
        _only(run, tuple(RUN_KEYS), where, "[run]")
        values = {**RUN_KEYS, **run}
        for key in ("duration", "force_limit", "travel_limit"):
            _positive(values[key], f"run.{key}", where)
        if not (isinstance(values["skip"], (int, float)) and 0 <= values["skip"]
                < values["duration"]):
            raise ScenarioError(f"{where}: run.skip must be in [0, run.duration), got "
                                f"{values['skip']!r}")
        from suspension import FORMULATIONS
        if values["formulation"] not in FORMULATIONS:
            raise ScenarioError(f"{where}: run.formulation must be one of "
                                f"{sorted(FORMULATIONS)}, got {values['formulation']!r}")
        model = data.get("model", {})
        _only(model, ("actuators",), where, "[model]")
        actuators = tuple(str(a) for a in model.get("actuators", ("13", "23")))
        from suspension.model import ELEMENTS
        bad = [a for a in actuators if a not in ELEMENTS]
        if bad or not actuators:
            raise ScenarioError(f"{where}: model.actuators must name force elements from "
                                f"{ELEMENTS}, got {list(actuators)}")
        ctrl = data.get("controllers", {})
        _only(ctrl, CONTROLLER_KEYS, where, "[controllers]")
        from controllers import CONTROLLERS
        names = tuple(ctrl.get("names", cls.controllers))
        unknown = [n for n in names if n not in CONTROLLERS]
        if unknown or not names:
            raise ScenarioError(f"{where}: controllers.names must be some of {CONTROLLERS}, "
                                f"got {list(names)}")
        sample_time = ctrl.get("sample_time")
        if sample_time is not None:
            _positive(sample_time, "controllers.sample_time", where)
        description = data.get("description", "")
        if not isinstance(description, str):
            raise ScenarioError(f"{where}: description must be a string")
        return cls(name=name, description=description, road=road,
                   duration=float(values["duration"]), force_limit=float(values["force_limit"]),
                   travel_limit=float(values["travel_limit"]), skip=float(values["skip"]),
                   formulation=values["formulation"], actuators=actuators,
                   controllers=names, sample_time=sample_time, source=source)


def _only(table, allowed, where: str, what: str) -> None:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: {what} must be a table")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown} in {what}; allowed are "
                            f"{sorted(allowed)}")


def _positive(value, key: str, where: str) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0):
        raise ScenarioError(f"{where}: {key} must be a finite number > 0, got {value!r}")


def available() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in LIBRARY.glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (e.g. ``"iso-c-20"``) or any scenario file by path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        return Scenario.from_file(candidate)
    path = LIBRARY / f"{name_or_path}.toml"
    if not path.exists():
        raise ScenarioError(f"unknown scenario {str(name_or_path)!r}; shipped are "
                            f"{', '.join(available())}, or give a path to a .toml file")
    return Scenario.from_file(path)
