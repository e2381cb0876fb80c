import json
import subprocess
import sys

import numpy as np
import pytest

from scenarios.cli import main
from scenarios.experiments.run_plan import check_run_plan
from suspension.hardware.conditions import IDEAL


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


def test_failed_integration_exits_nonzero(capsys):
    assert main(["simulate", "--formulation", "index3", "--plot", ""]) == 1
    assert "index3 integration failed at t =" in capsys.readouterr().err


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
    assert out["states"] == 20 and out["inputs"][:3] == ["a13", "a23", "a56"]
    data = load_mat(path)
    assert data["B"].shape == (20, 7) and data["output_names"] == ["seat_acc", "x13"]


def test_modes_json(capsys):
    assert main(["modes", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)
    assert len(modes) == 11
    assert any(m["body"] == "engine" and m["damping"] < 0.02 for m in modes)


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


def test_compare_rejects_unknown_controllers(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--controllers", "passive,fuzzy"])
    err = capsys.readouterr().err
    assert "--controllers" in err and "must be some of" in err and "fuzzy" in err


def test_python_and_command_line_score_the_same_window(tmp_path, capsys):
    # the scoring window is one rule of the library: a Python run with its defaults and
    # the command line's compare on the same scenario give the same scores
    from controllers import make_controller
    from scenarios import load_scenario, run_closed_loop
    from suspension import TruckModel, defaults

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


def test_controller_names_are_taken_in_any_case():
    names = check_run_plan([" Passive", "SKYHOOK"], 1.0, None, 3e4, 0.1)
    assert names == ("passive", "skyhook")
