"""The comparison's report (scenarios/experiments/comparison_report.py): two comparisons
on one folder leave one consistent report, and the rest of the folder alone.
"""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

COMPARE = [sys.executable, "-m", "scenarios.cli", "compare"]


def _report(folder: Path) -> tuple[list[str], str]:
    rows = list(csv.DictReader((folder / "scorecard.csv").open()))
    return [r["controller"] for r in rows], (folder / "scorecard.md").read_text()


@pytest.mark.slow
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
        "index.html",
        "comparison.png",
        "scorecard.png",
    }
    # no staging folders or lock files are left behind
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".shared")]


@pytest.mark.slow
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
        "index.html",
        "comparison.png",
        "scorecard.png",
    }


def _sweep_compare(out: Path, capsys) -> tuple[int, str]:
    from scenarios.cli import main

    args = ["compare", "--controllers", "passive,skyhook,lqr", "--t-end", "0.4"]
    code = main([*args, "--engine", "fixed-step", "--ideal", "--out", str(out)])
    return code, capsys.readouterr().err


@pytest.mark.slow
def test_a_ctrl_c_at_any_safe_point_keeps_every_finished_run_in_a_marked_report(
    tmp_path, capsys, monkeypatch
):
    """Ctrl-C swept over every kind of moment — in a run, between runs, between the
    report's pieces, after the last: the folder (which held an older, other report)
    always holds each run finished before it, with the uninterrupted numbers, marked
    incomplete unless everything was written; exit 130 only when something was cut."""
    from scenarios.loop.interrupts import InterruptGuard

    planned = ["passive", "skyhook", "lqr"]
    checks = {"count": 0, "at": None}
    original = InterruptGuard.check

    def check(self):  # Ctrl-C "arrives" just before the chosen safe point
        checks["count"] += 1
        if checks["count"] == checks["at"]:
            self.requested = True
        original(self)

    monkeypatch.setattr(InterruptGuard, "check", check)
    whole = tmp_path / "whole"
    assert _sweep_compare(whole, capsys)[0] == 0
    total = checks["count"]
    reference = {
        r["controller"]: r["a_w_m_s2"] for r in csv.DictReader((whole / "scorecard.csv").open())
    }
    assert list(reference) == planned
    older = tmp_path / "older"
    from scenarios.cli import main

    assert (
        main(
            [
                "compare",
                "--controllers",
                "passive",
                "--road",
                "pothole",
                "--t-end",
                "0.3",
                "--engine",
                "fixed-step",
                "--out",
                str(older),
            ]
        )
        == 0
    )
    capsys.readouterr()
    for at in sorted(
        {1, 2, total // 3, total // 2, total - 3, total - 2, total - 1, total, total + 1}
    ):
        out = tmp_path / f"at-{at}"
        shutil.copytree(older, out)
        checks.update(count=0, at=at)
        code, err = _sweep_compare(out, capsys)
        assert "Traceback" not in err
        rows = list(csv.DictReader((out / "scorecard.csv").open()))
        names = [r["controller"] for r in rows]
        assert names == planned[: len(names)], at  # the finished ones, in order
        assert all(r["a_w_m_s2"] == reference[r["controller"]] for r in rows), at
        files = {p.name for p in out.iterdir()}
        md = (out / "scorecard.md").read_text()
        assert "pothole" not in md and "--road pothole" not in md  # nothing of the older one
        if at > total:  # nothing was cut short
            assert code == 0 and "INCOMPLETE" not in files and "Incomplete" not in md
            assert files == {
                "scorecard.csv",
                "scorecard.md",
                "index.html",
                "comparison.png",
                "scorecard.png",
            }
            continue
        assert code == 130 and "INCOMPLETE" in files and "Incomplete" in md, (at, err)
        lines = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
        assert len(lines) == 1, err
        marker = (out / "INCOMPLETE").read_text()
        for name in planned[len(names) :]:
            assert name in marker
        for plot in ("comparison.png", "scorecard.png"):  # drawn for these runs, or said missing
            assert (plot in files or plot in marker) if names else plot not in files, at
        if "scorecard.md" in files:  # the page beside the tables links only what is there
            assert "index.html" in files, at
            page = (out / "index.html").read_text()
            for plot in ("comparison.png", "scorecard.png"):
                assert (f'src="{plot}"' in page) == (plot in files), (at, plot)
            assert ("Incomplete" in page) == ("INCOMPLETE" in files), at


@pytest.mark.slow
def test_a_ctrl_c_during_the_last_plot_leaves_a_whole_report_and_says_so(
    tmp_path, capsys, monkeypatch
):
    """Nothing is left to cut once the last plot is being drawn: the report is whole,
    the exit status 0, and the Ctrl-C is answered (it went unanswered)."""
    import os
    import signal

    from scenarios.experiments import comparison_report

    draw = comparison_report.PLOT_FILES["scorecard.png"]

    def pressed_while_drawing(runs, path, reference):
        os.kill(os.getpid(), signal.SIGINT)  # the guard's handler only takes note
        return draw(runs, path, reference)

    monkeypatch.setitem(comparison_report.PLOT_FILES, "scorecard.png", pressed_while_drawing)
    out = tmp_path / "report"
    code, err = _sweep_compare(out, capsys)
    assert code == 0 and "Traceback" not in err
    assert not (out / "INCOMPLETE").exists() and (out / "scorecard.png").exists()
    assert [ln for ln in err.splitlines() if "Ctrl-C" in ln] == [
        "Ctrl-C came as the last piece was being written: nothing was cut short, "
        "the comparison is complete"
    ]
