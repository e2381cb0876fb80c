"""The tuner (scenarios/tune/tuner.py): reproducible for a seed, violating trials rejected,
held-out seeds reported.
"""

import dataclasses
import math

import pytest
from tune_files import SMALL_TUNE

from controllers import get_design
from scenarios.loop import IDEAL
from scenarios.tune import constraint_values, load_tune, tune, tune_from_dict
from scenarios.tune.spec import TUNE_LIBRARY


@pytest.fixture(scope="module")
def first():
    return tune(tune_from_dict(SMALL_TUNE, "small"))


@pytest.mark.slow
def test_a_seeded_tune_is_reproducible(first):
    again = tune(tune_from_dict(SMALL_TUNE, "small"))
    assert [r["effort"] for r in again.history] == [r["effort"] for r in first.history]
    assert [r["a_w"] for r in again.history] == [r["a_w"] for r in first.history]
    other = tune(tune_from_dict({**SMALL_TUNE, "seed": 4, "trials": 2}, "small"))
    assert [r["effort"] for r in other.history] != [r["effort"] for r in first.history[:2]]


@pytest.mark.slow
def test_violating_trials_are_rejected(first):
    rows = first.history
    assert all(r["feasible"] == all(c <= 0 for c in r["constraints"]) for r in rows)
    feasible = [r for r in rows if r["feasible"]]
    if first.weights is not None:
        best = min(feasible, key=lambda r: r["a_w"])
        assert first.weights.effort == best["effort"]
        assert best["force_rms"] <= 6000.0
    # a force budget no active design meets: nothing is feasible, nothing is tuned
    strict = tune(
        tune_from_dict({**SMALL_TUNE, "trials": 2, "constraints": {"force_rms": 1.0}}, "s")
    )
    assert strict.weights is None and not any(r["feasible"] for r in strict.history)
    assert "no feasible trial" in strict.toml()


@pytest.mark.slow
def test_held_out_seeds_and_toml(first):
    assert set(first.held_out) >= {"passive", "default"}
    assert all(math.isfinite(m["a_w"]) for m in first.held_out.values())
    if first.weights is not None:
        # a design file: the tuned weights as a variant of the design, that loads back
        import tomllib

        data = tomllib.loads(first.toml())
        (table,) = data["controllers"]["design"]
        assert table["name"] == "lqr-tuned" and table["design"] == "lqr"
        assert table["weights"]["effort"] == first.weights.effort
        assert '"lqr.effort"' in first.toml()  # the study axes to paste


def test_constraint_values_are_computed():
    passive = {"tyre_load_rms_rear": 0.2, "tyre_load_rms_front": 0.1}
    metrics = {**passive, "tyre_load_rms_front": 0.12, "travel_peak": 0.05}
    metrics.update(force_rms=100.0, lift_off=True)
    cons = constraint_values(
        metrics,
        passive,
        {"tyre_load_increase": 0.1, "travel_limit": 0.1, "force_rms": 200.0, "lift_off": False},
    )
    assert cons == pytest.approx([1 / 1.1 - 1, 0.12 / 0.11 - 1, -0.5, -0.5, 1.0])


@pytest.mark.slow
def test_the_first_trial_is_the_default(first):
    # SMALL_TUNE is an ideal-loop tune: the LQR's ideal-loop default
    assert first.history[0]["effort"] == get_design("lqr").default_weights(IDEAL).effort
    # a default outside the ranges is not tried
    outside = {**SMALL_TUNE, "trials": 1, "search": {"effort": {"low": 2.0, "high": 5.0}}}
    assert tune(tune_from_dict(outside, "outside")).history[0]["effort"] >= 2.0


SHIPPED = sorted(p.stem for p in TUNE_LIBRARY.glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_tune_runs_in_short(name):
    """Each shipped tune, its first trial only (the default) on one short training and one
    held-out run: the defaults it shipped come from a tune that still runs."""
    # its also_hold_on scenarios left out: 20 s runs each (the rule is tested on its own)
    spec = dataclasses.replace(
        load_tune(name),
        trials=1,
        duration=3.0,
        train_seeds=(0,),
        test_seeds=(100,),
        also_hold_on=(),
    )
    result = tune(spec)
    assert len(result.history) == 1 and set(result.held_out) >= {"passive", "default"}
    default = get_design(spec.controller).weights
    assert all(result.history[0][k] == getattr(default, k) for k in spec.search)
    assert all(math.isfinite(m["a_w"]) for m in result.held_out.values())


@pytest.mark.slow
def test_also_hold_on_scenarios_add_their_constraints(first):
    """On the large bump the passive truck lifts a wheel, so its rules are the tyre loads,
    the travel and feasibility: four more per trial; the held-out report says whether the
    default and the tuned weights hold there."""
    spec = {**SMALL_TUNE, "trials": 2, "also_hold_on": ["large-bump"]}
    result = tune(tune_from_dict(spec, "bump"))
    assert len(result.history[0]["constraints"]) == len(first.history[0]["constraints"]) + 4
    assert isinstance(result.held_out["default"]["holds_elsewhere"], bool)
    # a trial feasible on the training road but not on the bump is not feasible
    for row in result.history:
        assert row["feasible"] == all(c <= 0 for c in row["constraints"])
