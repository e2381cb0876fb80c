"""The tuner (scenarios/tune/tuner.py): reproducible for a seed, violating trials rejected,
held-out seeds reported.
"""

import math

import pytest
from tune_files import SMALL_TUNE

from scenarios.tune import constraint_values, tune, tune_from_dict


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
        assert "[tuned.lqr]" in first.toml() and '"lqr.effort"' in first.toml()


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
