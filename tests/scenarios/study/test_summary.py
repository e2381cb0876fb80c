"""A study's statistics (scenarios/study/summary.py): paired differences and intervals."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from scenarios.study import summarize
from scenarios.study.summary import interval

#: The scores a summary reads besides a_w (constant in these made-up results).
OTHER_METRICS = (
    "tyre_load_rms_rear",
    "tyre_load_rms_front",
    "travel_peak_rear",
    "travel_peak_front",
    "actuator_rms",
)


def test_paired_differences_and_intervals():
    x = np.array([0.30, 0.22, 0.26, 0.35, 0.28])
    _, sd, lo, hi, n = interval(x)
    want = stats.t.interval(0.95, n - 1, loc=x.mean(), scale=stats.sem(x))
    assert (lo, hi) == pytest.approx(want) and sd == pytest.approx(x.std(ddof=1))
    # B is A less a constant at every point: the paired interval collapses on it,
    # while the unpaired spread of either is large
    rows = [
        {
            "road.seed": i,
            "controller": c,
            "error": "",
            "a_w": v - (0.05 if c == "B" else 0),
            **dict.fromkeys(OTHER_METRICS, 1.0),
        }
        for i, v in enumerate(x)
        for c in ("A", "B")
    ]
    s = summarize(pd.DataFrame(rows), reference="A")
    b = s[(s["controller"] == "B") & (s["metric"] == "a_w")].iloc[0]
    assert b["diff_mean"] == pytest.approx(-0.05)
    assert b["diff_ci_high"] - b["diff_ci_low"] < 1e-9 < b["ci_high"] - b["ci_low"]


def test_a_run_repeated_across_another_design_s_weights_counts_once():
    # passive does not use lqr.comfort: its three roads ran at each of two comfort values
    rows = []
    for comfort in (1.0, 10.0):
        for seed, base in enumerate((0.30, 0.22, 0.26)):
            for c, a_w in (("passive", base), ("lqr", base * (0.8 if comfort == 1.0 else 0.6))):
                rows.append(
                    {
                        "road.seed": seed,
                        "lqr.comfort": comfort,
                        "controller": c,
                        "error": "",
                        "a_w": a_w,
                        **dict.fromkeys(OTHER_METRICS, 1.0),
                    }
                )
    s = summarize(pd.DataFrame(rows))
    passive = s[(s["controller"] == "passive") & (s["metric"] == "a_w")].iloc[0]
    assert passive["n"] == 3  # three distinct roads, not six rows
    lqr = s[(s["controller"] == "lqr") & (s["metric"] == "a_w")].iloc[0]
    # six runs, on three roads: the interval rests on the three seeds
    assert lqr["runs"] == 6 and lqr["n"] == 3 and lqr["ref_mean"] == pytest.approx(0.26)


def test_the_interval_rests_on_the_seeds_not_on_the_runs_of_a_grid():
    """A fixed axis (a limit that changes no run, a speed) repeats or varies each
    seed's runs; the seeds are the replicates: the runs at a seed share their road.
    Pooling the nine runs of three roads as nine samples gave a paired interval that
    excluded zero where the three roads' does not."""
    seeds = {0: (0.30, 0.20), 1: (0.14, 0.17), 2: (0.21, 0.16)}  # (passive, B) a_w
    rows = [
        {
            "road.seed": seed,
            "run.travel_limit": limit,
            "controller": c,
            "error": "",
            "a_w": a_w[c == "B"],
            **dict.fromkeys(OTHER_METRICS, 1.0),
        }
        for seed, a_w in seeds.items()
        for limit in (0.1, 0.15, 0.2)
        for c in ("passive", "B")
    ]
    s = summarize(pd.DataFrame(rows)).set_index(["controller", "metric"])
    b = s.loc[("B", "a_w")]
    diff = np.array([v[1] - v[0] for v in seeds.values()])
    want = stats.t.interval(0.95, 2, loc=diff.mean(), scale=stats.sem(diff))
    assert b["runs"] == 9 and b["n"] == 3
    assert (b["diff_ci_low"], b["diff_ci_high"]) == pytest.approx(want)
    assert b["diff_ci_low"] < 0 < b["diff_ci_high"]  # not significant over three roads
    passive = np.array([v[0] for v in seeds.values()])
    want = stats.t.interval(0.95, 2, loc=passive.mean(), scale=stats.sem(passive))
    assert (s.loc[("passive", "a_w"), "ci_low"], s.loc[("passive", "a_w"), "ci_high"]) == (
        pytest.approx(want)
    )
    # a speed axis: the runs at a seed differ, and their mean is the seed's value
    for row in rows:
        row["a_w"] *= 1.0 + row["run.travel_limit"]
    s = summarize(pd.DataFrame(rows)).set_index(["controller", "metric"])
    per_seed = np.array(
        [np.mean([v[0] * (1 + x) for x in (0.1, 0.15, 0.2)]) for v in seeds.values()]
    )
    want = stats.t.interval(0.95, 2, loc=per_seed.mean(), scale=stats.sem(per_seed))
    got = s.loc[("passive", "a_w")]
    assert (got["ci_low"], got["ci_high"]) == pytest.approx(want) and got["n"] == 3


def test_a_controller_with_infeasible_runs_gets_the_flag_not_a_percentage():
    from scenarios.study.report import summary_table

    rows = [
        {
            "road.seed": i,
            "controller": c,
            "error": "",
            "infeasible": "held by the saturation" if (c == "B" and i < 2) else "",
            "a_w": 0.3 - 0.1 * (c != "A"),
            **dict.fromkeys(OTHER_METRICS, 1.0),
        }
        for i in range(4)
        for c in ("A", "B", "C")
    ]
    s = summarize(pd.DataFrame(rows), reference="A")
    flagged = s[s["metric"] == "a_w"].set_index("controller")["infeasible_runs"]
    assert flagged.to_dict() == {"A": 0, "B": 2, "C": 0}
    cells = {r[0]: r[-1] for r in summary_table(s, reference="A").rows}
    assert cells["B"] == "infeasible in 2 of 4 runs" and cells["C"].startswith("-33.3 %")


def test_infeasible_runs_count_in_no_mean_interval_or_difference():
    # B's two infeasible runs scored a_w 5 (a saturated loop): they must not move its mean
    rows = [
        {
            "road.seed": i,
            "controller": c,
            "error": "",
            "infeasible": "held by the saturation" if (c == "B" and i < 2) else "",
            "a_w": 5.0 if (c == "B" and i < 2) else 0.30 - 0.1 * (c == "B") + 0.01 * i,
            **dict.fromkeys(OTHER_METRICS, 1.0),
        }
        for i in range(5)
        for c in ("A", "B")
    ]
    s = summarize(pd.DataFrame(rows), reference="A")
    b = s[(s["controller"] == "B") & (s["metric"] == "a_w")].iloc[0]
    assert b["runs"] == 5 and b["n"] == 3 and b["infeasible_runs"] == 2
    assert b["mean"] == pytest.approx(np.mean([0.22, 0.23, 0.24]))
    assert b["diff_mean"] == pytest.approx(-0.1) and b["ci_high"] < 1.0
    from scenarios.study.report import summary_table

    (row,) = [r for r in summary_table(s, reference="A").rows if r[0] == "B"]
    assert row[1] == "5" and row[-1] == "infeasible in 2 of 5 runs"


@pytest.mark.parametrize("scale", [1.0, 1e-9])
def test_no_relative_change_against_a_reference_that_is_noise(scale):
    """A truck that barely moves (1e-9 m/s: passive a_w 5e-10) gave "+488956673.5 %":
    below the noise floor there is no relative change, in the summary or its table."""
    from scenarios.study.report import summary_table

    rows = [
        {
            "road.seed": i,
            "controller": c,
            "error": "",
            "infeasible": "",
            "a_w": (0.2 + 0.01 * i) * (scale if c == "passive" else 1.0),
            **dict.fromkeys(OTHER_METRICS, 0.1),
        }
        for i in range(3)
        for c in ("passive", "lqr")
    ]
    s = summarize(pd.DataFrame(rows))
    lqr = s[(s["controller"] == "lqr") & (s["metric"] == "a_w")].iloc[0]
    text = summary_table(s).text()
    if scale == 1.0:
        assert lqr["rel_mean"] == pytest.approx(0.0) and "+0.0 %" in text
    else:
        lqr_row = next(ln for ln in text.splitlines() if ln.startswith("lqr"))
        assert (
            np.isnan(lqr["rel_mean"]) and "passive a_w is noise" in lqr_row and "%" not in lqr_row
        )


def test_a_study_whose_only_axis_is_a_design_weight_is_summarised():
    """passive uses none of the axes (only skyhook's weight): its one run is the reference
    at every point (pandas' drop_duplicates on no columns crashed the summary)."""
    from scenarios.study.report import summary_table

    rows = [
        {
            "skyhook.rear": rear,
            "controller": c,
            "error": "",
            "infeasible": "",
            "a_w": 0.2 if c == "passive" else 0.2 - rear * 1e-6,
            **dict.fromkeys(OTHER_METRICS, 0.1),
        }
        for rear in (1e4, 5e4)
        for c in ("passive", "skyhook")
    ]
    s = summarize(pd.DataFrame(rows))
    passive = s[(s["controller"] == "passive") & (s["metric"] == "a_w")].iloc[0]
    skyhook = s[(s["controller"] == "skyhook") & (s["metric"] == "a_w")].iloc[0]
    assert passive["n"] == 1 and skyhook["n"] == 2
    assert skyhook["diff_mean"] == pytest.approx(-0.03)  # −0.01 and −0.05
    one = summarize(pd.DataFrame([r for r in rows if r["skyhook.rear"] == 1e4]))
    line = next(ln for ln in summary_table(one).text().splitlines() if ln.startswith("skyhook"))
    assert "-5.0 % (one pair: no interval)" in line and "nan" not in line


def test_a_controller_whose_every_run_failed_keeps_its_row():
    from scenarios.study.report import summary_table

    rows = [
        {
            "road.seed": i,
            "controller": c,
            "error": "SimulationError: not finite" if c == "B" else "",
            "a_w": 0.2 + 0.01 * i,
            **dict.fromkeys(OTHER_METRICS, 0.1),
        }
        for i in range(3)
        for c in ("passive", "B")
    ]
    s = summarize(pd.DataFrame(rows))
    b = s[(s["controller"] == "B") & (s["metric"] == "a_w")].iloc[0]
    assert b["runs"] == 0 and np.isnan(b["mean"])
    (row,) = [r for r in summary_table(s).rows if r[0] == "B"]
    assert row[1] == "0" and row[-1] == "every run failed"
    # and when no run at all succeeded
    s = summarize(pd.DataFrame([r for r in rows if r["controller"] == "B"]))
    assert [r[-1] for r in summary_table(s).rows] == ["every run failed"]


def test_the_per_axis_table_flags_infeasible_cells_instead_of_nan():
    """A cell whose every run was infeasible read "nan"; one with some, a bare mean."""
    from scenarios.study.report import axis_table, per_axis_summary

    rows = [
        {
            "road.seed": i,
            "run.force_limit": limit,
            "controller": c,
            "error": "",
            "infeasible": "held by the saturation"
            if c == "skyhook" and (limit == 500.0 or i == 0)
            else "",
            "a_w": 0.2 + 0.01 * i - 0.05 * (c == "skyhook"),
            **dict.fromkeys(OTHER_METRICS, 0.1),
        }
        for i in range(3)
        for limit in (500.0, 30000.0)
        for c in ("passive", "skyhook")
    ]
    summary = per_axis_summary(pd.DataFrame(rows))
    (row,) = [r for r in axis_table(summary, "run.force_limit").rows if r[0] == "skyhook"]
    assert row[1] == "infeasible in 3 of 3 runs"
    assert row[2].endswith("(1 of 3 infeasible)") and "nan" not in row[2]
