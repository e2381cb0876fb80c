"""The commands (scenarios/cli/commands.py): what each prints and writes, and the
arguments each refuses once parsed, in one line.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from refusals import FAST_STUDY, assert_cli_refuses, make_paths

from controllers import make_controller
from scenarios.cli import main
from suspension import TruckModel
from suspension.hardware.conditions import IDEAL

_SIM = ["simulate", "--t-end", "0.2", "--plot", ""]


_CMP = ["compare", "--out", "", "--controllers", "passive", "--t-end", "0.1"]


_CMP_FIXED_STEP = ["compare", "--out", "", "--t-end", "0.1", "--engine", "fixed-step"]


def test_equilibrium_json(capsys):
    assert main(["equilibrium", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lambda"] == pytest.approx(-68000.7009, rel=1e-6)
    assert set(out["Feq"]) == {"10", "20", "13", "23", "34", "43", "35", "53", "56", "37"}
    assert out["max_residual"] < 1e-6


def test_simulate_json_csv_and_plot(tmp_path, capsys):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code = main(["simulate", "--t-end", "2", "--json", "--save", str(csv), "--plot", str(png)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "steps",
        "rhs_evals",
        "jac_evals",
        "max_constraint_residual",
        "wall_s",
        "lambda_equilibrium",
        "seat_acc_rms",
        "tyre_load_dyn_peak_rear",
    ):
        assert key in out
    assert out["steps"] > 0 and out["max_constraint_residual"] < 1e-6
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape[0] == 201
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out["csv"] == str(csv) and out["plot"] == str(png)
    # no file asked for: null for both (--plot '' gave "", no --save gave null)
    assert main(["simulate", "--t-end", "0.5", "--json", "--plot", ""]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["csv"] is None and out["plot"] is None


@pytest.mark.parametrize("road", ["iso:C", "bump", "pothole"])
def test_simulate_other_roads(road, capsys):
    assert (
        main(
            [
                "simulate",
                "--road",
                road,
                "--speed",
                "15",
                "--t-end",
                "1",
                "--plot",
                "",
                "--formulation",
                "state-space",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["speed"] == 15.0 and out["seat_acc_peak"] > 0


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["simulate", "--road", "iso:Q"], "road_class must be one of"),
        (["simulate", "--speed", "-3"], "--speed: must be a finite number > 0"),
        (["simulate", "--formulation", "index9"], "invalid choice"),
        (
            ["compare", "--controllers", "lq-preview", "--sample-time", "0.012", "--t-end", "1"],
            "--sample-time: lq-preview previews whole samples",
        ),
    ],
)
def test_bad_arguments_exit_with_a_clear_message(argv, fragment, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert fragment in capsys.readouterr().err


def test_a_comparison_whose_run_fails_names_the_controller(tmp_path, capsys):
    scenario = tmp_path / "index3.toml"
    scenario.write_text(
        '[road]\ntype = "iso"\nclass = "C"\nspeed = 20.0\n[run]\nduration = 1.0\n'
        'formulation = "index3"\n[controllers]\nnames = ["passive"]\n'
    )
    argv = ["compare", "--scenario", str(scenario), "--engine", "adaptive", "--out", ""]
    assert main([*argv, "--json"]) == 1
    err = capsys.readouterr().err
    assert "the run of 'passive': index3 integration failed at t =" in err


def test_failed_integration_exits_nonzero(capsys):
    assert main(["simulate", "--formulation", "index3", "--plot", ""]) == 1
    assert "index3 integration failed at t =" in capsys.readouterr().err


def test_linearize_mat_alone_writes_the_default_file_and_replaces_an_older_one(
    tmp_path, monkeypatch, capsys
):
    from suspension.analysis.mat_export import load_mat

    monkeypatch.chdir(tmp_path)
    (tmp_path / "truck_linear.mat").write_bytes(b"an older file")
    assert main(["linearize", "--mat"]) == 0  # the help's default, as --mat alone
    capsys.readouterr()
    assert load_mat(tmp_path / "truck_linear.mat")["A"].shape == (20, 20)
    assert "replaced if it exists" in _help_of("linearize")


def _help_of(command: str) -> str:
    from scenarios.cli.parser import build_parser

    parser = build_parser()
    action = next(a for a in parser._subparsers._group_actions if a.dest == "command")
    return action.choices[command].format_help()


def test_every_command_states_that_it_replaces_its_outputs():
    from scenarios.cli.parser import build_parser

    assert "replaces the files it writes" in build_parser().format_help()
    for command in ("simulate", "linearize", "modes", "compare", "codegen", "fmu", "paper"):
        assert "replaced" in _help_of(command), command


def test_linearize_writes_a_mat_file(tmp_path, capsys):
    from suspension.analysis.mat_export import load_mat

    path = tmp_path / "lin.mat"
    assert (
        main(
            [
                "linearize",
                "--mat",
                str(path),
                "--actuators",
                "13,23,56",
                "--outputs",
                "seat_acc,x13",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["states"] == 20
    assert out["inputs"] == [
        "u_rear",
        "u_front",
        "u_rear_dot",
        "u_front_dot",
        "actuator13",
        "actuator23",
        "actuator56",
    ]
    data = load_mat(path)
    assert data["input_names"] == out["inputs"]  # what is printed is what is written
    assert data["B"].shape == (20, 7) and data["output_names"] == ["seat_acc", "x13"]


def test_modes_json(capsys):
    assert main(["modes", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)
    assert len(modes) == 11
    assert any(m["body"] == "engine" and m["damping"] < 0.02 for m in modes)


@pytest.mark.slow
def test_compare_json_and_report(tmp_path, capsys):
    out_dir = tmp_path / "cmp"
    assert (
        main(
            [
                "compare",
                "--road",
                "bump",
                "--t-end",
                "2",
                "--controllers",
                "passive,lqr",
                "--json",
                "--out",
                str(out_dir),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    names = [r["controller"] for r in out["runs"]]
    assert names == ["passive", "lqr"]
    assert all(r["a_w"] > 0 for r in out["runs"])
    for name in ("comparison.png", "scorecard.png", "scorecard.csv", "scorecard.md"):
        assert (out_dir / name).stat().st_size > 100
    md = (out_dir / "scorecard.md").read_text()
    assert "| passive |" in md and "| lqr |" in md


@pytest.mark.slow
def test_compare_runs_a_named_scenario_with_mpc(tmp_path, capsys):
    assert (
        main(
            [
                "compare",
                "--scenario",
                "large-bump",
                "--t-end",
                "1",
                "--controllers",
                "passive,mpc",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "scenario large-bump" in text and "mpc" in text
    rows = (tmp_path / "r" / "scorecard.csv").read_text().splitlines()
    assert rows[0].startswith("controller,") and "solve_median_s" in rows[0]
    assert len(rows) == 3


def test_compare_with_an_unknown_scenario_fails_clearly(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--scenario", "moon-dust"])
    assert "unknown scenario 'moon-dust'" in capsys.readouterr().err


def test_compare_says_a_scenarios_formulation_the_engine_does_not_integrate(tmp_path, capsys):
    # the fixed-step engine integrates the state-space form: a scenario asking for the
    # DAE is refused in one line, not run in another form without a word
    scenario = tmp_path / "dae.toml"
    scenario.write_text(
        '[road]\ntype = "flat"\n[run]\nduration = 0.4\nformulation = "ggl"\n'
        '[controllers]\nnames = ["passive"]\n'
    )
    argv = ["compare", "--scenario", str(scenario), "--out", ""]
    with pytest.raises(SystemExit):
        main([*argv, "--engine", "fixed-step"])
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "run.formulation = 'ggl' asks for another" in err and "--engine adaptive" in err
    assert main([*argv, "--engine", "adaptive", "--json"]) == 0


def test_compare_rejects_unknown_controllers(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--controllers", "passive,fuzzy"])
    err = capsys.readouterr().err
    assert "--controllers" in err and "fuzzy" in err
    assert "is not a design: choose from passive" in err


@pytest.mark.slow
def test_python_and_command_line_score_the_same_window(tmp_path, capsys):
    # the scoring window is one rule of the library: a Python run with its defaults and
    # the command line's compare on the same scenario give the same scores
    from scenarios import load_scenario, run_closed_loop
    from suspension import defaults

    sc = load_scenario("iso-c-20")  # the default window: no skip of its own
    assert (
        main(
            [
                "compare",
                "--scenario",
                "iso-c-20",
                "--controllers",
                "passive,skyhook",
                "--t-end",
                "2",
                "--out",
                "",
                "--ideal",
                "--json",
            ]
        )
        == 0
    )
    cli = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    model = TruckModel()
    for name in ("passive", "skyhook"):
        run = run_closed_loop(
            model,
            sc.road,
            make_controller(name, model, sc.road, conditions=IDEAL),
            2.0,
            conditions=IDEAL,
        )
        assert run.skip == defaults.scoring_skip(2.0) == cli[name]["skip_s"] > 0
        assert run.scorecard.a_w == pytest.approx(cli[name]["a_w"], rel=1e-9)


def test_simulate_says_when_the_numbers_are_not_physical(capsys):
    # a 50 mm bump at 20 m/s throws the passive truck's wheels: the linear tyres pull
    assert main(["simulate", "--road", "bump", "--t-end", "3", "--plot", "", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert any("tyre load falls to" in w for w in out["warnings"])
    assert main(["simulate", "--road", "paper", "--t-end", "2", "--plot", "", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["warnings"] == []


@pytest.mark.slow
def test_compare_json_says_what_each_controller_knew(capsys):
    import json

    from scenarios.cli import main

    args = ["compare", "--controllers", "passive,lqg,mpc", "--t-end", "0.6", "--out", ""]
    args += ["--engine", "fixed-step", "--json"]
    assert main(args) == 0
    runs = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    lqg, mpc = runs["lqg"], runs["mpc"]
    assert lqg["mode"] == mpc["mode"] == "realistic"
    assert lqg["latency_s"] == 0.01 and lqg["actuator_bandwidth_hz"] == 10.0
    assert lqg["estimator"] == "kalman" and mpc["estimator"] == "ekf"
    assert "seat_acc" in lqg["sensors"] and mpc["preview_m"] == 15.0 and lqg["preview_m"] == 0.0
    assert set(mpc["estimation_error_rms"]) >= {"v3", "v9"}
    assert 0.0 <= runs["passive"]["lift_off_fraction"] <= 1.0
    assert main([*args, "--ideal"]) == 0
    ideal = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    assert ideal["mpc"]["mode"] == "ideal" and ideal["mpc"]["sensors"] is None
    assert ideal["mpc"]["preview_m"] is None and ideal["mpc"]["estimation_error_rms"] is None


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--t-end", "0.2", "--plot", "{tmp}/locked/x.png"],
        ["compare", "--out", "{tmp}/locked/report"],
        ["linearize", "--mat", "{tmp}/locked/model.mat"],
    ],
    ids=["simulate-plot", "compare-out", "linearize-mat"],
)
def test_cli_refuses_a_folder_it_cannot_write(argv, tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert_cli_refuses(argv, ("{tmp}/locked", "writable"), capsys, tmp_path)
    finally:
        locked.chmod(0o700)


def test_cli_loose_rtol_is_accepted_with_a_warning(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--t-end", "0.2", "--plot", "", "--rtol", "1"]) == 0
    out = capsys.readouterr().out  # among the run's warning lines, after its summary
    assert any(line.startswith("warning: ") and "rtol" in line for line in out.splitlines())


def test_equal_effort_without_a_tunable_controller_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [*_CMP_FIXED_STEP, "--controllers", "passive,skyhook", "--equal-effort", "2"]
    assert_cli_refuses(argv, ("--equal-effort", "lqr"), capsys)


def test_equal_effort_above_the_force_limit_names_the_flags(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [
        *_CMP_FIXED_STEP,
        "--controllers",
        "lqr",
        "--equal-effort",
        "20",
        "--force-limit",
        "10000",
    ]
    assert_cli_refuses(argv, ("--equal-effort", "--force-limit"), capsys)


def test_realistic_sample_time_within_the_latency_names_the_flag(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [*_CMP_FIXED_STEP, "--controllers", "lqr", "--sample-time", "0.01"]
    assert_cli_refuses(argv, ("--sample-time", "--ideal"), capsys)


CLI_CASES = [
    # simulate: road and speed
    pytest.param([*_SIM, "--road", "iso:Z"], "--road", id="simulate-road-iso-Z"),
    pytest.param([*_SIM, "--road", "nowhere"], "--road", id="simulate-road-nowhere"),
    pytest.param([*_SIM, "--road", "iso"], "--road", id="simulate-road-iso-no-class"),
    pytest.param(
        ["simulate", "--plot", "", "--t-end", "1e9"],
        ("--t-end", "5e+06"),
        id="simulate-t-end-1e9-too-many-points",
    ),
    pytest.param([*_SIM, "--dt", "5"], "--dt", id="simulate-dt-longer-than-run"),
    # simulate: paths it would write
    pytest.param(
        [*_SIM, "--save", "{tmp}/nowhere/run.csv"],
        "{tmp}/nowhere",
        id="simulate-save-missing-folder",
    ),
    pytest.param(
        [*_SIM, "--save", "{tmp}/a_folder"], "{tmp}/a_folder", id="simulate-save-is-a-folder"
    ),
    pytest.param(
        [*_SIM, "--save", "{tmp}/folder.csv"],
        "{tmp}/folder.csv",
        id="simulate-save-folder-named-csv",
    ),
    pytest.param(
        [*_SIM, "--save", "{tmp}/a_file/run.csv"],
        "{tmp}/a_file",
        id="simulate-save-parent-is-a-file",
    ),
    pytest.param(
        ["simulate", "--t-end", "0.2", "--plot", "{tmp}/nowhere/x.png"],
        "{tmp}/nowhere",
        id="simulate-plot-missing-folder",
    ),
    pytest.param(
        ["simulate", "--t-end", "0.2", "--plot", "{tmp}/folder.png"],
        "{tmp}/folder.png",
        id="simulate-plot-is-a-folder",
    ),
    pytest.param(
        ["simulate", "--t-end", "0.2", "--plot", "{tmp}/run.txt"],
        ("--plot", "{tmp}/run.txt"),
        id="simulate-plot-unsupported-suffix",
    ),
    # linearize
    pytest.param(
        ["linearize", "--outputs", "seat_acc,seat_acc"],
        "--outputs",
        id="linearize-outputs-duplicated",
    ),
    pytest.param(["linearize", "--outputs", "nosuch"], "--outputs", id="linearize-outputs-unknown"),
    pytest.param(["linearize", "--outputs", ""], "--outputs", id="linearize-outputs-empty"),
    pytest.param(["linearize", "--actuators", "99"], "--actuators", id="linearize-actuators-99"),
    pytest.param(
        ["linearize", "--actuators", "13,13"], "--actuators", id="linearize-actuators-duplicated"
    ),
    pytest.param(
        ["linearize", "--mat", "{tmp}/model.txt"],
        ("--mat", ".mat"),
        id="linearize-mat-wrong-suffix",
    ),
    pytest.param(
        ["linearize", "--mat", "{tmp}/nowhere/model.mat"],
        "{tmp}/nowhere",
        id="linearize-mat-missing-folder",
    ),
    pytest.param(
        ["linearize", "--mat", "{tmp}/folder.mat"],
        "{tmp}/folder.mat",
        id="linearize-mat-is-a-folder",
    ),
    # modes, paper
    pytest.param(
        ["modes", "--plot", "{tmp}/nowhere/modes.png"],
        "{tmp}/nowhere",
        id="modes-plot-missing-folder",
    ),
    pytest.param(
        ["modes", "--plot", "{tmp}/folder.png"], "{tmp}/folder.png", id="modes-plot-is-a-folder"
    ),
    pytest.param(
        ["modes", "--plot", "{tmp}/modes.txt"],
        ("--plot", "{tmp}/modes.txt"),
        id="modes-plot-unsupported-suffix",
    ),
    pytest.param(
        ["paper", "--plot", "{tmp}/nowhere/paper.png"],
        "{tmp}/nowhere",
        id="paper-plot-missing-folder",
    ),
    pytest.param(
        ["paper", "--plot", "{tmp}/a_file/paper.png"],
        "{tmp}/a_file",
        id="paper-plot-parent-is-a-file",
    ),
    pytest.param(
        ["paper", "--plot", "{tmp}/paper.txt"],
        ("--plot", "{tmp}/paper.txt"),
        id="paper-plot-unsupported-suffix",
    ),
    # compare: controllers
    pytest.param(
        ["compare", "--out", "", "--controllers", ""],
        "--controllers",
        id="compare-controllers-empty",
    ),
    pytest.param(
        ["compare", "--out", "", "--controllers", "lqr,,pid"],
        "--controllers",
        id="compare-controllers-unknown-pid",
    ),
    pytest.param(
        ["compare", "--out", "", "--t-end", "0.1", "--controllers", "passive,passive"],
        "--controllers",
        id="compare-controllers-duplicated",
    ),
    # compare: road, speed, scenario
    pytest.param(
        ["compare", "--out", "", "--speed", "10"],
        ("--speed", "--road"),
        id="compare-speed-without-road",
    ),
    pytest.param([*_CMP, "--road", "iso:Z"], "--road", id="compare-road-iso-Z"),
    pytest.param(
        ["compare", "--out", "", "--scenario", "nosuch"], "nosuch", id="compare-scenario-nosuch"
    ),
    pytest.param(
        ["compare", "--out", "", "--scenario", "{tmp}/missing.toml"],
        "{tmp}/missing.toml",
        id="compare-scenario-file-missing",
    ),
    pytest.param(
        ["compare", "--out", "", "--scenario", "{tmp}/a_folder"],
        "{tmp}/a_folder",
        id="compare-scenario-is-a-folder",
    ),
    # compare: run settings
    pytest.param(
        ["compare", "--out", "", "--sample-time", "100", "--t-end", "1"],
        "--sample-time",
        id="compare-sample-time-longer-than-run",
    ),
    pytest.param(
        ["compare", "--out", "", "--t-end", "0.01", "--engine", "fixed-step"],
        "--t-end",
        id="compare-t-end-shorter-than-a-sample",
    ),
    pytest.param(
        [*_CMP, "--sample-time", "0.003"],
        "--sample-time",
        id="compare-sample-time-not-multiple-of-output-interval",
    ),
    pytest.param(
        ["compare", "--out", "", "--controllers", "passive", "--t-end", "1e9"],
        "--t-end",
        id="compare-t-end-1e9",
    ),
    # compare: the report folder
    pytest.param(["compare", "--out", "{tmp}/a_file"], "{tmp}/a_file", id="compare-out-is-a-file"),
    pytest.param(
        ["compare", "--out", "{tmp}/a_file/report"],
        "{tmp}/a_file",
        id="compare-out-parent-is-a-file",
    ),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES)
def test_cli_refuses_bad_arguments(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # default outputs (report/, *.png, *.mat) land here
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


REALISM_CLI_CASES = [
    pytest.param(
        [*_CMP_FIXED_STEP, "--controllers", "lqr", "--equal-effort", "30"],
        ("--equal-effort", "--force-limit", "30 kN"),
        id="effort-at-the-force-limit",
    ),
    pytest.param(
        [*_CMP_FIXED_STEP, "--controllers", "mpc", "--sample-time", "0.004"],
        ("latency", "sample_time = 0.004"),
        id="realistic-mpc-sampled-faster-than-the-latency",
    ),
]


@pytest.mark.parametrize("argv, fragments", REALISM_CLI_CASES)
def test_cli_refuses_bad_realism_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path)


STUDY_CLI_CASES = [
    pytest.param(
        [
            *("compare", "--out", "", "--engine", "fixed-step", "--controllers", "passive"),
            *("--t-end", "1", "--sample-time", "0.003"),
        ],
        "--sample-time",
        id="fixed-step-sample-time-not-multiple",
    ),
    pytest.param(
        [
            *("compare", "--out", "", "--engine", "fixed-step", "--controllers", "passive"),
            *("--t-end", "1e9"),
        ],
        "--t-end",
        id="fixed-step-t-end-1e9",
    ),
]


@pytest.mark.parametrize("argv, fragments", STUDY_CLI_CASES)
def test_cli_refuses_bad_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    make_paths(tmp_path)
    assert_cli_refuses(argv, fragments, capsys, tmp_path, within=FAST_STUDY)
    assert not list(tmp_path.glob("**/runs")), "runs were started before the refusal"


def test_a_seed_with_ideal_is_said_to_do_nothing(capsys):
    from scenarios.cli import main

    args = ["compare", "--controllers", "passive", "--t-end", "0.2", "--out", ""]
    args += ["--engine", "fixed-step", "--ideal"]
    assert main([*args, "--json", "--seed", "5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert any(w.startswith("--seed 5 does nothing with --ideal") for w in out["warnings"])
    assert main([*args, "--json"]) == 0
    assert not json.loads(capsys.readouterr().out)["warnings"]
    assert main([*args, "--seed", "5"]) == 0
    assert "warning: --seed 5 does nothing with --ideal" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, said",
    [
        (["compare", "--t-end", "-1"], "--t-end: must be a finite number > 0"),
        (["compre"], "invalid choice: 'compre'"),
        ([], "required: command"),
    ],
)
def test_a_bad_argument_is_one_line_not_under_the_usage_block(argv, said, capsys):
    """argparse printed 29 lines of usage above the one line that said what was wrong."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and said in err and "--help" in err
    assert len(err.strip().splitlines()) == 1 and "usage:" not in err, err


@pytest.mark.parametrize("name", ["run.parquet", "run.json", "run.mat"])
def test_simulate_save_refuses_a_name_of_another_format(tmp_path, name, capsys):
    """It wrote CSV under a .parquet name, which pandas.read_parquet then failed on."""
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--t-end", "0.5", "--plot", "", "--save", str(tmp_path / name)])
    assert stop.value.code == 2 and "must end in .csv" in capsys.readouterr().err
    assert not (tmp_path / name).exists()


def test_simulate_refuses_a_dt_that_does_not_divide_the_run(capsys):
    """--dt 0.3 over 1 s gave outputs 0.333 s apart without a word."""
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--t-end", "1", "--dt", "0.3", "--plot", ""])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "--dt" in err and "does not divide" in err


def test_simulate_names_speed_for_a_bad_speed(capsys):
    """--speed 70 was refused as "--road: speed must be ..."."""
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--speed", "70", "--plot", ""])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "--speed: speed" in err and "--road" not in err


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--t-end", "0.5", "--save", "/proc/x.csv"],
        ["linearize", "--mat", "/proc/x.mat"],
        ["compare", "--out", "/proc/report"],
        ["fmu", "/proc/x.fmu"],
    ],
)
def test_a_read_only_file_system_is_refused_before_any_work(argv, capsys, tmp_path, monkeypatch):
    """Root's os.access calls /proc writable: the work ran and only its writing failed
    (exit 1, naming the FMU's temporary file).  A real write is tried first now."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "/proc" in err and "not writable" in err, err
    assert not list(tmp_path.iterdir()), "work was done before the refusal"
