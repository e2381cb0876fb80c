"""No finished work is lost: Ctrl-C mid-comparison, and two comparisons on one folder."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

COMPARE = [sys.executable, "-m", "scenarios.cli", "compare"]


def _read_available(proc: subprocess.Popen) -> str:
    try:
        return os.read(proc.stderr.fileno(), 65536).decode(errors="replace")
    except BlockingIOError:
        return ""


def _wait_for(proc: subprocess.Popen, text: str, timeout: float) -> str:
    """Read the process's stderr until ``text`` appears; returns what was read."""
    seen, deadline = "", time.monotonic() + timeout
    os.set_blocking(proc.stderr.fileno(), False)
    while time.monotonic() < deadline and text not in seen:
        chunk = _read_available(proc)
        seen += chunk
        if not chunk:
            if proc.poll() is not None:
                break
            time.sleep(0.05)
    return seen


@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX")
def test_ctrl_c_stops_with_130_one_line_and_a_partial_report(tmp_path):
    out = tmp_path / "report"
    proc = subprocess.Popen(
        COMPARE + ["--controllers", "passive,skyhook,lqr", "--t-end", "8", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    try:
        seen = _wait_for(proc, "1/3", timeout=120)  # the progress bar: passive has finished
        assert "1/3" in seen, seen
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        stopped_after = time.monotonic() - sent
    finally:
        proc.kill()
    err = seen + _read_available(proc)
    assert proc.returncode == 130, err
    assert stopped_after < 5.0
    lines = [
        ln
        for ln in err.replace("\r", "\n").splitlines()
        if ln.strip() and "closed-loop runs" not in ln
    ]
    assert len(lines) == 1 and lines[0].startswith("interrupted: 1 of 3"), lines
    assert "Traceback" not in err and "IDA_" not in err and "SystemError" not in err
    # the finished controller is kept, in a report marked incomplete
    rows = list(csv.DictReader((out / "scorecard.csv").open()))
    assert [r["controller"] for r in rows] == ["passive"]
    assert "skyhook" in (out / "INCOMPLETE").read_text()
    assert "Incomplete" in (out / "scorecard.md").read_text()


def _report(folder: Path) -> tuple[list[str], str]:
    rows = list(csv.DictReader((folder / "scorecard.csv").open()))
    return [r["controller"] for r in rows], (folder / "scorecard.md").read_text()


def test_two_comparisons_on_one_folder_leave_one_consistent_report(tmp_path):
    out = tmp_path / "shared"
    runs = {"bump": ["passive"], "pothole": ["passive", "skyhook"]}
    procs = [
        subprocess.Popen(
            COMPARE
            + [
                "--road",
                road,
                "--controllers",
                ",".join(names),
                "--t-end",
                "1.5",
                "--out",
                str(out),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
        )
        for road, names in runs.items()
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    names, md = _report(out)
    # the CSV, the Markdown and the plots come from one and the same run
    winner = "bump" if names == runs["bump"] else "pothole"
    assert names == runs[winner]
    assert (f"--road {winner}" in md) and all(f"| {n} |" in md for n in names)
    loser = "pothole" if winner == "bump" else "bump"
    assert f"--road {loser}" not in md
    assert {p.name for p in out.iterdir()} == {
        "scorecard.csv",
        "scorecard.md",
        "comparison.png",
        "scorecard.png",
    }
    # no staging folders or lock files are left behind
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".shared")]


@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX")
def test_ctrl_c_inside_the_integrator_is_an_interrupt_not_a_solver_failure(tmp_path):
    # a long open-loop run spends its time inside SUNDIALS: the interrupt lands in C code
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "scenarios.cli",
            "simulate",
            "--road",
            "iso:D",
            "--t-end",
            "2000",
            "--rtol",
            "1e-7",
            "--atol",
            "1e-9",
            "--plot",
            "",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    time.sleep(4.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted"
    assert "failed" not in err and "Traceback" not in err


def test_a_report_leaves_the_rest_of_its_folder_alone(tmp_path):
    from scenarios.cli import main

    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    (out / "INCOMPLETE").write_text("from an earlier, interrupted run")
    args = ["compare", "--controllers", "passive", "--t-end", "1", "--engine", "fixed-step"]
    assert main([*args, "--out", str(out), "--json"]) == 0
    assert (out / "notes.txt").read_text() == "keep me"
    assert not (out / "INCOMPLETE").exists()  # the new report is whole
    assert {p.name for p in out.iterdir()} == {
        "notes.txt",
        "scorecard.csv",
        "scorecard.md",
        "comparison.png",
        "scorecard.png",
    }
