"""What a tune is: a controller, the weights to search, the constraints, the seeds.

A tune file (TOML), e.g. ``scenarios/library/tunes/lqr-iso-c.toml``::

    description = "LQR weights on ISO C at 20 m/s, realistic loop"
    scenario = "iso-c-20"
    controller = "lqr"          # or a design of yours: "mypkg.mymodule:MyDesign"
    mode = "realistic"          # or "ideal"
    duration = 6.0              # s per closed loop (fixed-step engine)
    train_seeds = [0, 1, 2]     # road and sensor seeds the tuner sees
    test_seeds = [100, 101, 102, 103, 104]   # held out: the report only
    trials = 24
    seed = 0                    # of the TPE sampler: the same seed, the same tune
    also_hold_on = ["large-bump"]   # scenarios where the constraints must hold too
    [search]                    # RideWeights fields: {low, high[, log]}
    comfort = { low = 1.0, high = 100.0, log = true }
    effort = { low = 0.05, high = 5.0, log = true }
    [constraints]
    tyre_load_increase = 0.10   # tyre-load RMS <= passive's x (1 + 0.10), each wheel
    travel_limit = 0.1          # peak suspension travel <= 0.1 m
    force_rms = 8000.0          # actuator RMS force <= 8 kN
    lift_off = false            # no wheel may leave the road

On an ``also_hold_on`` scenario (one run, seed 0, its own duration) the
tyre-load, travel and feasibility constraints hold against that scenario's
passive run, and no lift-off where the passive truck keeps its wheels on the
road; the force budget is the training road's (a faster road needs more force).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from controllers import design_names, get_design
from controllers.design_sources import DesignSourceError, find_design, is_import_path
from controllers.registry import default_sample_time
from scenarios import toml_tables as tables
from scenarios.experiments.scenario_file import DEFAULT_SCENARIO, ScenarioError, load_scenario
from scenarios.loop import MODES, conditions_for
from scenarios.loop.runner import samples_per_period

#: Where the shipped tune files live.
TUNE_LIBRARY = Path(__file__).resolve().parents[1] / "library" / "tunes"
_TOP_KEYS = (
    "description",
    "scenario",
    "controller",
    "mode",
    "duration",
    "train_seeds",
    "test_seeds",
    "trials",
    "seed",
    "search",
    "constraints",
    "also_hold_on",
)
_CONSTRAINT_KEYS = ("tyre_load_increase", "travel_limit", "force_rms", "lift_off")
#: Most closed loops one tune may run.
MAX_RUNS = 20_000


class TuneError(ValueError):
    """A tune file or specification that cannot be run, and why."""


@dataclass(frozen=True)
class Range:
    """The range one weight is searched over."""

    low: float
    high: float
    log: bool = False


@dataclass
class TuneSpec:
    """A tune: see the module docstring for the meaning of each field."""

    name: str
    scenario: str = DEFAULT_SCENARIO
    controller: str = "lqr"
    mode: str = "realistic"
    duration: float = 6.0
    train_seeds: tuple[int, ...] = (0, 1, 2)
    test_seeds: tuple[int, ...] = (100, 101, 102, 103, 104)
    trials: int = 24
    seed: int = 0
    search: dict[str, Range] = field(default_factory=dict)
    constraints: dict = field(default_factory=dict)
    description: str = ""
    also_hold_on: tuple[str, ...] = ()
    #: How the tuned design file names the design (its name, or its module:attribute).
    design_source: str = ""


def _search(table, controller: str, where: str) -> dict[str, Range]:
    if not isinstance(table, dict) or not table:
        raise TuneError(f"{where}: a [search] table with at least one weight is required")
    out = {}
    tunable = get_design(controller).tunable
    for name, spec in table.items():
        if name not in tunable:
            raise TuneError(
                f"{where}: search.{name} is not a weight {controller} may tune; "
                f"choose from {list(tunable)}"
            )
        if not isinstance(spec, dict) or not {"low", "high"} <= set(spec) <= {"low", "high", "log"}:
            raise TuneError(f"{where}: search.{name} must be {{low, high[, log]}}, got {spec!r}")
        log = spec.get("log", False)
        # a log range needs low > 0, not only >= 0 (the message said ">= 0" for either)
        zero = not (isinstance(log, bool) and log)
        lo = tables.positive(spec["low"], f"search.{name}.low", where, TuneError, allow_zero=zero)
        hi = tables.positive(spec["high"], f"search.{name}.high", where, TuneError)
        if not isinstance(log, bool) or lo >= hi or (log and lo <= 0):
            raise TuneError(
                f"{where}: search.{name}: need low < high (low > 0 with log = true) and log "
                f"true or false, got {spec!r}"
            )
        try:  # the ends must be weights the design accepts
            get_design(controller).weights.replace(**{name: lo}).replace(**{name: hi})
        except ValueError as exc:
            raise TuneError(f"{where}: search.{name}: {exc}") from None
        out[name] = Range(lo, hi, log)
    return out


def _constraints(table, where: str) -> dict:
    tables.check_keys(table, _CONSTRAINT_KEYS, where, "[constraints]", TuneError)
    out = {}
    for key in ("tyre_load_increase", "travel_limit", "force_rms"):
        if key in table:
            key_in_file = f"constraints.{key}"
            out[key] = tables.positive(table[key], key_in_file, where, TuneError, allow_zero=True)
    if "lift_off" in table:
        out["lift_off"] = tables.boolean(
            table["lift_off"], "constraints.lift_off", where, TuneError
        )
    return out


def tune_from_dict(data: dict, name: str = "tune", where: str = "tune") -> TuneSpec:
    """A :class:`TuneSpec` from the tables of a tune file, every key and value checked."""
    tables.check_keys(data, _TOP_KEYS, where, "top level", TuneError)
    scenario = data.get("scenario", DEFAULT_SCENARIO)
    try:
        load_scenario(scenario)
    except (ScenarioError, TypeError) as exc:
        raise TuneError(f"{where}: scenario: {exc}") from None
    source = data.get("controller", "lqr")
    controller = _tunable_design(source, where)
    mode = tables.one_of(data.get("mode", "realistic"), "mode", MODES, where, TuneError)
    trials = tables.integer(data.get("trials", 24), "trials", where, TuneError, low=1)
    seed = tables.integer(data.get("seed", 0), "seed", where, TuneError, low=0)
    train = data.get("train_seeds", [0, 1, 2])
    train = tables.distinct_integers(train, "train_seeds", where, TuneError)
    test = data.get("test_seeds", [100, 101, 102, 103, 104])
    test = tables.distinct_integers(test, "test_seeds", where, TuneError)
    if set(train) & set(test):
        raise TuneError(f"{where}: test_seeds must be held out: {sorted(set(train) & set(test))}")
    if trials * len(train) > MAX_RUNS:
        raise TuneError(f"{where}: trials x train_seeds is more than {MAX_RUNS} closed loops")
    duration = tables.positive(data.get("duration", 6.0), "duration", where, TuneError)
    period = default_sample_time(controller, conditions_for(mode))
    try:  # a run too short for one sample, said before any trial
        samples_per_period(duration, period, who=repr(controller))
    except ValueError as exc:
        raise TuneError(f"{where}: duration: {str(exc).replace('t_end', 'duration')}") from None
    return TuneSpec(
        name=name,
        scenario=scenario,
        controller=controller,
        design_source=source.strip() if is_import_path(source) else controller,
        mode=mode,
        duration=duration,
        train_seeds=train,
        test_seeds=test,
        trials=trials,
        seed=seed,
        search=_search(data.get("search"), controller, where),
        constraints=_constraints(data.get("constraints", {}), where),
        description=tables.string(data.get("description", ""), "description", where, TuneError),
        also_hold_on=_also_hold_on(data.get("also_hold_on", []), where),
    )


def _tunable_design(source, where: str) -> str:
    """The registered name of the design a tune file's ``controller`` names, if it has
    weights a tuner may vary: a built-in name, an entry point or ``module:attribute``."""
    tunable = [n for n in design_names() if get_design(n).tunable]
    try:
        design = find_design(source)
    except DesignSourceError as exc:
        raise TuneError(f"{where}: controller: {exc}") from None
    if not design.tunable:
        raise TuneError(
            f"{where}: controller {design.name!r} declares no weights a tuner may vary; "
            f"tunable are {tunable} (a design of yours declares them: register_design(..., "
            "weights=..., tunable=...), or a Controller subclass's default_weights and "
            "tunable_weights)"
        )
    return design.name


def _also_hold_on(names, where: str) -> tuple[str, ...]:
    """The scenario names of ``also_hold_on``, each one that loads."""
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TuneError(f"{where}: also_hold_on must be a list of scenario names, got {names!r}")
    for n in names:
        try:
            load_scenario(n)
        except (ScenarioError, TypeError) as exc:
            raise TuneError(f"{where}: also_hold_on: {exc}") from None
    if len(set(names)) != len(names):
        raise TuneError(f"{where}: also_hold_on names a scenario twice: {names}")
    return tuple(names)


def load_tune(name_or_path: str | Path) -> TuneSpec:
    """A shipped tune by name (e.g. ``"lqr-iso-c"``) or any tune file by path."""
    data, path = tables.load_table_file(name_or_path, TUNE_LIBRARY, "tune", TuneError)
    return tune_from_dict(data, path.stem, where=path.name)
