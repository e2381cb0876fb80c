"""The command line's parser (scenarios/cli/parser.py): the entry point, and the
commands, options and values argparse refuses.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from refusals import FAST_STUDY, assert_cli_refuses, make_paths

_SIM = ["simulate", "--t-end", "0.2", "--plot", ""]


_CMP_FIXED_STEP = ["compare", "--out", "", "--t-end", "0.1", "--engine", "fixed-step"]


_PASSIVE = [*_CMP_FIXED_STEP, "--controllers", "passive"]


@pytest.mark.slow
def test_module_entry_point_runs_as_a_program(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "scenarios.cli", "simulate", "--t-end", "1", "--plot", ""],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "seat acceleration" in proc.stdout


CLI_CASES = [
    # no or unknown command, unknown options
    pytest.param([], "command", id="no-command"),
    pytest.param(["simulat"], "simulat", id="unknown-command"),
    pytest.param([*_SIM, "--frobnicate"], "--frobnicate", id="simulate-unknown-flag"),
    pytest.param(["equilibrium", "--json", "extra"], "extra", id="equilibrium-extra-arg"),
    pytest.param(["simulate", "--speed"], "--speed", id="simulate-speed-without-value"),
    pytest.param([*_SIM, "--formulation", "foo"], "--formulation", id="simulate-formulation-foo"),
    pytest.param([*_SIM, "--rtol", "0"], "--rtol", id="simulate-rtol-0"),
    pytest.param([*_SIM, "--rtol", "nan"], "--rtol", id="simulate-rtol-nan"),
    pytest.param([*_SIM, "--rtol", "1e5"], "--rtol", id="simulate-rtol-1e5"),
    pytest.param([*_SIM, "--atol", "-1"], "--atol", id="simulate-atol-negative"),
    pytest.param([*_SIM, "--atol", "1e4"], "--atol", id="simulate-atol-1e4"),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES)
def test_cli_refuses_bad_arguments(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # default outputs (report/, *.png, *.mat) land here
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


REALISM_CLI_CASES = [
    pytest.param([*_PASSIVE, "--seed"], "--seed", id="seed-without-value"),
    pytest.param([*_PASSIVE, "--ideal", "yes"], "yes", id="ideal-takes-no-value"),
]


@pytest.mark.parametrize("argv, fragments", REALISM_CLI_CASES)
def test_cli_refuses_bad_realism_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


STUDY_CLI_CASES = [
    # compare --engine
    pytest.param(["compare", "--out", "", "--engine", "warp"], ("--engine", "warp"), id="warp"),
    pytest.param(
        ["compare", "--out", "", "--engine", "Fixed-Step"], ("--engine", "Fixed-Step"), id="case"
    ),
    pytest.param(["compare", "--out", "", "--engine"], "--engine", id="engine-no-value"),
    pytest.param(
        ["compare", "--out", "", "--engine", "fixed-step", "--formulation", "ggl"],
        "--formulation",
        id="compare-has-no-formulation",
    ),
]


@pytest.mark.parametrize("argv, fragments", STUDY_CLI_CASES)
def test_cli_refuses_bad_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path, within=FAST_STUDY)
    assert not list(tmp_path.glob("**/runs")), "runs were started before the refusal"


@pytest.mark.slow
def test_a_closed_pipe_ends_the_command_quietly(tmp_path):
    # `truck-suspension simulate --save /dev/stdout | head`: the reader leaves early
    import subprocess
    import sys

    argv = [sys.executable, "-m", "scenarios.cli", "simulate", "--t-end", "5"]
    argv += ["--save", "/dev/stdout", "--plot", ""]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    proc.stdout.read(300)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT delivery is POSIX")
def test_ctrl_c_while_python_loads_the_toolkit_is_one_line(tmp_path):
    """The first second or two go to importing NumPy, SciPy, CasADi and python-control:
    a Ctrl-C there was a 45-line KeyboardInterrupt traceback."""
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "scenarios.cli", "compare", "--controllers", "passive"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    time.sleep(0.4)  # Python is up, the scientific stack is not (it takes over a second)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == ["interrupted"], err


@pytest.mark.parametrize("epoch", ["abc", "1.5", ""])
def test_a_source_date_epoch_numpy_cannot_read_is_one_line(monkeypatch, capsys, epoch):
    # NumPy's import reads it with int(): anything else was a traceback before any command
    from scenarios.cli import main

    monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)
    assert main(["scenarios"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "SOURCE_DATE_EPOCH must be whole seconds since 1970" in line
