"""The comparison's report (scenarios/experiments/comparison_report.py): two comparisons
on one folder leave one consistent report, and the rest of the folder alone.
"""

import csv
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
        "comparison.png",
        "scorecard.png",
    }
