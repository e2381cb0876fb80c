"""The tune command (scenarios/cli/tune_command.py): bad input refused before any trial,
each finished trial kept."""

import json

import pytest

from scenarios.cli import main


def test_the_cli_refuses_a_missing_tune_file(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["tune", "no-such-tune"])
    assert stop.value.code == 2
    assert "no-such-tune" in capsys.readouterr().err


def _tune_file(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(
        'scenario = "iso-c-20"\ncontroller = "lqr"\nmode = "ideal"\nduration = 2.0\n'
        "train_seeds = [0]\ntest_seeds = [7]\ntrials = 2\nseed = 3\n"
        "[search]\neffort = { low = 0.05, high = 5.0, log = true }\n"
        "[constraints]\nforce_rms = 8000.0\n",
        encoding="utf-8",
    )
    return path


def test_an_out_that_cannot_be_written_is_refused_before_the_first_trial(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder", encoding="utf-8")
    with pytest.raises(SystemExit) as stop:
        main(["tune", str(_tune_file(tmp_path)), "--out", str(blocker)])
    captured = capsys.readouterr()
    assert stop.value.code == 2 and "--out" in captured.err and "trial" not in captured.out


def test_each_finished_trial_is_kept_when_a_tune_is_cut_short(tmp_path, monkeypatch):
    """history.json after every trial: Ctrl-C after two leaves both, marked incomplete."""
    import scenarios.cli.tune_command as command

    def two_then_interrupt(spec, progress=None):
        for n in range(2):
            progress({"trial": n, "effort": 0.1 * (n + 1), "a_w": 0.2, "feasible": True})
        raise KeyboardInterrupt

    monkeypatch.setattr(command, "tune", two_then_interrupt)
    out = tmp_path / "out"
    assert main(["tune", str(_tune_file(tmp_path)), "--out", str(out)]) == 130
    kept = json.loads((out / "history.json").read_text(encoding="utf-8"))
    assert [r["trial"] for r in kept["history"]] == [0, 1] and kept["complete"] is False


@pytest.mark.slow
def test_a_finished_tune_writes_its_history_complete(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["tune", str(_tune_file(tmp_path)), "--out", str(out)]) == 0
    kept = json.loads((out / "history.json").read_text(encoding="utf-8"))
    assert len(kept["history"]) == 2 and kept["complete"] is True and kept["held_out"]
    assert (out / "tuned.toml").exists() and (out / "history.png").exists()


@pytest.mark.slow
def test_a_tune_with_no_feasible_trial_fails_and_leaves_no_design_file(tmp_path, capsys):
    path = _tune_file(tmp_path)
    path.write_text(path.read_text().replace("force_rms = 8000.0", "force_rms = 1.0"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "tuned.toml").write_text("# an old tune's file\n")  # not left to be read as this one's
    assert main(["tune", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "none of the 2 trials met the constraints" in err
    assert not (out / "tuned.toml").exists()
    assert json.loads((out / "history.json").read_text())["complete"] is True
