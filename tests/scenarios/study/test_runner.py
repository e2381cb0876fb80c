"""Running a study (scenarios/study/runner.py): rows that are the closed loops they
describe, Dask against serial, failed runs kept, a resume after Ctrl-C.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pandas as pd
import pytest
from study_files import study_text, write_study

from controllers import make_controller
from scenarios.loop import REALISTIC, run_closed_loop
from scenarios.study import Study, load_study, study_from_dict
from suspension import ISO8608Road, TruckModel

TINY = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqr"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": {"from": 0, "to": 2}},
}


@pytest.fixture(scope="module")
def tiny_serial(tmp_path_factory):
    return Study(study_from_dict(TINY, "tiny"), tmp_path_factory.mktemp("serial")).run(
        executor="serial", progress=False
    )


_HEAVY = study_text(axes='"truck.load_mass" = [11515.0, 1e9]')  # 1e9 kg: the integration diverges


@pytest.mark.slow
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


@pytest.mark.slow
def test_an_mpc_row_reports_its_deadline_misses_and_p99(tmp_path):
    spec = {**TINY, "controllers": ["mpc"], "run": {"duration": 0.6}, "axes": {"road.seed": [0]}}
    res = Study(study_from_dict(spec, "mpc"), tmp_path).run(executor="serial", progress=False)
    (row,) = res.results.to_dict("records")
    assert row["error"] == "" and row["deadline_misses"] >= 0
    assert 0 < row["solve_p99_s"] < 1.0  # seconds, of the whole update


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_results(tmp_path, tiny_serial):
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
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


def test_a_failed_run_is_kept_and_run_again_only_when_asked(tmp_path, monkeypatch):
    # a run that failed for a cause since mended (no compiler then, say) is run again
    # on request; by default a resumed study keeps it as it was
    from scenarios.study import worker

    spec = study_from_dict({**TINY, "axes": {"road.seed": [0, 1]}, "controllers": ["passive"]}, "r")
    real = worker.design_and_run

    def broken_for_seed_1(*args, **kwargs):
        if kwargs.get("seed") == 1:
            raise RuntimeError("no C compiler, then")
        return real(*args, **kwargs)

    monkeypatch.setattr(worker, "design_and_run", broken_for_seed_1)
    assert Study(spec, tmp_path).run(executor="serial", progress=False).failed == 1
    monkeypatch.setattr(worker, "design_and_run", real)  # the cause mended
    kept = Study(spec, tmp_path).run(executor="serial", progress=False)
    assert kept.failed == 1 and kept.skipped == 2
    again = Study(spec, tmp_path, retry_failed=True).run(executor="serial", progress=False)
    assert again.failed == 0 and again.skipped == 1 and len(again.results) == 2
    assert (again.results["error"] == "").all() and again.results["a_w"].notna().all()


@pytest.mark.slow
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


def test_a_run_that_diverges_is_a_failed_row_and_the_study_goes_on(tmp_path):
    spec = load_study(write_study(tmp_path, _HEAVY))
    done = Study(spec, tmp_path / "out").run(executor="serial", progress=False)
    assert len(done.results) == 2 and done.failed == 1
    bad = done.results[done.results["error"] != ""].iloc[0]
    assert bad["truck.load_mass"] == 1e9
    assert "SimulationError" in bad["error"] and "not finite" in bad["error"], bad["error"]
    assert math.isnan(bad["a_w"])
    good = done.results[done.results["error"] == ""].iloc[0]
    assert math.isfinite(good["a_w"])


def test_more_workers_than_cores_are_refused_before_any_process_starts(tmp_path):
    import multiprocessing

    study = Study(study_from_dict(TINY, "tiny"), tmp_path / "s")
    cores = os.cpu_count() or 1
    before = len(multiprocessing.active_children())
    with pytest.raises(ValueError, match=rf"workers = {cores + 1} is more than the {cores} cores"):
        study.run(workers=cores + 1, progress=False)
    assert len(multiprocessing.active_children()) == before
    assert not (tmp_path / "s" / "runs").exists()


@pytest.mark.slow
def test_a_realistic_mpc_study_gives_the_same_table_every_time(tmp_path):
    """The seeds study in small: the MPC and the LQG over two road seeds, on two Dask
    workers (the MPC and the other worker share the cores) and serially: every score of
    every row the same to the last bit."""
    from distributed import Client, LocalCluster

    spec = {**TINY, "controllers": ["lqg", "mpc"], "axes": {"road.seed": [0, 1]}}
    tables = []
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        for i in range(2):
            study = Study(study_from_dict(spec, "seeds"), tmp_path / f"dask{i}")
            tables.append(study.run(client=client, progress=False).results)
    serial = Study(study_from_dict(spec, "seeds"), tmp_path / "serial")
    tables.append(serial.run(executor="serial", progress=False).results)
    # everything but the measured times
    timed = {"wall_s", "solve_p99_s", "wall_clock_misses"}
    scores = [c for c in tables[0].columns if c not in timed]
    assert {"a_w", "actuator_rms", "deadline_misses"} <= set(scores)
    assert (tables[0]["error"] == "").all()
    for other in tables[1:]:
        pd.testing.assert_frame_equal(other[scores], tables[0][scores], check_exact=True)


def test_a_study_folder_belongs_to_one_study(tmp_path):
    """Another study into a study's folder is refused before it runs anything (it used to
    replace the first one's summary and leave its plots); the same study resumes."""
    spec = {
        **TINY,
        "controllers": ["passive"],
        "run": {"duration": 1.0},
        "axes": {"road.seed": [0]},
    }
    first = Study(study_from_dict(spec, "first"), tmp_path).run(executor="serial", progress=False)
    assert (
        first.failed == 0 and json.loads((tmp_path / "study.json").read_text())["study"] == "first"
    )
    runs_before = sorted(p.name for p in (tmp_path / "runs").glob("*.parquet"))
    other = Study(study_from_dict({**spec, "axes": {"road.seed": [1]}}, "second"), tmp_path)
    with pytest.raises(ValueError, match=r"holds the study 'first', not 'second'.*--out"):
        other.run(executor="serial", progress=False)
    assert sorted(p.name for p in (tmp_path / "runs").glob("*.parquet")) == runs_before
    again = Study(study_from_dict(spec, "first"), tmp_path).run(executor="serial", progress=False)
    assert again.failed == 0 and len(again.results) == 1
    # the same name with another [run] table: said (it replaced the report silently)
    longer = {**spec, "run": {"duration": 1.5}}
    with pytest.warns(UserWarning, match=r"held the study 'first' with another scenario"):
        Study(study_from_dict(longer, "first"), tmp_path).run(executor="serial", progress=False)
    with warnings.catch_warnings():  # and only once: the folder is now this one's
        warnings.simplefilter("error")
        Study(study_from_dict(longer, "first"), tmp_path).run(executor="serial", progress=False)
    for damaged in ("xx", '{"study": 5}', "[]"):  # was "holds the study None"
        (tmp_path / "study.json").write_text(damaged)
        with pytest.raises(ValueError, match=r"has a study.json that names no study.*--out"):
            Study(study_from_dict(spec, "first"), tmp_path).run(executor="serial", progress=False)


def test_a_report_removes_the_pictures_an_earlier_run_drew_and_this_one_does_not(
    tmp_path, tiny_serial
):
    from scenarios.study.report import write_study_report

    stale = tmp_path / "sensitivity.png"
    stale.write_bytes(b"an older study's picture")
    files = write_study_report(tiny_serial.results, tmp_path)  # seeds only: no sensitivity
    assert "sensitivity" not in files and not stale.exists()
    assert (tmp_path / "distributions.png").exists()


def _cut_in_half(path, rng):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _one_byte_changed(path, rng):
    data = bytearray(path.read_bytes())
    data[int(rng.integers(len(data)))] ^= 0xFF
    path.write_bytes(bytes(data))


def _record_cut(path, rng):
    digests = path.parent / "digests.jsonl"
    digests.write_text(digests.read_text()[:-5])  # the last line loses its end


RUN_FILE_DAMAGES = {
    "emptied": lambda path, rng: path.write_bytes(b""),
    "cut in half": _cut_in_half,
    "one byte changed (seed 0)": _one_byte_changed,
    "one byte changed (seed 1)": _one_byte_changed,
    "one byte changed (seed 2)": _one_byte_changed,
    "its record cut short": _record_cut,
    "its records removed": lambda path, rng: (path.parent / "digests.jsonl").unlink(),
}


@pytest.mark.parametrize("damage", RUN_FILE_DAMAGES)
def test_a_damaged_run_file_is_run_again_with_one_warning_never_read(tmp_path, damage):
    """Truncation, a changed byte anywhere or a lost record: the run is made again (one
    warning line), and the study's rows are the undamaged study's to the last bit."""
    spec = study_from_dict(
        {
            **TINY,
            "controllers": ["passive"],
            "run": {"duration": 0.5},
            "axes": {"road.seed": [0, 1]},
        },
        "damaged",
    )
    first = Study(spec, tmp_path).run(executor="serial", progress=False)
    files = sorted((tmp_path / "runs").glob("*.parquet"))
    rng = np.random.default_rng(list(RUN_FILE_DAMAGES).index(damage))
    victim = files[-1] if damage == "its record cut short" else files[0]
    if damage == "its record cut short":  # the last line written is the victim's
        last = json.loads((tmp_path / "runs" / "digests.jsonl").read_text().splitlines()[-1])
        victim = tmp_path / "runs" / f"{last['key']}.parquet"
    RUN_FILE_DAMAGES[damage](victim, rng)
    damaged = 2 if damage == "its records removed" else 1
    with pytest.warns(UserWarning) as record:
        again = Study(spec, tmp_path).run(executor="serial", progress=False)
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and f"{damaged} study run file(s)" in message
    assert "running them again" in message and again.skipped == 2 - damaged
    columns = ["controller", "road.seed", "a_w", "vdv", "tyre_load_rms_rear"]
    pd.testing.assert_frame_equal(again.results[columns], first.results[columns])
    # and the remade files pass: a third run reads them without a word
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert Study(spec, tmp_path).run(executor="serial", progress=False).skipped == 2


@pytest.mark.parametrize("executor", ["serial", "dask"])
def test_a_runs_warning_is_kept_in_its_row_and_said_once_per_study(tmp_path, executor):
    """A warning raised in a run (here: the road ends before the run) goes into the
    run's row and reaches the caller once as one StudyRunWarning line — not once per
    run, not raw from a worker's stderr."""
    from scenarios.study.runner import StudyRunWarning

    spec = study_from_dict(
        {
            **TINY,
            "controllers": ["passive", "skyhook"],
            "run": {"duration": 1.0},
            "axes": {"road.seed": [0, 1], "road.length": [10.0]},
        },
        "warned",
    )
    with pytest.warns(StudyRunWarning) as record:
        done = Study(spec, tmp_path).run(
            executor=executor, workers=2 if executor == "dask" else None, progress=False
        )
    rows = done.results["warnings"].tolist()
    assert len(rows) == 4 and all("road is 10 m long" in w for w in rows)
    messages = [str(w.message) for w in record if w.category is StudyRunWarning]
    assert len(messages) == 1 and "\n" not in messages[0] and "road is 10 m long" in messages[0]
    # a clean run leaves the column empty
    clean = Study(
        study_from_dict(
            {
                **TINY,
                "controllers": ["passive"],
                "run": {"duration": 0.5},
                "axes": {"road.seed": [0]},
            },
            "clean",
        ),
        tmp_path / "clean",
    )
    assert clean.run(executor="serial", progress=False).results["warnings"].tolist() == [""]


@pytest.mark.slow
def test_the_embedded_cluster_says_nothing_when_the_dashboard_port_is_taken(tmp_path, recwarn):
    # another cluster (a notebook's, a second study) holds Dask's 8787: the study's own
    # cluster takes a free port instead of warning into the user's output
    import socket

    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:
        pytest.skip("port 8787 is taken already, by something this test cannot hold")
    try:
        spec = {**TINY, "controllers": ["passive"], "axes": {"road.seed": [0]}}
        done = Study(study_from_dict(spec, "port"), tmp_path).run(workers=1, progress=False)
    finally:
        holder.close()
    assert done.failed == 0 and len(done.results) == 1
    assert not [w for w in recwarn if "8787" in str(w.message)]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("before", "in_workers"), [(None, None), ("65536", None), ("131072", "131072")]
)
def test_the_embedded_clusters_workers_keep_glibcs_adaptive_allocator(
    monkeypatch, before, in_workers
):
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_ in its workers, which fixes glibc's mmap
    # threshold: every large array is mapped and faulted in anew (runs 1.5 times slower);
    # a nanny of an earlier cluster leaves Dask's 65536 in this process's environment, a
    # user may have set a value of their own
    import os

    from scenarios.study.runner import _dask_client

    if before is None:
        monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    else:
        monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", before)
    with _dask_client(None, None, 1) as client:
        seen = client.submit(os.environ.get, "MALLOC_TRIM_THRESHOLD_", pure=False).result()
    assert seen == in_workers
    assert os.environ.get("MALLOC_TRIM_THRESHOLD_") == before  # put back as it was
