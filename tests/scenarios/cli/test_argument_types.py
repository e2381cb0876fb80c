"""The command line's argument types (scenarios/cli/argument_types.py): numbers and
integers refused, naming the option.
"""

from __future__ import annotations

import pytest
from refusals import FAST_STUDY, assert_cli_refuses, make_paths

_SIM = ["simulate", "--t-end", "0.2", "--plot", ""]


_CMP = ["compare", "--out", "", "--controllers", "passive", "--t-end", "0.1"]


_CMP_FIXED_STEP = ["compare", "--out", "", "--t-end", "0.1", "--engine", "fixed-step"]


_PASSIVE = [*_CMP_FIXED_STEP, "--controllers", "passive"]


_OK = "{tmp}/ok.toml"


CLI_CASES = [
    pytest.param([*_SIM, "--speed", "-5"], "--speed", id="simulate-speed-negative"),
    pytest.param([*_SIM, "--speed", "0"], "--speed", id="simulate-speed-zero"),
    pytest.param([*_SIM, "--speed", "nan"], "--speed", id="simulate-speed-nan"),
    pytest.param([*_SIM, "--speed", "inf"], "--speed", id="simulate-speed-inf"),
    pytest.param([*_SIM, "--speed", "fast"], "--speed", id="simulate-speed-text"),
    # simulate: times and tolerances
    pytest.param(["simulate", "--plot", "", "--t-end", "0"], "--t-end", id="simulate-t-end-0"),
    pytest.param(["simulate", "--plot", "", "--t-end", "inf"], "--t-end", id="simulate-t-end-inf"),
    pytest.param(
        ["simulate", "--plot", "", "--t-end", "-1"], "--t-end", id="simulate-t-end-negative"
    ),
    pytest.param([*_SIM, "--dt", "0"], "--dt", id="simulate-dt-0"),
    pytest.param([*_SIM, "--dt", "nan"], "--dt", id="simulate-dt-nan"),
    pytest.param([*_CMP, "--t-end", "0"], "--t-end", id="compare-t-end-0"),
    pytest.param([*_CMP, "--force-limit", "0"], "--force-limit", id="compare-force-limit-0"),
    pytest.param([*_CMP, "--travel-limit", "nan"], "--travel-limit", id="compare-travel-limit-nan"),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES)
def test_cli_refuses_bad_arguments(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # default outputs (report/, *.png, *.mat) land here
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


REALISM_CLI_CASES = [
    pytest.param([*_PASSIVE, "--seed", "-1"], ("--seed", ">= 0", "-1"), id="seed-negative"),
    pytest.param([*_PASSIVE, "--seed", "1.5"], ("--seed", "1.5"), id="seed-float"),
    pytest.param([*_PASSIVE, "--seed", "1e3"], ("--seed", "1e3"), id="seed-exponent"),
    pytest.param([*_PASSIVE, "--seed", "abc"], ("--seed", "abc"), id="seed-text"),
    pytest.param([*_PASSIVE, "--seed", ""], "--seed", id="seed-empty"),
    pytest.param([*_PASSIVE, "--equal-effort", "0"], ("--equal-effort", "> 0"), id="effort-0"),
    pytest.param([*_PASSIVE, "--equal-effort", "-2"], "--equal-effort", id="effort-negative"),
    pytest.param([*_PASSIVE, "--equal-effort", "nan"], "--equal-effort", id="effort-nan"),
    pytest.param([*_PASSIVE, "--equal-effort", "inf"], "--equal-effort", id="effort-inf"),
    pytest.param([*_PASSIVE, "--equal-effort", "2kN"], "--equal-effort", id="effort-with-unit"),
]


@pytest.mark.parametrize("argv, fragments", REALISM_CLI_CASES)
def test_cli_refuses_bad_realism_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


STUDY_CLI_CASES = [
    pytest.param(["study", _OK, "--workers", "0"], ("--workers", "0"), id="workers-0"),
    pytest.param(["study", _OK, "--workers", "-3"], ("--workers", "-3"), id="workers-negative"),
    pytest.param(["study", _OK, "--workers", "abc"], ("--workers", "abc"), id="workers-abc"),
    pytest.param(["study", _OK, "--workers", "1.5"], ("--workers", "1.5"), id="workers-float"),
]


@pytest.mark.parametrize("argv, fragments", STUDY_CLI_CASES)
def test_cli_refuses_bad_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path, within=FAST_STUDY)
    assert not list(tmp_path.glob("**/runs")), "runs were started before the refusal"
