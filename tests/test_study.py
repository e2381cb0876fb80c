"""Design studies: specification, sampling, Dask against serial, resume, statistics."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from controllers import make_controller
from scenarios.loop import REALISTIC, run_closed_loop
from scenarios.study import (
    Study,
    StudyError,
    available_studies,
    load_study,
    study_from_dict,
    summarize,
)
from scenarios.study.report import _line_styles
from scenarios.study.summary import interval
from suspension import ISO8608Road, TruckModel

TINY = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqr"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": {"from": 0, "to": 2}},
}


def test_shipped_studies_load_and_are_the_size_the_issue_asks():
    assert {"seeds-iso-c", "payload", "speed-class", "lqr-weights"} <= set(available_studies())
    seeds = load_study("seeds-iso-c")
    assert len(seeds.points()) >= 20 and len(seeds.controllers) >= 6
    assert len(load_study("payload").points()) >= 5 * 5


def test_bad_study_specifications_are_refused_naming_the_key():
    cases = [
        ({"axes": {"road.colour": [1]}}, "road.colour"),
        ({"axes": {"truck.mass_of_the_moon": [1.0]}}, "truck.mass_of_the_moon"),
        ({"axes": {"road.seed": {"from": 3, "to": 1}}}, "road.seed"),
        ({"axes": {"road.speed": {"low": 10, "high": 5}}}, "road.speed"),
        ({"axes": {"road.speed": {"low": 10, "high": 20}}}, "grid needs values"),
        ({"axes": {"road.seed": [0]}, "controllers": ["pid"]}, "controllers"),
        ({"axes": {"road.seed": [0]}, "run": {"engine": "warp"}}, "run.engine"),
        ({"axes": {"road.seed": [0]}, "sampling": {"method": "sobol"}}, "sampling.method"),
        ({"axes": {}}, "[axes]"),
        ({"axes": {"hinf.comfort": [1.0]}, "controllers": ["lqr"]}, "hinf.comfort"),
    ]
    for extra, fragment in cases:
        with pytest.raises(StudyError, match=None) as err:
            study_from_dict({**TINY, **extra})
        assert fragment in str(err.value), (extra, str(err.value))


def test_latin_hypercube_and_random_samples_are_seeded_and_stratified():
    spec = {
        **TINY,
        "axes": {
            "road.speed": {"low": 10.0, "high": 30.0},
            "truck.load_mass": {"low": 2500.0, "high": 11515.0},
        },
        "sampling": {"method": "lhs", "samples": 8, "seed": 4},
    }
    a, b = study_from_dict(spec).points(), study_from_dict(spec).points()
    assert a == b
    other = study_from_dict({**spec, "sampling": {"method": "lhs", "samples": 8, "seed": 5}})
    assert other.points() != a
    for axis, (lo, hi) in {"road.speed": (10, 30), "truck.load_mass": (2500, 11515)}.items():
        bins = np.floor((np.array([p[axis] for p in a]) - lo) / (hi - lo) * 8).astype(int)
        assert sorted(bins) == list(range(8))  # one sample in each of the 8 strata
    rnd = study_from_dict({**spec, "sampling": {"method": "random", "samples": 5}})
    assert len(rnd.points()) == 5


@pytest.fixture(scope="module")
def tiny_serial(tmp_path_factory):
    return Study(study_from_dict(TINY, "tiny"), tmp_path_factory.mktemp("serial")).run(
        executor="serial", progress=False
    )


def test_study_rows_are_the_closed_loops_they_describe(tiny_serial):
    res = tiny_serial.results
    assert len(res) == 6 and (res["error"] == "").all()
    # the seed-1 LQR row is the run one would make by hand (paired: same road for both),
    # realistic by default: noise seeded by the road's seed
    model, road = TruckModel(), ISO8608Road("C", speed=20.0, seed=1)
    lqr = make_controller("lqr", model, road, conditions=REALISTIC)
    by_hand = run_closed_loop(
        model, road, lqr, 2.0, seed=1, engine="fixed-step", conditions=REALISTIC
    ).scorecard
    row = res[(res["controller"] == "lqr") & (res["road.seed"] == 1)].iloc[0]
    assert row["a_w"] == pytest.approx(by_hand.a_w, rel=1e-9)
    assert res.groupby("road.seed")["a_w"].nunique().min() == 2  # two controllers per road
    assert res[res["controller"] == "passive"]["a_w"].nunique() == 3  # three roads
    # only controllers that time their updates against a deadline report misses
    assert res["deadline_misses"].isna().all()


def test_an_mpc_row_reports_its_deadline_misses_and_p99(tmp_path):
    spec = {**TINY, "controllers": ["mpc"], "run": {"duration": 0.6}, "axes": {"road.seed": [0]}}
    res = Study(study_from_dict(spec, "mpc"), tmp_path).run(executor="serial", progress=False)
    (row,) = res.results.to_dict("records")
    assert row["error"] == "" and row["deadline_misses"] >= 0
    assert 0 < row["solve_p99_s"] < 1.0  # seconds, of the whole update


def test_dask_local_cluster_gives_the_serial_results(tmp_path, tiny_serial):
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        assert len(client.scheduler_info()["workers"]) == 2
        done = Study(study_from_dict(TINY, "tiny"), tmp_path).run(client=client, progress=False)
    assert done.workers == 2
    cols = ["key", "controller", "road.seed", "a_w", "tyre_load_rms_rear", "actuator_rms"]
    pd.testing.assert_frame_equal(done.results[cols], tiny_serial.results[cols])


def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path):
    # a load of 10⁶ t passes every check but makes the integration diverge
    spec = study_from_dict(
        {**TINY, "axes": {"truck.load_mass": [11515.0, 1e9]}, "controllers": ["passive"]}, "failing"
    )
    done = Study(spec, tmp_path).run(executor="serial", progress=False)
    assert done.failed == 1 and len(done.results) == 2
    bad = done.results[done.results["error"] != ""].iloc[0]
    assert "SimulationError" in bad["error"] and np.isnan(bad["a_w"])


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
            **{
                m: 1.0
                for m in (
                    "tyre_load_rms_rear",
                    "tyre_load_rms_front",
                    "travel_peak_rear",
                    "travel_peak_front",
                    "actuator_rms",
                )
            },
        }
        for i, v in enumerate(x)
        for c in ("A", "B")
    ]
    s = summarize(pd.DataFrame(rows), reference="A")
    b = s[(s["controller"] == "B") & (s["metric"] == "a_w")].iloc[0]
    assert b["diff_mean"] == pytest.approx(-0.05)
    assert b["diff_ci_high"] - b["diff_ci_low"] < 1e-9 < b["ci_high"] - b["ci_low"]


@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX")
def test_a_study_resumed_after_ctrl_c_equals_an_uninterrupted_one(tmp_path, tiny_serial):
    spec = tmp_path / "tiny.toml"
    spec.write_text(
        'scenario = "iso-c-20"\ncontrollers = ["passive", "lqr"]\n'
        '[run]\nduration = 2.0\n[axes]\n"road.seed" = { from = 0, to = 2 }\n'
    )
    out = tmp_path / "study"
    cmd = [
        sys.executable,
        "-m",
        "scenarios.cli",
        "study",
        str(spec),
        "--out",
        str(out),
        "--executor",
        "serial",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.parquet"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    kept = len(list((out / "runs").glob("*.parquet")))
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "Traceback" not in err and 2 <= kept < 6
    again = subprocess.run(
        cmd + ["--json"], capture_output=True, text=True, timeout=300, check=False
    )
    assert again.returncode == 0, again.stderr
    resumed = pd.read_parquet(out / "results.parquet")
    cols = ["key", "controller", "road.seed", "a_w", "tyre_load_rms_front", "actuator_rms"]
    pd.testing.assert_frame_equal(resumed[cols], tiny_serial.results[cols])
    assert f'"skipped": {kept}' in again.stdout


def test_study_report_summarises_every_swept_parameter(tmp_path):
    from scenarios.study import write_study_report

    spec = study_from_dict(
        {
            **TINY,
            "controllers": ["passive", "skyhook"],
            "run": {"duration": 1.0},
            "axes": {"road.speed": [10.0, 20.0], "road.seed": [0, 1]},
        },
        "s",
    )
    done = Study(spec, tmp_path).run(executor="serial", progress=False)
    files = write_study_report(done.results, done.out, "s")
    summary = pd.read_csv(files["summary_csv"])
    by_speed = summary[(summary["axis"] == "road.speed") & (summary["metric"] == "a_w")]
    assert sorted(by_speed["value"].astype(float).unique()) == [10.0, 20.0]
    # each per-speed mean is the mean of that speed's two seeds
    rows = done.results[
        (done.results["controller"] == "passive") & (done.results["road.speed"] == 20.0)
    ]
    mean20 = by_speed[
        (by_speed["controller"] == "passive") & (by_speed["value"].astype(float) == 20.0)
    ]["mean"].iloc[0]
    assert mean20 == pytest.approx(rows["a_w"].mean())
    assert "sensitivity" in files and "by road.speed" in files["summary_md"].read_text()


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
                        **{
                            m: 1.0
                            for m in (
                                "tyre_load_rms_rear",
                                "tyre_load_rms_front",
                                "travel_peak_rear",
                                "travel_peak_front",
                                "actuator_rms",
                            )
                        },
                    }
                )
    s = summarize(pd.DataFrame(rows))
    passive = s[(s["controller"] == "passive") & (s["metric"] == "a_w")].iloc[0]
    assert passive["n"] == 3  # three distinct roads, not six rows
    lqr = s[(s["controller"] == "lqr") & (s["metric"] == "a_w")].iloc[0]
    assert lqr["n"] == 6 and lqr["ref_mean"] == pytest.approx(0.26)


def test_every_controller_of_a_plot_gets_its_own_line():
    # the default colour cycle repeats after ten: twelve controllers must still differ
    styles = _line_styles([f"controller-{i}" for i in range(12)])
    assert len(set(styles.values())) == 12
