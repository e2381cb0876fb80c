"""One run of a study, as a worker process does it.

A worker builds each truck and each controller once (they are kept for the
worker's life, keyed by what they are made of) and runs the closed loop of
one task: a point of the study and a controller.  A failing run becomes a
row with its error, never an exception that stops the study.
"""

from __future__ import annotations

import json
import math
import threading
import time
import traceback
import warnings

from controllers import DESIGNS, get_design
from controllers.design_range import OutsideDesignRangeWarning
from scenarios.experiments.scenario_file import Scenario, road_from_table
from scenarios.loop import DesignCache, conditions_for, design_and_run
from scenarios.loop.settings import apply_settings
from suspension import TruckModel, TruckParameters, defaults
from suspension.lru import LeastRecentlyUsed
from suspension.metrics import ImplausibleResultWarning, RideScorecard
from suspension.truck.payload import load_inertia, with_payload
from suspension.validation import check_positive

#: Scorecard fields every row carries (NaN in a failed run's row).
SCORE_FIELDS = tuple(RideScorecard.__dataclass_fields__)


def truck_parameters(point: dict) -> TruckParameters:
    """The truck's parameters at a point: ``truck.*`` axes over the paper's values.

    The payload rule is :mod:`suspension.truck.payload`'s.  ``truck.payload`` (kg, in
    :data:`~suspension.truck.payload.PAYLOAD_RANGE`) sets m7 and I7 (the same radius
    of gyration as the paper's load); ``truck.levelled`` (default true) says
    whether the pneumatic springs level it (the equilibrium re-solved at the
    design height) or keep the empty truck's forces (the truck sinks).
    ``truck.load_mass`` is the older axis: the same inertia rule, levelled,
    any positive mass.  Other ``truck.*`` axes are applied first.
    """
    changes = {k.split(".", 1)[1]: v for k, v in point.items() if k.startswith("truck.")}
    load_mass, mass = changes.pop("load_mass", None), changes.pop("payload", None)
    levelled = changes.pop("levelled", True)
    if load_mass is not None:
        check_positive("truck.load_mass", load_mass, "kg")
    if load_mass is not None and mass is not None:
        raise ValueError("give truck.payload or truck.load_mass, not both")
    if load_mass is not None:
        m7 = float(load_mass)
        changes.setdefault("m7", m7)
        changes.setdefault("I7", load_inertia(m7))
    base = TruckParameters().replace(**changes)
    if mass is None and levelled is True:
        return base
    return with_payload(base, base.m7 if mass is None else mass, levelled=levelled)


#: Trucks, roads and controllers a worker has built, per thread: controllers carry state
#: (filters, estimates), and roads CasADi functions, not to be shared by runs in different
#: threads.
_LOCAL = threading.local()
#: Trucks and roads a worker keeps, the least recently used going first.
_MAX_CACHED = 256
#: Designs a worker keeps: a study's points × controllers (1 000 runs of the Monte Carlo
#: study have about 80 designs); a controller is a few matrices.
_MAX_DESIGNS = 512


def _cached(key: tuple, make):
    cache = _LOCAL.__dict__.setdefault("cache", LeastRecentlyUsed(_MAX_CACHED))
    return cache.get_or_make(key, make)


def _model(parameters: TruckParameters, actuators: tuple[str, ...]) -> TruckModel:
    return _cached(
        ("model", parameters, actuators), lambda: TruckModel(parameters, actuators=actuators)
    )


def _road(table: dict, where: str):
    """The road of a [road] table, built once per worker thread: its height function, a
    CasADi expression of every wave, costs about as much as a 10 s closed loop, and the
    runs of a study share their roads (every controller, payload and setting at a seed)."""
    text = json.dumps(table, sort_keys=True)
    return _cached(("road", text), lambda: road_from_table(json.loads(text), where))


def _designs() -> DesignCache:
    """This thread's designs, reused by its runs where the design allows it."""
    return _LOCAL.__dict__.setdefault("designs", DesignCache(_MAX_DESIGNS))


def build(task: dict):
    """(scenario, road, model, the run's design and run settings) of a task."""
    # a path a case leaves alone is None: the scenario's value
    point = {k: v for k, v in task["point"].items() if v is not None}
    name = task["controller"]
    if task.get("design") is not None:  # a design of the user's, shipped with its task
        DESIGNS[name] = task["design"]
    base = task["scenario"]
    scenario = Scenario.from_dict(base["data"], name=base["name"])
    road_axes = {k.split(".", 1)[1]: v for k, v in point.items() if k.startswith("road.")}
    # the scenario's road with the point's values (the scenario has checked its table)
    table = {**base["data"]["road"], **road_axes}
    road = _road(table, base["name"])
    model = _model(truck_parameters(point), scenario.actuators)
    weights = get_design(name).default_weights(conditions_for(task["run"].get("mode", "realistic")))
    changes = {k.split(".", 1)[1]: v for k, v in point.items() if k.startswith(name + ".")}
    if changes:
        weights = weights.replace(**changes)
    run = task["run"]
    duration = run.get("duration", scenario.duration)
    settings = dict(
        seed=int(point.get("road.seed", 0)),
        weights=weights,
        sample_time=run.get("sample_time", scenario.sample_time),
        force_limit=point.get("run.force_limit", run.get("force_limit", scenario.force_limit)),
        engine=run.get("engine", "fixed-step"),
        travel_limit=point.get("run.travel_limit", run.get("travel_limit", scenario.travel_limit)),
        skip=defaults.scoring_skip(duration, run.get("skip", scenario.skip)),
    )
    return scenario, road, model, duration, settings


def conditions_of(task: dict, scenario: Scenario):
    """The task's conditions: its mode, the scenario's [conditions], then the point's
    ``conditions.<setting>`` and ``plant.<…>`` axes (:mod:`scenarios.loop.settings`)."""
    base = scenario.conditions_for(conditions_for(task["run"].get("mode", "realistic")))
    chosen = {}
    for path, value in task["point"].items():
        if value is None:  # a path this case leaves alone
            continue
        head, _, tail = path.partition(".")
        if head == "conditions":
            chosen[tail] = value
        elif head == "plant":
            chosen[path] = value
    return apply_settings(base, chosen)


def run_task(task: dict) -> dict:
    """The result row of one task: the point, the controller, every score, or the error."""
    tic = time.perf_counter()
    row = {"key": task["key"], **task["point"], "controller": task["controller"]}
    # a worker's warnings go into its row (the study relays each once, as one line),
    # never raw onto a worker's stderr, with file and line, into the progress bar
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # recorded in the row instead (outside_design_range, implausible), not per run
        warnings.simplefilter("ignore", OutsideDesignRangeWarning)
        warnings.simplefilter("ignore", ImplausibleResultWarning)
        _run_into(row, task)
    row["warnings"] = "\n".join(
        dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught)
    )
    row["wall_s"] = time.perf_counter() - tic
    return row


def _run_into(row: dict, task: dict) -> None:
    """Run the task; its scores, or its error, into ``row``."""
    try:
        scenario, road, model, duration, settings = build(task)
        conditions = conditions_of(task, scenario)
        result = design_and_run(
            task["controller"], model, road, duration, conditions, designs=_designs(), **settings
        )
        row.update(result.scorecard.as_dict())
        if task.get("histories"):  # on request: the run's time histories, beside its row
            from scenarios.experiments.run_histories import write_histories

            write_histories({task["controller"]: result}, task["histories"])
        row["mode"] = result.conditions.get("mode", "")
        misses = result.solve_times.get("deadline_misses")
        measured = result.solve_times.get("wall_clock_misses")
        row.update(
            saturated_fraction=result.saturated_fraction,
            fallback_steps=len(result.events),
            # updates past the deadline, for controllers that time theirs (NaN: none): by the
            # clock that decided the run (modelled by default), and as measured
            deadline_misses=math.nan if misses is None else float(misses),
            wall_clock_misses=math.nan if measured is None else float(measured),
            infeasible=result.infeasible or "",
            outside_design_range="; ".join(result.conditions.get("outside_design_range") or ()),
            implausible="; ".join(result.implausible),
            solve_p99_s=result.solve_times.get("p99", math.nan),
            error="",
        )
    except Exception as exc:  # a failing run is recorded, the study goes on
        row.update({k: math.nan for k in SCORE_FIELDS})
        row.update(
            saturated_fraction=math.nan,
            fallback_steps=0,
            deadline_misses=math.nan,
            wall_clock_misses=math.nan,
            infeasible="",
            outside_design_range="",
            implausible="",
            solve_p99_s=math.nan,
            mode="",
            error=f"{type(exc).__name__}: {exc}"[:2000],
        )
        row["traceback"] = traceback.format_exc(limit=5)[-4000:]
