"""A design of the user's, from a module outside the package, everywhere a built-in goes:
``compare``, a scenario file, a study (its gain as an axis), ``tune`` and the tuned
file back through ``compare`` — each number equal to the same design run from Python.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from controllers import DESIGNS, Controller, get_design, make_controller, register_design
from scenarios.cli import main
from scenarios.loop import design_and_run, run_closed_loop
from suspension import TruckModel, __version__
from suspension.hardware.conditions import REALISTIC
from suspension.roads import ISO8608Road

MODULE = '''
"""A skyhook-groundhook law: the user's own design."""
import dataclasses
from dataclasses import dataclass

import numpy as np

from controllers import Controller


@dataclass(frozen=True)
class HybridGains:
    gain: float = 1.0
    blend: float = 0.8

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)


class SkyGroundhook(Controller):
    """a = g (b c_sky v_chassis - (1 - b) c_ground v_axle), v_axle from the travel."""

    design_name = "sky-ground"
    default_weights = HybridGains()
    tunable_weights = ("gain",)
    covers = "any"

    def __init__(self, model, sample_time, gains):
        signals = ["chassis_vel_rear", "chassis_vel_front", "x13", "x23"]
        super().__init__(model, signals, sample_time)
        self.gains = gains
        self._last = None

    def reset_state(self):
        self._last = None

    def update(self, t, y):
        y = np.asarray(y)
        v, x = y[:2], y[2:]
        dx = np.zeros(2) if self._last is None else (x - self._last) / self.sample_time
        self._last = x
        g, b = self.gains.gain, self.gains.blend
        return g * (b * 60e3 * v - (1 - b) * 10e3 * (v - dx))


def broken(request):
    """A design whose build fails."""
    raise ZeroDivisionError("the user's bug")


class TooFast(SkyGroundhook):
    """Ignores the rate it is asked for."""

    design_name = "too-fast"

    def __init__(self, model, sample_time, gains):
        super().__init__(model, 0.01, gains)


class ReadsTheTruth(SkyGroundhook):
    design_name = "reads-truth"

    def __init__(self, model, sample_time, gains):
        Controller.__init__(self, model, ["p3"], sample_time)
        self.gains = gains


class LinearWrong(SkyGroundhook):
    """Says it is a linear law it is not."""

    design_name = "linear-wrong"

    def linear_form(self):
        from suspension.simulation.engine import LinearFeedback

        return LinearFeedback.build(self.measurements, 2, D=np.zeros((2, 4)))


class RaisesInUpdate(SkyGroundhook):
    design_name = "raises-in-update"

    def update(self, t, y):
        if t > 0.1:
            raise ZeroDivisionError("the user's bug")
        return super().update(t, y)


class NaNInUpdate(SkyGroundhook):
    design_name = "nan-in-update"

    def update(self, t, y):
        if t > 0.1:
            return np.full(2, np.nan)
        return super().update(t, y)


# a design the module registers as it is imported, then named by its path
from controllers import register_design  # noqa: E402

REGISTERED = register_design(
    "registered-at-import",
    lambda r: SkyGroundhook(r.model, r.sample_time, r.weights),
    weights=HybridGains(),
    covers="any",
)


def _sized_by_the_limit(r):
    if r.force_limit is not None and r.force_limit < 10e3:
        raise ValueError(f"force_limit must be at least 10 kN, got {r.force_limit:g} N")
    return SkyGroundhook(r.model, r.sample_time, r.weights)


WANTS_FORCE = register_design(
    "wants-force", _sized_by_the_limit, weights=HybridGains(), covers="any"
)
'''

SCENARIO = """
description = "ISO C, 2 s, the user's design and a variant"
[road]
type = "iso"
class = "C"
speed = 20.0
[run]
duration = 2.0
[controllers]
names = ["passive", "mine_designs:SkyGroundhook"]
[[controllers.design]]
name = "sg-strong"
design = "mine_designs:SkyGroundhook"
weights = { gain = 2.0 }
"""

ROAD = dict(road_class="C", speed=20.0)


@pytest.fixture
def user(tmp_path, monkeypatch):
    """A folder with the user's module, scenario, study and tune files, as cwd; the
    registry as it was afterwards."""
    (tmp_path / "mine_designs.py").write_text(textwrap.dedent(MODULE))
    (tmp_path / "mine.toml").write_text(SCENARIO)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    before = dict(DESIGNS)
    yield tmp_path
    DESIGNS.clear()
    DESIGNS.update(before)


def _python_a_w(gain: float, seed: int = 0, duration: float = 2.0) -> float:
    """The same law registered from Python (not imported), run by design_and_run."""
    import mine_designs

    if "sg-python" not in DESIGNS:
        register_design(
            "sg-python",
            lambda r: mine_designs.SkyGroundhook(r.model, r.sample_time, r.weights),
            weights=mine_designs.HybridGains(),
            covers="any",
        )
    run = design_and_run(
        "sg-python",
        TruckModel(),
        ISO8608Road(**ROAD, seed=seed),
        duration,
        seed=seed,
        weights=mine_designs.HybridGains(gain=gain),
        engine="fixed-step",
    )
    return run.scorecard.a_w


def _one_line_error(argv, capsys) -> str:
    """The one line a refused command prints (its exit code not 0)."""
    try:
        code = main(argv)
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code not in (0, None) and len(err.strip().splitlines()) == 1, err
    return err


def _compare(args, capsys) -> dict[str, float]:
    code = main(["compare", "--json", "--out", "", "--engine", "fixed-step", *args])
    assert code == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    return {r["controller"]: r["a_w"] for r in runs}


def test_a_design_from_a_module_runs_in_compare_and_a_scenario_file_as_from_python(user, capsys):
    got = _compare(["--controllers", "passive,mine_designs:SkyGroundhook", "--t-end", "2"], capsys)
    assert got["sky-ground"] == pytest.approx(_python_a_w(1.0), rel=1e-12)
    assert got["sky-ground"] < 0.95 * got["passive"]  # the law does something
    got = _compare(["--scenario", "mine.toml"], capsys)
    assert list(got) == ["passive", "sky-ground", "sg-strong"]
    assert got["sg-strong"] == pytest.approx(_python_a_w(2.0), rel=1e-12)
    assert got["sg-strong"] != pytest.approx(got["sky-ground"], rel=1e-3)


def test_a_study_of_the_users_design_over_seeds_and_its_gain(user, capsys):
    (user / "mine-study.toml").write_text(
        'scenario = "mine.toml"\n'
        'controllers = ["mine_designs:SkyGroundhook"]\n'
        '[axes]\n"road.seed" = [0, 1, 2]\n"sky-ground.gain" = [0.5, 2.0]\n'
    )
    # two worker processes: the design travels with its tasks to processes that never
    # imported the user's module
    code = main(["study", "mine-study.toml", "--out", "st", "--workers", "2", "--json"])
    assert code == 0
    capsys.readouterr()
    rows = pd.read_parquet(user / "st" / "results.parquet")
    assert len(rows) == 6 and (rows["error"] == "").all()
    for _, row in rows.iterrows():
        expected = _python_a_w(row["sky-ground.gain"], int(row["road.seed"]))
        assert row["a_w"] == pytest.approx(expected, rel=1e-12)


def test_a_tune_of_the_users_design_writes_a_file_compare_takes_as_it_is(user, capsys):
    (user / "mine-tune.toml").write_text(
        'scenario = "mine.toml"\ncontroller = "mine_designs:SkyGroundhook"\n'
        "duration = 2.0\ntrain_seeds = [0]\ntest_seeds = [100]\ntrials = 5\n"
        "[search]\ngain = { low = 0.2, high = 5.0, log = true }\n"
        "[constraints]\nforce_rms = 8000.0\n"
    )
    assert main(["tune", "mine-tune.toml", "--out", "tn", "--json"]) == 0
    capsys.readouterr()
    text = (user / "tn" / "tuned.toml").read_text()
    history = json.loads((user / "tn" / "history.json").read_text())["history"]
    assert len(history) == 5
    got = _compare(["--scenario", "mine.toml", "--controllers", "passive,tn/tuned.toml"], capsys)
    import tomllib

    gain = tomllib.loads(text)["controllers"]["design"][0]["weights"]["gain"]
    assert 0.2 <= gain <= 5.0
    assert got["sky-ground-tuned"] == pytest.approx(_python_a_w(gain), rel=1e-12)


@pytest.mark.parametrize(
    "controllers, fragments",
    [
        ("nowhere_module:X", ["cannot import module 'nowhere_module'", "ModuleNotFoundError"]),
        ("mine_designs:Missing", ["module 'mine_designs' has no attribute 'Missing'"]),
        ("mine_designs:HybridGains", ["HybridGains", "not a controllers.Controller subclass"]),
        ("mine_designs", ["'mine_designs' is not a design", "module:attribute"]),
        ("mine_designs:broken", ["'broken'", "raised while building", "ZeroDivisionError"]),
        ("mine_designs:TooFast", ["'too-fast'", "sampling every 0.01 s", "asked for 0.02 s"]),
        ("mine_designs:ReadsTheTruth", ["'reads-truth' reads ['p3']", "no sensor measures"]),
        ("lqr=mine_designs:SkyGroundhook", ["'lqr' is a built-in design"]),
        ("mine_designs:LinearWrong", ["'linear-wrong'", "linear_form() is not its update()"]),
    ],
)
def test_compare_refuses_a_bad_design_in_one_line(user, capsys, controllers, fragments):
    err = _one_line_error(
        ["compare", "--out", "", "--t-end", "0.2", "--controllers", controllers], capsys
    )
    for fragment in fragments:
        assert fragment in err, err


@pytest.mark.parametrize(
    "table, fragments",
    [
        ("weights = { gian = 2.0 }", ["weights ['gian'] are not weights", "['gain', 'blend']"]),
        ('weights = { gain = "big" }', ["weights.gain must be a number"]),
        ('colour = "red"', ["keys ['colour'] of design 'sg-strong' are not allowed"]),
        ("sample_time = -1.0", ["sample_time"]),
    ],
)
def test_a_scenario_refuses_a_bad_design_table_naming_it(user, capsys, table, fragments):
    text = SCENARIO.replace("weights = { gain = 2.0 }", table)
    (user / "bad.toml").write_text(text)
    err = _one_line_error(["compare", "--out", "", "--scenario", "bad.toml"], capsys)
    assert "bad.toml" in err and "sg-strong" in err
    for fragment in fragments:
        assert fragment in err, err


def test_a_design_file_of_another_toolkit_version_is_refused(user, capsys):
    (user / "old.toml").write_text(
        'toolkit_version = "0.0.1"\n[[controllers.design]]\nname = "lqr-old"\ndesign = "lqr"\n'
    )
    err = _one_line_error(["compare", "--out", "", "--controllers", "passive,old.toml"], capsys)
    assert "'0.0.1'" in err and repr(__version__) in err and "tune it again" in err


def test_an_installed_packages_entry_point_names_a_design(user):
    info = user / "mine_pkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mine-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[truck_suspension.designs]\nep-sky = mine_designs:SkyGroundhook\n"
    )
    design = get_design("EP-Sky")
    assert design.name == "ep-sky" and "entry point" in design.origin
    assert design.tunable == ("gain",)
    controller = make_controller("ep-sky", TruckModel())
    assert controller.name == "ep-sky" and controller.sample_time == REALISTIC.sample_time


def test_a_hand_made_controller_runs_at_the_conditions_rate_unless_the_run_asks(user):
    import mine_designs

    fast = mine_designs.SkyGroundhook(TruckModel(), 0.01, mine_designs.HybridGains())
    road = ISO8608Road(**ROAD)
    with pytest.raises(ValueError, match=r"every 0\.01 s.*every 0\.02 s.*sample_time=None"):
        run_closed_loop(TruckModel(), road, fast, 0.5)
    own = run_closed_loop(
        TruckModel(), road, fast, 0.5, conditions=REALISTIC.replace(sample_time=None)
    )
    assert own.scorecard.actuator_rms > 0


def test_a_controller_subclass_is_a_controller_the_registry_builds(user):
    """The class's declared attributes become its registration."""
    from controllers.design_sources import import_design

    design = import_design("mine_designs:SkyGroundhook")
    assert design.name == "sky-ground" and design.covers == "any"
    assert design.weights.gain == 1.0 and design.tunable == ("gain",)
    again = import_design("mine_designs:SkyGroundhook")  # the same source again
    assert again is DESIGNS["sky-ground"]
    assert isinstance(make_controller("sky-ground", TruckModel()), Controller)
    assert Path(design.origin).name == "mine_designs:SkyGroundhook"


def test_the_python_functions_take_a_design_by_its_import_path(user):
    """The guide says module:attribute works from Python: make_controller, design_and_run
    and compare refused it as an unknown controller."""
    from scenarios import design_and_run
    from scenarios.experiments.compare import compare

    road = ISO8608Road("C", speed=20.0, length=100.0)
    built = make_controller("mine_designs:SkyGroundhook", TruckModel(), road)
    assert built.name == "sky-ground"
    run = design_and_run("mine_designs:SkyGroundhook", TruckModel(), road, 1.0, engine="fixed-step")
    same = design_and_run("sky-ground", TruckModel(), road, 1.0, engine="fixed-step")
    assert run.scorecard.a_w == same.scorecard.a_w
    # one string is a comma-separated list, as on the command line
    runs = compare(
        road, "passive, mine_designs:SkyGroundhook", 1.0, progress=False, engine="fixed-step"
    )
    assert list(runs) == ["passive", "mine_designs:SkyGroundhook"]
    assert runs["mine_designs:SkyGroundhook"].scorecard.a_w == run.scorecard.a_w
    with pytest.raises(ValueError, match="at least one controller"):
        compare(road, [], 1.0, progress=False)
    with pytest.raises(ValueError, match="module:attribute"):
        make_controller("sky-grund", TruckModel())


def test_a_study_keeps_each_runs_histories_on_request_and_reruns_those_without(user, capsys):
    """Histories beside each row; a study run first without them runs again for them."""
    (user / "h-study.toml").write_text(
        'scenario = "mine.toml"\ncontrollers = ["passive", "mine_designs:SkyGroundhook"]\n'
        '[run]\nduration = 1.0\n[axes]\n"road.seed" = [0, 1]\n'
    )
    argv = ["study", "h-study.toml", "--out", "hs", "--executor", "serial", "--json"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 0
    assert not list((user / "hs" / "runs").glob("*.histories.parquet"))
    assert main([*argv, "--keep-histories"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 0  # none had histories
    rows = pd.read_parquet(user / "hs" / "results.parquet")
    for _, row in rows.iterrows():
        table = pd.read_parquet(user / "hs" / "runs" / f"{row['key']}.histories.parquet")
        assert set(table["controller"]) == {row["controller"]}
        # the scorecard's travel peak, from the kept histories
        peak = table.loc[table["t [s]"] >= 1.0 - 0.8, "x13 [m]"].abs().max()
        assert peak > 0 and row["travel_peak_rear"] <= peak + 1e-12
    assert main([*argv, "--keep-histories"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 4  # all there now


def test_a_controller_that_raises_ends_the_run_in_one_line(user, capsys):
    err = _one_line_error(
        # (--json: no progress bar on stderr, the error line alone)
        ["compare", "--json", "--out", "", "--t-end", "0.4"]
        + ["--controllers", "mine_designs:RaisesInUpdate"],
        capsys,
    )
    assert "'raises-in-update' raised at t = 0.12 s: ZeroDivisionError: the user's bug" in err


def test_a_controller_returning_nan_fails_its_run_as_one_that_raises(user, capsys):
    """NaN forces at run time exited 2, "bad input", where a raise exited 1: both are a
    run that failed at a sample."""
    argv = ["compare", "--json", "--out", "", "--t-end", "0.4"]
    for name, said in (("NaNInUpdate", "non-finite forces"), ("RaisesInUpdate", "raised")):
        code = main([*argv, "--controllers", f"mine_designs:{name}"])
        err = capsys.readouterr().err
        assert code == 1 and said in err and len(err.strip().splitlines()) == 1, (code, err)


def test_a_design_registered_on_import_is_named_by_its_path(user, capsys):
    got = _compare(["--controllers", "mine_designs:REGISTERED", "--t-end", "0.4"], capsys)
    assert list(got) == ["registered-at-import"]


def test_a_scenario_lists_its_own_variants_where_it_wants_them(user, capsys):
    text = SCENARIO.replace(
        'names = ["passive", "mine_designs:SkyGroundhook"]', 'names = ["sg-strong", "passive"]'
    ).replace("duration = 2.0", "duration = 0.4")
    (user / "listed.toml").write_text(text)
    assert list(_compare(["--scenario", "listed.toml"], capsys)) == ["sg-strong", "passive"]


def test_a_study_refuses_a_design_that_cannot_run_before_any_run(user, capsys):
    (user / "bad-study.toml").write_text(
        'scenario = "mine.toml"\ncontrollers = ["passive", "mine_designs:ReadsTheTruth"]\n'
        '[axes]\n"road.seed" = [0, 1]\n'
    )
    err = _one_line_error(["study", "bad-study.toml", "--out", "bs"], capsys)
    assert "bad-study.toml: controller 'reads-truth'" in err and "no sensor measures" in err
    assert not (user / "bs").exists()


def test_a_study_builds_a_users_design_before_any_run_with_the_runs_force_limit(user, capsys):
    (user / "limit-study.toml").write_text(
        'scenario = "mine.toml"\ncontrollers = ["passive", "mine_designs:WANTS_FORCE"]\n'
        '[run]\nforce_limit = 5000.0\n[axes]\n"road.seed" = [0, 1]\n'
    )
    err = _one_line_error(["study", "limit-study.toml", "--out", "ls"], capsys)
    assert "controller 'wants-force'" in err and "at least 10 kN, got 5000 N" in err
    assert not (user / "ls").exists()


@pytest.mark.parametrize("values", ['["a", 2]', "[true, false]", '["x"]'])
def test_a_study_refuses_a_weight_axis_value_that_is_no_number(user, capsys, values):
    (user / "axis-study.toml").write_text(
        'scenario = "mine.toml"\ncontrollers = ["mine_designs:SkyGroundhook"]\n'
        f'[axes]\n"sky-ground.gain" = {values}\n'
    )
    err = _one_line_error(["study", "axis-study.toml", "--out", "as"], capsys)
    assert "axis 'sky-ground.gain'" in err and "gain must be a number" in err
