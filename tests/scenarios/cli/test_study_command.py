"""The study command (scenarios/cli/study_command.py): its options refused before any run,
a scheduler nobody listens on, strict JSON, and studies whose runs fail.
"""

from __future__ import annotations

import json

import pytest
from cli_run import run_cli
from refusals import FAST_STUDY, assert_cli_refuses, make_paths
from study_files import study_text, write_study

_OK = "{tmp}/ok.toml"


_SERIAL = ["--executor", "serial", "--json"]


_HEAVY = study_text(axes='"truck.load_mass" = [11515.0, 1e9]')  # 1e9 kg: the integration diverges


STUDY_CLI_CASES = [
    pytest.param(["study", _OK, "--workers"], "--workers", id="workers-no-value"),
    pytest.param(["study", _OK, "--executor", "thread"], ("--executor", "thread"), id="executor"),
    pytest.param(
        ["study", _OK, "--executor", "serial", "--scheduler", "tcp://127.0.0.1:8786"],
        ("--scheduler", "--executor serial"),
        id="scheduler-with-serial",
    ),
    pytest.param(
        ["study", _OK, "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"],
        ("--scheduler", "--workers"),
        id="scheduler-with-workers",
    ),
    pytest.param(
        ["study", _OK, "--workers", "1000"],
        ("--workers 1000", "cores of this machine", "--force-workers"),
        id="workers-beyond-the-cores",
    ),
    pytest.param(
        ["study", _OK, "--scheduler", "not-an-address", "--out", "{tmp}/out", "--json"],
        ("--scheduler", "not-an-address"),
        id="scheduler-malformed",
    ),
    pytest.param(
        ["study", _OK, *_SERIAL, "--out", "{tmp}/a_file"], "{tmp}/a_file", id="out-is-a-file"
    ),
    pytest.param(
        ["study", _OK, *_SERIAL, "--out", "{tmp}/a_file/study"],
        "{tmp}/a_file",
        id="out-under-a-file",
    ),
    pytest.param(["study", _OK, *_SERIAL, "--out", ""], "--out", id="out-empty"),
    pytest.param(["study", _OK, *_SERIAL, "--engine", "adaptive"], "--engine", id="study-engine"),
    pytest.param(["study", "no-such-study", *_SERIAL], "no-such-study", id="study-unknown"),
    pytest.param(
        ["study", "{tmp}/missing.toml", *_SERIAL], "{tmp}/missing.toml", id="study-file-missing"
    ),
    pytest.param(["study", "{tmp}/a_folder", *_SERIAL], "{tmp}/a_folder", id="study-is-a-folder"),
    pytest.param(["study"], "study", id="study-missing"),
]


@pytest.mark.parametrize("argv, fragments", STUDY_CLI_CASES)
def test_cli_refuses_bad_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path, within=FAST_STUDY)
    assert not list(tmp_path.glob("**/runs")), "runs were started before the refusal"


@pytest.mark.slow
def test_unreachable_scheduler_is_one_clear_line(tmp_path, monkeypatch, capsys):
    """A scheduler nobody listens on: exit 2 naming --scheduler and the address."""
    dask = pytest.importorskip("dask")
    # distributed's defaults first: a config.set of a key it does not have yet would, on
    # leaving, take away the whole "distributed" table it then adds (later LocalClusters
    # failed with KeyError: 'distributed' when this test ran first)
    pytest.importorskip("distributed")
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    argv = ["study", str(tmp_path / "ok.toml"), "--scheduler", "tcp://127.0.0.1:1", "--json"]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        assert_cli_refuses(
            argv, ("--scheduler", "tcp://127.0.0.1:1"), capsys, tmp_path, within=FAST_STUDY
        )


def test_out_under_missing_folders_is_created(tmp_path, monkeypatch, capsys):
    """A missing parent of --out is created (like mkdir -p): sensible for a results folder."""
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    out = tmp_path / "not" / "yet" / "there"
    code, raised, _ = run_cli(["study", str(tmp_path / "ok.toml"), *_SERIAL, "--out", str(out)])
    assert not raised and code == 0, (raised, capsys.readouterr().err)
    assert (out / "results.parquet").is_file()


def test_json_of_a_one_point_study_is_strict_json(tmp_path, monkeypatch, capsys):
    """One point has no confidence interval: --json must still be valid JSON (no NaN)."""
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    code, raised, _ = run_cli(["study", "ok.toml", *_SERIAL, "--out", "out"])
    text = capsys.readouterr().out
    assert not raised and code == 0, raised

    def _reject(constant):
        raise ValueError(f"{constant} is not JSON")

    data = json.loads(text, parse_constant=_reject)
    assert data["runs"] == 1 and data["failed"] == 0


def test_the_command_reports_a_partly_failed_study(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = write_study(tmp_path, _HEAVY)
    code, raised, _ = run_cli(["study", str(path), "--executor", "serial", "--out", "out"])
    captured = capsys.readouterr()
    # a failed run fails the command (exit 1), after the report of the rest
    assert not raised and code == 1, (raised, captured.err)
    assert "1 failed" in captured.out, captured.out
    assert "warning: 1 run(s) of passive failed" in captured.err, captured.err
    assert (tmp_path / "out" / "summary.md").is_file()


def test_a_study_whose_every_run_failed_says_so_and_exits_non_zero(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = write_study(tmp_path, study_text(axes='"truck.load_mass" = [1e9]'))
    code, raised, _ = run_cli(["study", str(path), "--executor", "serial", "--out", "out"])
    captured = capsys.readouterr()
    assert not raised, f"traceback instead of a message: {raised}"
    assert code not in (0, None), f"exit status {code!r} though every run failed"
    assert "Traceback" not in captured.err
    assert "failed" in captured.out + captured.err
    assert (tmp_path / "out" / "results.parquet").is_file(), "the failed rows were not kept"
