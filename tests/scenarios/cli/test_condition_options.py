"""The realism settings on the command line: compare's --latency, --plant-error and the rest."""

from __future__ import annotations

import json

import pytest
from cli_run import error_lines, run_cli

from scenarios.cli.condition_options import condition_settings
from scenarios.cli.parser import build_parser

FAST = ["compare", "--t-end", "2", "--engine", "fixed-step", "--out", ""]


def test_the_options_are_the_settings_by_name():
    args = build_parser().parse_args(
        [
            "compare",
            "--latency",
            "0.02",
            "--design-latency",
            "0.01",
            "--design-road-class",
            "D",
            "--plant-payload",
            "9000",
            "--plant-error",
            "d13=0.2",
            "--plant-error",
            "k10=-0.1",
        ]
    )
    assert condition_settings(args) == {
        "latency": 0.02,
        "design_latency": 0.01,
        "design_road_class": "D",
        "plant.payload": 9000.0,
        "plant.d13": 0.2,
        "plant.k10": -0.1,
    }
    assert condition_settings(build_parser().parse_args(["compare"])) == {}


def test_a_plant_the_design_was_not_told_of_is_run_and_said(capsys):
    code, raised, _ = run_cli(
        [*FAST, "--controllers", "passive,lqg", "--json", "--plant-payload", "7000"]
    )
    out = capsys.readouterr()
    assert (code, raised) == (0, "")
    report = json.loads(out.out)
    lqg = next(r for r in report["runs"] if r["controller"] == "lqg")
    assert lqg["plant_payload_kg"] == 7000.0
    assert lqg["design_payload_kg"] == 11515.0
    assert any("lqg: the plant carries 7000 kg" in w for w in report["warnings"])
    assert "warning" not in out.err  # said once, in the report's warnings


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--plant-error", "dd13=0.1"], "argument --plant-error: 'dd13' is not a truck param"),
        # a loop setting is no truck parameter (it was "unknown setting 'latency'; choose
        # from latency, …"), and a word no relative error (it was Python's float message)
        (["--plant-error", "latency=0.05"], "'latency' is not a truck parameter"),
        (["--plant-error", "d13=abc"], "d13=abc: the relative error must be a number"),
        (["--plant-error", "d13"], "argument --plant-error: must be NAME=REL"),
        (["--plant-error", "d13=2"], "--plant-error d13: plant.d13 = 2.0: the relative error"),
        (["--latency", "-0.01"], "--latency: latency = -0.01: latency must be a finite number"),
        (["--design-road-class", "Q"], "--design-road-class: design_road_class = 'Q'"),
        (["--plant-payload", "500"], "--plant-payload: plant.payload = 500.0"),
        (["--ideal", "--latency", "0.02"], "needs the realistic loop's actuators"),
        (["--actuator-bandwidth", "1e9"], "bandwidth_hz must be at most 1000 Hz"),
    ],
)
def test_a_bad_setting_is_one_line_naming_the_option(capsys, argv, fragment):
    code, raised, _ = run_cli([*FAST, "--controllers", "passive", *argv])
    err = capsys.readouterr().err
    assert (code, raised) == (2, "")
    lines = error_lines(err)
    assert len(lines) == 1 and fragment in lines[0], err


def test_a_design_its_solver_cannot_make_for_the_conditions_is_one_line(capsys):
    # sensor noise a million times the catalogue's: the Kalman filter's Riccati has no
    # accurate solution (it was slycot's SlycotResultWarning, raised as a traceback)
    code, raised, _ = run_cli([*FAST, "--controllers", "lqg", "--noise-scale", "1e6"])
    err = capsys.readouterr().err
    assert (code, raised) == (2, "")
    lines = error_lines(err)
    assert len(lines) == 1 and "design 'lqg' could not be made for these conditions" in lines[0]


def test_a_warning_the_runs_give_is_in_the_json_and_said_once(capsys):
    # ISO C at 20 m/s is 500 m long: a 30 s run drives its last 5 s on flat road
    code, raised, _ = run_cli(
        ["compare", "--t-end", "30", "--engine", "fixed-step", "--out", ""]
        + ["--controllers", "passive,skyhook", "--json"]
    )
    out = capsys.readouterr()
    assert (code, raised) == (0, "")
    said = [w for w in json.loads(out.out)["warnings"] if "road is 500 m long" in w]
    assert len(said) == 1  # both runs warned: one line
    assert "road is 500 m long" not in out.err  # said in the report, not as a Python warning
