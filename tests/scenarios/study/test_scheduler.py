"""A study on a real Dask cluster: a scheduler and two worker processes started as
programs on the loopback address (no in-process LocalCluster), reached through
``study --scheduler``, gives the serial study's numbers."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

BIN = Path(sys.executable).parent
STUDY = """scenario = "iso-c-20"
controllers = ["passive", "lqg"]
[run]
duration = 2.0
[axes]
"road.seed" = [0, 1]
"""


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    with open(log, "w") as fh:
        return subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT)


def _wait_for(check, what: str, log: Path, timeout: float = 120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = check()
        if found:
            return found
        time.sleep(0.3)
    pytest.fail(f"{what} did not come up in {timeout:.0f} s:\n{log.read_text()[-3000:]}")


@pytest.mark.slow
def test_a_study_on_a_scheduler_and_two_worker_processes_equals_the_serial_study(tmp_path):
    from distributed import Client

    study = tmp_path / "tiny.toml"
    study.write_text(STUDY)
    address_file = tmp_path / "scheduler.json"
    scheduler = _start(
        [
            str(BIN / "dask"),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(address_file),
        ],
        tmp_path / "scheduler.log",
    )
    workers = None
    try:
        info = _wait_for(
            lambda: address_file.exists() and json.loads(address_file.read_text() or "{}"),
            "the scheduler",
            tmp_path / "scheduler.log",
        )
        address = info["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = _start(
            [
                str(BIN / "dask"),
                "worker",
                address,
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                "--local-directory",
                str(tmp_path / "w"),
            ],
            tmp_path / "workers.log",
        )
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            pids = client.run(lambda: __import__("os").getpid())
        assert len(set(pids.values())) == 2  # two processes, neither this one
        assert all(pid not in (scheduler.pid, workers.pid) for pid in pids.values())

        def study_via(*options: str, out: str) -> pd.DataFrame:
            done = subprocess.run(
                [
                    str(BIN / "truck-suspension"),
                    "study",
                    str(study),
                    "--out",
                    str(tmp_path / out),
                    "--json",
                    *options,
                ],
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert done.returncode == 0, done.stderr[-3000:]
            return pd.read_parquet(tmp_path / out / "results.parquet")

        on_cluster = study_via("--scheduler", address, out="cluster")
        serial = study_via("--executor", "serial", out="serial")
    finally:
        for process in (workers, scheduler):
            if process is not None:
                process.terminate()
                try:
                    process.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    process.kill()
    columns = ["key", "controller", "road.seed", "a_w", "tyre_load_rms_rear", "actuator_rms"]
    assert len(serial) == 4 and (serial["error"] == "").all()
    pd.testing.assert_frame_equal(
        on_cluster[columns].sort_values("key").reset_index(drop=True),
        serial[columns].sort_values("key").reset_index(drop=True),
        check_exact=True,
    )
