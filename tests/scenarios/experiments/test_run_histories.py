"""The runs' time histories (scenarios/experiments/run_histories.py): one Parquet table,
each signal with its unit, the same numbers as the runs and their scorecards."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from scenarios.cli import main
from scenarios.experiments.compare import compare
from scenarios.experiments.run_histories import histories_table, write_histories
from scenarios.loop import IDEAL
from suspension import ISO8608Road
from suspension.metrics import scoring_mask


@pytest.fixture(scope="module")
def runs():
    road = ISO8608Road("C", speed=20.0, seed=3)
    return compare(
        road, ["passive", "skyhook"], 2.5, conditions=IDEAL, progress=False, engine="fixed-step"
    )


def test_the_table_holds_each_run_and_scores_back_to_its_scorecard(runs, tmp_path):
    """Read back with pandas in one line: per controller the run's own time and signals,
    and the W_k column's RMS over the scored window is the scorecard's a_w."""
    table = pd.read_parquet(write_histories(runs, tmp_path / "runs.parquet"))
    pd.testing.assert_frame_equal(table, histories_table(runs))
    assert list(table["controller"].unique()) == ["passive", "skyhook"]
    for name, run in runs.items():
        mine = table[table["controller"] == name]
        res = run.result
        assert np.array_equal(mine["t [s]"].to_numpy(), res.t)
        assert np.array_equal(mine["x13 [m]"].to_numpy(), res["x13"])
        assert np.array_equal(mine["tyre_load_rear [N]"].to_numpy(), res["tyre_load_rear"])
        assert np.array_equal(mine["p4 [rad]"].to_numpy(), res.p[:, 3])
        weighted = mine["seat_acc_wk [m/s^2]"].to_numpy()[scoring_mask(res, run.skip)]
        assert np.sqrt(np.mean(weighted**2)) == pytest.approx(run.scorecard.a_w, rel=1e-12)
    # every column but the controller names its unit
    assert all(c.endswith("]") for c in table.columns if c != "controller")


def test_compare_save_runs_writes_them_and_refuses_a_bad_file_first(tmp_path, capsys):
    argv = ["compare", "--controllers", "passive", "--t-end", "0.5", "--engine", "fixed-step"]
    path = tmp_path / "runs.parquet"
    assert main([*argv, "--ideal", "--out", "", "--save-runs", str(path)]) == 0
    assert str(path) in capsys.readouterr().out
    table = pd.read_parquet(path)
    assert set(table["controller"]) == {"passive"} and len(table) > 100
    for bad, fragment in (
        (tmp_path / "runs.csv", "must end in .parquet"),
        (tmp_path / "missing" / "runs.parquet", "does not exist"),
    ):
        with pytest.raises(SystemExit) as stop:
            main([*argv, "--out", "", "--save-runs", str(bad)])
        err = capsys.readouterr().err
        assert stop.value.code == 2 and "--save-runs" in err and fragment in err
        assert "closed-loop runs" not in err  # refused before the first run
