"""A full disk, for every command that writes results: one error line naming the file,
exit status 1, and nothing that finished lost (what could not be written is shown or
kept elsewhere, what was written stays whole).

A file output is pointed at ``/dev/full`` through a symlink (every write fails with
ENOSPC, whatever the file's suffix); a folder output gets its writer made to fail.
"""

from __future__ import annotations

import csv
import errno
import json
from pathlib import Path

import pandas as pd
import pytest
from study_files import study_text

from scenarios.cli import main

pytestmark = pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")

#: (command line with {file}, the file's name, what stdout still shows)
FILE_OUTPUTS = {
    "simulate --save": (["simulate", "--t-end", "0.5", "--save", "{file}"], "run.csv", "ride:"),
    "simulate --plot": (["simulate", "--t-end", "0.5", "--plot", "{file}"], "run.png", "ride:"),
    "linearize --mat": (["linearize", "--mat", "{file}"], "truck.mat", ""),
    "modes --plot": (["modes", "--plot", "{file}"], "modes.png", "chassis"),
}


def _full(tmp_path: Path, name: str) -> Path:
    link = tmp_path / name
    link.symlink_to("/dev/full")
    return link


def _one_error_line(err: str, *names: str) -> str:
    bar = ("run/s", "s/run", "closed-loop runs")  # progress bars, not messages
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    lines = [ln for ln in lines if not any(b in ln for b in bar)]
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith("truck-suspension: error: cannot write"), lines
    assert "No space left on device" in lines[0] and all(n in lines[0] for n in names), lines
    return lines[0]


@pytest.mark.parametrize("case", FILE_OUTPUTS)
def test_a_full_disk_under_a_file_output_is_one_line_and_the_numbers_still_shown(
    tmp_path, monkeypatch, capsys, case
):
    argv, name, shown = FILE_OUTPUTS[case]
    monkeypatch.chdir(tmp_path)
    link = _full(tmp_path, name)
    argv = [a.replace("{file}", str(link)) for a in argv]
    if argv[0] == "simulate" and "--plot" not in argv:
        argv += ["--plot", ""]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    _one_error_line(err, name)
    assert shown in out


def test_a_report_cut_by_a_full_disk_keeps_its_tables_and_says_what_is_missing(
    tmp_path, monkeypatch, capsys
):
    from scenarios.experiments import comparison_report

    def no_room(runs, path, reference):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    plots = dict(comparison_report.PLOT_FILES)
    monkeypatch.setitem(comparison_report.PLOT_FILES, "scorecard.png", no_room)
    out = tmp_path / "report"
    argv = ["compare", "--controllers", "passive,skyhook", "--t-end", "0.5"]
    assert main([*argv, "--engine", "fixed-step", "--ideal", "--out", str(out)]) == 1
    stdout, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip() and "closed-loop runs" not in ln]
    assert len(lines) == 1 and "No space left on device" in lines[0], err
    assert "scorecard.png not" in lines[0] and "Traceback" not in err
    # the numbers: on screen and in the tables, which say what is missing
    assert "skyhook" in stdout
    rows = list(csv.DictReader((out / "scorecard.csv").open()))
    assert [r["controller"] for r in rows] == ["passive", "skyhook"]
    assert "scorecard.png" in (out / "INCOMPLETE").read_text()
    assert "No space left on device" in (out / "scorecard.md").read_text()
    assert (out / "comparison.png").exists() and not (out / "scorecard.png").exists()
    # room again: the same command writes the whole report, unmarked
    monkeypatch.setitem(comparison_report.PLOT_FILES, "scorecard.png", plots["scorecard.png"])
    assert main([*argv, "--engine", "fixed-step", "--ideal", "--out", str(out)]) == 0
    assert not (out / "INCOMPLETE").exists() and (out / "scorecard.png").exists()


def test_a_study_stopped_by_a_full_disk_keeps_its_runs_and_resumes(tmp_path, monkeypatch, capsys):
    path = tmp_path / "study.toml"
    path.write_text(study_text(axes='"road.seed" = [0, 1, 2, 3]', run="duration = 0.5"))
    out = tmp_path / "study"
    written = {"count": 0}
    to_parquet = pd.DataFrame.to_parquet

    def fills_up(self, target, *args, **kwargs):  # room for two run files
        if written["count"] >= 2 and not isinstance(target, (str, Path)):  # a run file
            raise OSError(errno.ENOSPC, "No space left on device")
        written["count"] += 1
        return to_parquet(self, target, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_parquet", fills_up)
    argv = ["study", str(path), "--out", str(out), "--executor", "serial"]
    assert main(argv) == 1
    line = _one_error_line(capsys.readouterr().err, str(out))
    assert "2 of 4 runs are kept" in line and "run the same command again" in line
    monkeypatch.setattr(pd.DataFrame, "to_parquet", to_parquet)
    assert main([*argv, "--json"]) == 0
    done = json.loads(capsys.readouterr().out)
    assert done["runs"] == 4 and done["skipped"] == 2 and done["failed"] == 0


def test_a_tune_with_no_room_for_its_history_tunes_on_and_shows_its_result(
    tmp_path, monkeypatch, capsys
):
    import scenarios.cli.tune_command as command

    tune_file = tmp_path / "small.toml"
    tune_file.write_text(
        'scenario = "iso-c-20"\ncontroller = "lqr"\nmode = "ideal"\nduration = 1.0\n'
        "train_seeds = [0]\ntest_seeds = [7]\ntrials = 2\nseed = 3\n"
        "[search]\neffort = { low = 0.05, high = 5.0, log = true }\n"
        "[constraints]\nforce_rms = 8000.0\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    history = out / "history.json"
    original = command.whole_file

    def no_room_for_the_history(target):
        if Path(target) == history:
            raise OSError(errno.ENOSPC, "No space left on device", str(target))
        return original(target)

    monkeypatch.setattr(command, "whole_file", no_room_for_the_history)
    assert main(["tune", str(tune_file), "--out", str(out)]) == 1
    stdout, err = capsys.readouterr()
    assert stdout.count("trial ") == 2 and "effort" in stdout  # every trial, and the result
    warned = [ln for ln in err.splitlines() if "warning" in ln]
    errors = [ln for ln in err.splitlines() if "error" in ln]
    assert len(warned) == 1 and "tuning on" in warned[0] and "Traceback" not in err
    assert len(errors) == 1 and "history.json" in errors[0]
    assert (out / "tuned.toml").exists() and not history.exists()


def _no_room_under(folder: Path, monkeypatch, method: str = "write_text") -> None:
    """Every ``Path.<method>`` into ``folder`` fails as on a full disk."""
    original = getattr(Path, method)

    def full(self, *args, **kwargs):
        if folder in self.parents:
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Path, method, full)


def test_a_full_disk_under_codegen_is_one_line(tmp_path, monkeypatch, capsys):
    out = tmp_path / "c"
    _no_room_under(out, monkeypatch)
    assert main(["codegen", str(out)]) == 1
    _one_error_line(capsys.readouterr().err, str(out))


def test_a_full_disk_under_an_fmu_is_one_line_and_the_older_fmu_stays(
    tmp_path, monkeypatch, capsys
):
    import zipfile

    fmu = tmp_path / "truck.fmu"
    fmu.write_bytes(b"an older FMU")

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(zipfile.ZipFile, "write", full)
    assert main(["fmu", str(fmu), "--force"]) == 1
    _one_error_line(capsys.readouterr().err)
    assert fmu.read_bytes() == b"an older FMU"  # written whole or not at all
    assert [p.name for p in tmp_path.iterdir()] == ["truck.fmu"]  # no partial left
