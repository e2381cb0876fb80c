"""Studies of named cases ([cases]) and of the realism settings as axes.

The rows of a case are the closed loops one would make by hand under the
case's conditions; the case tables flag an infeasible run instead of
scoring it; bad cases are refused before any run, naming the case.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from controllers.design_range import OutsideDesignRangeWarning
from scenarios.loop import REALISTIC, design_and_run
from scenarios.loop.settings import apply_settings
from scenarios.study import Study, StudyError, load_study, study_from_dict
from scenarios.study.report import case_tables, write_study_report
from scenarios.study.summary import case_summary
from suspension import ISO8608Road, TruckModel

CASES = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqg"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": [0, 1]},
    "cases": {
        "nominal": {},
        "soft dampers": {"plant.d13": -0.2, "plant.d23": -0.2},
        "late": {"conditions.latency": 0.02, "conditions.design_latency": 0.01},
        "unknown load": {"plant.payload": 8000.0},
    },
}


@pytest.fixture(scope="module")
def case_study(tmp_path_factory):
    spec = study_from_dict(CASES, "cases")
    return Study(spec, tmp_path_factory.mktemp("cases")).run(executor="serial", progress=False)


def test_every_case_runs_at_every_point(case_study):
    res = case_study.results
    assert len(res) == 4 * 2 * 2 and (res["error"] == "").all()
    assert list(dict.fromkeys(res["case"])) == list(CASES["cases"])
    # a path a case leaves alone is empty in its rows
    nominal = res[res["case"] == "nominal"]
    assert nominal["plant.d13"].isna().all() and nominal["plant.payload"].isna().all()


def test_a_case_row_is_the_run_one_would_make_by_hand(case_study):
    res = case_study.results
    row = res[(res["case"] == "late") & (res["controller"] == "lqg") & (res["road.seed"] == 1)]
    conditions = apply_settings(REALISTIC, {"latency": 0.02, "design_latency": 0.01})
    road = ISO8608Road("C", speed=20.0, seed=1)
    by_hand = design_and_run(
        "lqg", TruckModel(), road, 2.0, conditions, seed=1, engine="fixed-step"
    )
    assert row["a_w"].iloc[0] == pytest.approx(by_hand.scorecard.a_w, rel=1e-9)
    # the cases differ: the same seed under another case is another run
    nominal = res[
        (res["case"] == "nominal") & (res["controller"] == "lqg") & (res["road.seed"] == 1)
    ]
    assert nominal["a_w"].iloc[0] != row["a_w"].iloc[0]


def test_an_unknown_load_is_recorded_outside_the_design_range(case_study):
    res = case_study.results
    lqg = res[res["controller"] == "lqg"].set_index(["case", "road.seed"])["outside_design_range"]
    assert (lqg.loc["unknown load"].str.contains("the plant carries 8000 kg")).all()
    assert (lqg.loc["nominal"] == "").all()


def test_the_case_tables_pair_each_case_with_its_own_passive(case_study):
    cases = case_summary(case_study.results)
    res = case_study.results
    for case in CASES["cases"]:
        part = res[res["case"] == case].set_index(["controller", "road.seed"])["a_w"]
        expected = 100 * np.mean([part["lqg", s] / part["passive", s] - 1 for s in (0, 1)])
        got = cases[(cases["case"] == case) & (cases["controller"] == "lqg")]
        assert got["a_w_change_pct"].iloc[0] == pytest.approx(expected, rel=1e-9)
    tables = dict(case_tables(cases))
    text = next(t for h, t in tables.items() if h.startswith("Δa_w")).text()
    assert "†" in text.splitlines()[-1]  # the unknown load: outside lqg's declared range
    files = write_study_report(res, case_study.out, "cases")
    assert files["cases"].exists() and "infeasible:" in files["summary_md"].read_text()


def test_an_infeasible_run_is_flagged_never_scored():
    rows = []
    for seed, flag in ((0, ""), (1, "diverged: 400 mm of travel")):
        for name, a_w in (("passive", 0.3), ("lqg", 0.2)):
            rows.append(
                {
                    "case": "c",
                    "road.seed": seed,
                    "controller": name,
                    "a_w": a_w,
                    "tyre_load_rms_rear": 0.2,
                    "tyre_load_rms_front": 0.2,
                    "travel_peak_rear": 0.05,
                    "travel_peak_front": 0.05,
                    "saturated_fraction": 0.0,
                    "infeasible": flag if name == "lqg" else "",
                    "outside_design_range": "",
                    "error": "",
                }
            )
    cases = case_summary(pd.DataFrame(rows))
    lqg = cases[cases["controller"] == "lqg"].iloc[0]
    assert math.isnan(lqg["a_w_change_pct"]) and lqg["infeasible_runs"] == 1
    text = case_tables(cases)[0][1].text()
    assert "infeasible (1/2)" in text and "%" not in text.splitlines()[-1].split("passive")[-1]


@pytest.mark.parametrize(
    ("cases", "fragment"),
    [
        ({"x": {"plant.dd13": 0.1}}, "case 'x': axis 'plant.dd13' is not a parameter"),
        ({"x": {"plant.d13": 5.0}}, "relative error of d13 must be a finite number in [-0.9, 1]"),
        ({"x": {"conditions.latency": -1.0}}, "latency must be a finite number >= 0 s"),
        ({"x": {"conditions.latncy": 0.01}}, "axis 'conditions.latncy' is not a parameter"),
        ({"x": 3}, "case 'x' must be a table of parameter paths and values"),
        ({}, "[cases] must be a table of named cases"),
    ],
)
def test_a_bad_case_is_refused_before_any_run(cases, fragment):
    with pytest.raises(StudyError) as info:
        study_from_dict({**CASES, "cases": cases}, "bad")
    assert fragment in str(info.value)


def test_the_realism_settings_are_study_axes():
    spec = study_from_dict(
        {
            "scenario": "iso-c-20",
            "controllers": ["passive"],
            "run": {"duration": 1.0},
            "axes": {"conditions.accelerometer_bias": [0.0, 0.05], "plant.k10": [-0.1, 0.1]},
        },
        "axes",
    )
    assert len(spec.points()) == 4
    with pytest.raises(StudyError, match=r"conditions\.<setting>"):
        study_from_dict({**CASES, "cases": None, "axes": {"conditions.bias": [0.1]}}, "bad")


def test_the_shipped_robustness_study_loads_and_covers_what_it_claims():
    spec = load_study("robustness")
    names = dict(spec.cases)
    paths = {p for values in names.values() for p in values}
    for needed in (
        "truck.payload",
        "plant.payload",
        "plant.d13",
        "plant.k10",
        "conditions.latency",
        "conditions.actuator_bandwidth",
        "conditions.accelerometer_bias",
    ):
        assert needed in paths, needed
    assert {"lqg-scheduled", "hinf-robust", "mpc", "lq-preview"} <= set(spec.controllers)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutsideDesignRangeWarning)
        assert len(spec.tasks()) == len(spec.points()) * len(spec.controllers)
