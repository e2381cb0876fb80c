"""The tuner: Optuna's seeded TPE sampler over ride-cost weights, each trial a small study.

Every trial designs the controller with the trial's weights and runs it on
the nonlinear closed loop (fixed-step engine, realistic or ideal) on each
training seed — the road realisation and the sensor noise; the objective is
the mean a_w.  The constraints are measured on the same runs, as Optuna's
constrained TPE expects them (``Trial.set_constraint``: ≤ 0 is feasible): a
violating trial is never the best, and the sampler learns where the feasible
weights are.  The first trial is the design's default weights (where the
search ranges hold them), so the best is never worse on the training seeds.
The best feasible weights are then run, with the default beside them, on
held-out seeds the tuner never saw.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import optuna

from controllers import RideWeights, get_design
from controllers.registry import weight_fields
from scenarios.experiments.scenario_file import (
    Scenario,
    load_scenario,
    road_from_table,
    scenario_tables,
)
from scenarios.loop import DesignCache, conditions_for, design_and_run
from scenarios.tune.spec import TuneSpec
from suspension import TruckModel, defaults
from suspension.metrics import ImplausibleResultWarning

#: What a run reports to the tuner, from its scorecard.
METRICS = (
    "a_w",
    "tyre_load_rms_rear",
    "tyre_load_rms_front",
    "travel_peak",
    "force_rms",
    "lift_off",
    "infeasible",
)


@dataclass
class TuneResult:
    """A finished tune.

    Attributes
    ----------
    spec : TuneSpec
    weights : RideWeights or None
        The best feasible weights (None: no trial was feasible).
    history : list of dict
        One row per trial: number, the weights tried, the training metrics,
        the constraint values (<= 0 feasible), feasible.
    passive : dict
        Passive metrics on the training seeds (the tyre-load reference).
    held_out : dict
        ``{"default": metrics, "tuned": metrics, "passive": metrics}`` on the test seeds.
    """

    spec: TuneSpec
    weights: RideWeights | None
    history: list[dict] = field(default_factory=list)
    passive: dict = field(default_factory=dict)
    held_out: dict = field(default_factory=dict)

    def toml(self) -> str:
        """The tuned design as a design file (:mod:`scenarios.experiments.design_files`):
        ``compare --controllers``, scenario and study files take it as it is."""
        if self.weights is None:
            return "# no feasible trial: nothing tuned\n"
        from suspension import __version__

        spec, w = self.spec, self.weights
        held = self.held_out.get("tuned", {}).get("a_w")
        lines = [
            f"# truck-suspension tune {spec.name}: best feasible of {len(self.history)} trials"
            + ("" if held is None else f", held-out a_w {held:.4f}"),
            f'toolkit_version = "{__version__}"',
            f"description = {_quoted(f'{spec.controller} tuned on {spec.scenario} ({spec.mode})')}",
            "",
            "[[controllers.design]]",
            f"name = {_quoted(spec.controller + '-tuned')}",
            f"design = {_quoted(spec.design_source or spec.controller)}",
            "weights = { " + ", ".join(f"{k} = {getattr(w, k)!r}" for k in weight_fields(w)) + " }",
            "# the searched weights as study axes (a study file's [axes] table):",
        ]
        lines += [f'# "{spec.controller}.{k}" = [{getattr(w, k)!r}]' for k in spec.search]
        return "\n".join(lines) + "\n"


def _quoted(text: str) -> str:
    """``text`` as a TOML basic string."""
    return json.dumps(text, ensure_ascii=False)


def _metrics(runs) -> dict:
    """Means over seeds (peak travel, lift-off and infeasibility: the worst seed)."""
    runs = list(runs)
    sc = [r.scorecard for r in runs]
    mean = lambda key: float(np.mean([getattr(s, key) for s in sc]))
    return {
        "a_w": mean("a_w"),
        "tyre_load_rms_rear": mean("tyre_load_rms_rear"),
        "tyre_load_rms_front": mean("tyre_load_rms_front"),
        "travel_peak": float(max(max(s.travel_peak_rear, s.travel_peak_front) for s in sc)),
        "force_rms": mean("actuator_rms"),
        "lift_off": bool(any(s.lift_off for s in sc)),
        # a loop that diverged or is held by the saturation: never a tuner's answer
        "infeasible": bool(any(r.infeasible for r in runs)),
    }


#: What a trial whose design or run failed reports: every constraint violated.
_FAILED = {**{k: math.inf for k in METRICS}, "lift_off": True, "infeasible": True}


class _Runner:
    """Closed loops of one tune: the truck built once, a road per seed."""

    def __init__(self, spec: TuneSpec) -> None:
        self.spec = spec
        scenario: Scenario = load_scenario(spec.scenario)
        self.model = TruckModel(actuators=scenario.actuators)
        self.table = scenario_tables(scenario)["road"]
        # the mode, then the scenario's own [conditions] (a tune for a loop of its own)
        self.conditions = scenario.conditions_for(conditions_for(spec.mode))
        self.designs = DesignCache()
        self.scenario = scenario

    def road(self, seed: int):
        return road_from_table({**self.table, "seed": seed}, self.spec.scenario)

    def run_on(self, scenario_name: str, name: str, weights) -> dict:
        """One run of ``name`` on another scenario (seed 0, its own duration and road)."""
        scenario = load_scenario(scenario_name)
        plan = scenario.plan()
        return _metrics([self._loop(name, scenario.road, plan.duration, 0, weights, plan.skip)])

    def run(self, name: str, weights: RideWeights | None, seeds) -> dict:
        skip = defaults.scoring_skip(self.spec.duration, None)
        return _metrics(
            [self._loop(name, self.road(s), self.spec.duration, s, weights, skip) for s in seeds]
        )

    def _loop(self, name, road, duration, seed, weights, skip):
        """One closed loop of the tune, on the fixed-step engine."""
        with warnings.catch_warnings():  # its travel and tyres are the tune's constraints
            warnings.simplefilter("ignore", ImplausibleResultWarning)
            return design_and_run(
                name,
                self.model,
                road,
                duration,
                self.conditions,
                seed=seed,
                weights=weights,
                sample_time=self.scenario.sample_time,
                # the designs that see the road only through its class and speed: one build
                designs=self.designs,
                engine="fixed-step",
                skip=skip,
            )


def constraint_values(metrics: dict, passive: dict, constraints: dict) -> list[float]:
    """Each constraint as a number, <= 0 when it holds (Optuna's convention)."""
    out = []
    if "tyre_load_increase" in constraints:
        factor = 1 + constraints["tyre_load_increase"]
        for wheel in ("tyre_load_rms_rear", "tyre_load_rms_front"):
            out.append(metrics[wheel] / (passive[wheel] * factor) - 1)
    if "travel_limit" in constraints:
        out.append(metrics["travel_peak"] / constraints["travel_limit"] - 1)
    if "force_rms" in constraints:
        out.append(metrics["force_rms"] / max(constraints["force_rms"], 1e-9) - 1)
    if constraints.get("lift_off") is False:
        out.append(1.0 if metrics["lift_off"] else -1.0)
    if "infeasible" in metrics:  # always holds where it is measured
        out.append(1.0 if metrics["infeasible"] else -1.0)
    return out


def tune(spec: TuneSpec, progress=None) -> TuneResult:
    """Search ``spec``'s weights (see the module docstring); reproducible for a seed.

    ``progress``, if given, is called with each finished trial's history row.
    """
    runner = _Runner(spec)
    base = get_design(spec.controller).default_weights(runner.conditions)
    passive = runner.run("passive", None, spec.train_seeds)
    elsewhere = {s: runner.run_on(s, "passive", None) for s in spec.also_hold_on}
    history: list[dict] = []

    def also_holds(weights) -> list[float]:
        """The constraints on the ``also_hold_on`` scenarios (all of them <= 0 to hold);
        ``weights`` None: a design that failed, every one violated."""
        out = []
        for s, reference in elsewhere.items():
            rules = {k: v for k, v in spec.constraints.items() if k != "force_rms"}
            if reference["lift_off"]:  # the passive truck lifts a wheel there
                rules.pop("lift_off", None)
            metrics = _FAILED if weights is None else runner.run_on(s, spec.controller, weights)
            out += constraint_values(metrics, reference, rules)
        return out

    def objective(trial: optuna.Trial) -> float:
        values = {
            k: trial.suggest_float(k, r.low, r.high, log=r.log) for k, r in spec.search.items()
        }
        weights = base.replace(**values)
        try:
            metrics = runner.run(spec.controller, weights, spec.train_seeds)
            cons = constraint_values(metrics, passive, spec.constraints) + also_holds(weights)
        except (RuntimeError, ValueError):  # a design that fails: infeasible, not fatal
            metrics = dict(_FAILED)
            cons = constraint_values(metrics, passive, spec.constraints) + also_holds(None)
        for i, value in enumerate(cons):  # constrained TPE: <= 0 is feasible
            trial.set_constraint(f"c{i}", value)
        row = {"trial": trial.number, **values, **metrics, "constraints": cons}
        row["feasible"] = bool(all(c <= 0 for c in cons) and math.isfinite(metrics["a_w"]))
        history.append(row)
        if progress is not None:
            progress(row)
        return metrics["a_w"] if math.isfinite(metrics["a_w"]) else 1e6

    sampler = optuna.samplers.TPESampler(seed=spec.seed)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    start = {k: getattr(base, k) for k in spec.search}
    if all(r.low <= start[k] <= r.high for k, r in spec.search.items()):
        # the first trial is the design's default: a tune never ends worse than it
        study.enqueue_trial(start)
    study.optimize(objective, n_trials=spec.trials)
    feasible = [r for r in history if r["feasible"]]
    best = min(feasible, key=lambda r: r["a_w"]) if feasible else None
    weights = None if best is None else base.replace(**{k: best[k] for k in spec.search})
    result = TuneResult(spec, weights, history, passive)
    test = spec.test_seeds
    result.held_out = {
        "passive": runner.run("passive", None, test),
        "default": runner.run(spec.controller, base, test),
    }
    if weights is not None:
        result.held_out["tuned"] = runner.run(spec.controller, weights, test)
    for metrics in result.held_out.values():
        metrics["constraints"] = constraint_values(
            metrics, result.held_out["passive"], spec.constraints
        )
        metrics["feasible"] = all(c <= 0 for c in metrics["constraints"])
    for key, w in (("default", base), ("tuned", weights)):
        if elsewhere and key in result.held_out:
            result.held_out[key]["holds_elsewhere"] = all(c <= 0 for c in also_holds(w))
    return result


def plot_history(result: TuneResult, path=None):
    """Trial history: a_w of every trial (feasible filled), the best feasible so far."""
    from suspension.plot_style import finish, new_figure, style_axes

    fig, ax = new_figure(path or None, nrows=1, ncols=1, figsize=(8, 4.5))
    rows = result.history
    n = [r["trial"] for r in rows]
    a_w = [r["a_w"] for r in rows]
    ok = [r["feasible"] for r in rows]
    ax.scatter([x for x, f in zip(n, ok) if f], [y for y, f in zip(a_w, ok) if f], label="feasible")
    ax.scatter(
        [x for x, f in zip(n, ok) if not f],
        [y for y, f in zip(a_w, ok) if not f],
        marker="x",
        color="C3",
        label="violates a constraint",
    )
    best, line = math.inf, []
    for y, f in zip(a_w, ok):
        best = min(best, y) if f else best
        line.append(best if math.isfinite(best) else np.nan)
    ax.step(n, line, where="post", color="C2", label="best feasible")
    ax.set_xlabel("trial")
    ax.set_ylabel("mean a_w on the training seeds [m/s²]")
    ax.set_title(f"tune {result.spec.name}: {result.spec.controller}")
    style_axes(ax)
    return finish(fig, path or None)
