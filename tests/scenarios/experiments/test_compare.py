"""Comparisons (scenarios/experiments/compare.py): the reference numbers of tests/data,
a Ctrl-C that keeps the finished runs, and the effort checked for every controller.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from scenarios.experiments.compare import compare
from scenarios.experiments.scenario_file import load_scenario
from scenarios.loop import IDEAL
from suspension import roads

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


#: How close a run must come to its recorded a_w: the numerical libraries' versions
#: (SUNDIALS in casadi, LAPACK under SciPy and SLICOT) move the recorded numbers by up
#: to 1e-6 (measured between two installs, every row); any change of a design or of the
#: loop moves them by far more (the body-mounted preview sensor: 1e-2).
REFERENCE_RTOL = 1e-5


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


@pytest.mark.slow
def test_ideal_mode_reproduces_the_reference_ideal_numbers(reference_data):
    """a_w on iso-c-20 as measured and recorded in tests/data."""
    reference = reference_data("iso_c_20_a_w.json")["ideal"]
    plan = load_scenario("iso-c-20").plan()
    names = ["passive", "lqr", "lqg", "hinf"]
    runs = compare(
        plan.road, names, plan.duration, conditions=IDEAL, progress=False, **plan.run_options()
    )
    for name in names:
        assert runs[name].scorecard.a_w == pytest.approx(reference[name], rel=REFERENCE_RTOL)
        assert runs[name].conditions["mode"] == "ideal"


@pytest.mark.slow
def test_the_realistic_defaults_reproduce_the_reference_numbers(reference_data):
    """The main job's linear rows as recorded: the shipped defaults and their estimators."""
    reference = reference_data("iso_c_20_a_w.json")["realistic"]
    plan = load_scenario("iso-c-20").plan()
    names = ["passive", "lqr", "hinf", "lq-preview"]
    runs = compare(plan.road, names, plan.duration, progress=False, **plan.run_options())
    for name in names:
        assert runs[name].scorecard.a_w == pytest.approx(reference[name], rel=REFERENCE_RTOL)
        assert runs[name].conditions["mode"] == "realistic"


@pytest.mark.slow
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
    # it stopped in skyhook's run (the report below holds passive alone); the bound only
    # guards against a hang: writing the partial report's plots on a loaded machine (the
    # suite's other process) took 6.4 s
    assert stopped_after < 30.0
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


def test_compare_checks_equal_effort_even_for_passive():
    from scenarios.experiments.compare import compare

    with pytest.raises(ValueError, match="equal_effort"):
        compare(_flat(), ["passive"], 0.1, equal_effort=-1.0, progress=False, engine="fixed-step")
