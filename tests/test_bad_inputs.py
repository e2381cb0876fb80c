"""A table of bad and edge inputs, and what the toolkit must say about each.

Three tables, each a list of ``pytest.param`` rows with a readable id:

* ``CLI_CASES``: ``(argv, fragments)`` for ``scenarios.cli.parser.main``; every row must end
  with exit status 2 (``SystemExit``) and a stderr message that names the offending
  flag or path, without a traceback.
* ``TOML_CASES``: ``(file contents, fragments)`` for a scenario file ``bad.toml``;
  ``Scenario.from_file`` must raise ``ScenarioError`` naming the file and the key, and
  ``compare --scenario bad.toml`` must exit with status 2 saying the same.
* ``API_CASES``: ``(callable, exception type, fragments)`` for the Python API; the
  message must name the parameter.

``fragments`` is a string or a tuple of strings that must all appear in the message;
``{tmp}`` stands for the test's temporary folder.  Errors must come before any long
computation: every bad input is refused within ``FAST`` seconds.  A few small tests
at the end cover the cases that need setup (closed loops with broken controllers,
``.mat`` export paths, scenario files that are not files) and the positive cases
(a short valid scenario file, a loose ``--rtol`` that is accepted with a warning).
"""

from __future__ import annotations

import functools
import math
import os
import time

import numpy as np
import pytest
from cli_run import run_cli

import controllers
import suspension
from controllers.hinf import HInfShaping
from controllers.interface import Controller
from scenarios import run_closed_loop
from scenarios.cli import main
from scenarios.experiments.road_names import make_road
from scenarios.experiments.scenario_file import Scenario, ScenarioError, load_scenario
from suspension import roads
from suspension.hardware.conditions import IDEAL

#: Seconds within which a bad input must be refused (no long computation first).
FAST = 5.0
INF, NAN = math.inf, math.nan


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


@functools.cache
def _linear_sys():
    return suspension.linearize(_model())


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _fragments(fragments) -> tuple[str, ...]:
    return (fragments,) if isinstance(fragments, str) else tuple(fragments)


def _make_paths(tmp_path) -> None:
    """What the path cases point at: a file, folders, folders with file-like names."""
    (tmp_path / "a_file").write_text("not a folder\n")
    for name in ("a_folder", "folder.mat", "folder.png", "folder.csv"):
        (tmp_path / name).mkdir()


# --------------------------------------------------------------------------------------
# (a) the command line: (argv, fragments of stderr)
# --------------------------------------------------------------------------------------
_SIM = ["simulate", "--t-end", "0.2", "--plot", ""]
_CMP = ["compare", "--out", "", "--controllers", "passive", "--t-end", "0.1"]

CLI_CASES = [
    # no or unknown command, unknown options
    pytest.param([], "command", id="no-command"),
    pytest.param(["simulat"], "simulat", id="unknown-command"),
    pytest.param([*_SIM, "--frobnicate"], "--frobnicate", id="simulate-unknown-flag"),
    pytest.param(["equilibrium", "--json", "extra"], "extra", id="equilibrium-extra-arg"),
    pytest.param(["simulate", "--speed"], "--speed", id="simulate-speed-without-value"),
    # simulate: road and speed
    pytest.param([*_SIM, "--road", "iso:Z"], "--road", id="simulate-road-iso-Z"),
    pytest.param([*_SIM, "--road", "nowhere"], "--road", id="simulate-road-nowhere"),
    pytest.param([*_SIM, "--road", "iso"], "--road", id="simulate-road-iso-no-class"),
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
    pytest.param(
        ["simulate", "--plot", "", "--t-end", "1e9"],
        ("--t-end", "5e+06"),
        id="simulate-t-end-1e9-too-many-points",
    ),
    pytest.param([*_SIM, "--dt", "0"], "--dt", id="simulate-dt-0"),
    pytest.param([*_SIM, "--dt", "nan"], "--dt", id="simulate-dt-nan"),
    pytest.param([*_SIM, "--dt", "5"], "--dt", id="simulate-dt-longer-than-run"),
    pytest.param([*_SIM, "--formulation", "foo"], "--formulation", id="simulate-formulation-foo"),
    pytest.param([*_SIM, "--rtol", "0"], "--rtol", id="simulate-rtol-0"),
    pytest.param([*_SIM, "--rtol", "nan"], "--rtol", id="simulate-rtol-nan"),
    pytest.param([*_SIM, "--rtol", "1e5"], "--rtol", id="simulate-rtol-1e5"),
    pytest.param([*_SIM, "--atol", "-1"], "--atol", id="simulate-atol-negative"),
    pytest.param([*_SIM, "--atol", "1e4"], "--atol", id="simulate-atol-1e4"),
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
        [*_CMP, "--sample-time", "0.003"],
        "--sample-time",
        id="compare-sample-time-not-multiple-of-output-interval",
    ),
    pytest.param(
        ["compare", "--out", "", "--controllers", "passive", "--t-end", "1e9"],
        "--t-end",
        id="compare-t-end-1e9",
    ),
    pytest.param([*_CMP, "--t-end", "0"], "--t-end", id="compare-t-end-0"),
    pytest.param([*_CMP, "--force-limit", "0"], "--force-limit", id="compare-force-limit-0"),
    pytest.param([*_CMP, "--travel-limit", "nan"], "--travel-limit", id="compare-travel-limit-nan"),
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
    _make_paths(tmp_path)
    argv = [a.format(tmp=tmp_path) for a in argv]
    code, raised, seconds = run_cli(argv)
    err = capsys.readouterr().err
    assert not raised, f"traceback instead of exit 2: {raised}"
    assert code == 2, f"exit status {code!r}, stderr: {err!r}"
    assert "Traceback" not in err
    for fragment in _fragments(fragments):
        assert fragment.format(tmp=tmp_path) in err, f"{fragment!r} not named in {err!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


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
        code, raised, _ = run_cli([a.format(tmp=tmp_path) for a in argv])
    finally:
        locked.chmod(0o700)
    err = capsys.readouterr().err
    assert not raised and code == 2
    assert str(locked) in err and "writable" in err


def test_cli_loose_rtol_is_accepted_with_a_warning(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--t-end", "0.2", "--plot", "", "--rtol", "1"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "rtol" in err


# --------------------------------------------------------------------------------------
# (b) scenario files: (contents of bad.toml, fragments besides the file name)
# --------------------------------------------------------------------------------------
_ROAD = '[road]\ntype = "iso"\nclass = "C"\nspeed = 20.0\n'
_RUN = "[run]\nduration = 1.0\n"


def _file(road: str = _ROAD, run: str = _RUN, extra: str = "") -> str:
    return f'description = "bad input"\n{extra}{road}{run}'


def _with(section: str, line: str) -> str:
    """The base file with ``line`` added to ``section`` (road, run, model, controllers)."""
    if section == "road":
        return _file(road=_ROAD + line + "\n")
    if section == "run":
        return _file(run=_RUN + line + "\n")
    return _file(run=_RUN + f"[{section}]\n{line}\n")


def _road(kind: str, *lines: str) -> str:
    return _file(road=f'[road]\ntype = "{kind}"\n' + "".join(f"{ln}\n" for ln in lines))


TOML_CASES = [
    # file-level problems
    pytest.param(b'description = "\xff\xfe bad"\n[road]\ntype = "flat"\n', "UTF-8", id="not-utf8"),
    pytest.param('[road\ntype = "iso"\n', "TOML", id="invalid-toml-syntax"),
    pytest.param(_ROAD + 'type = "bump"\n' + _RUN, "TOML", id="toml-duplicate-key"),
    pytest.param("", "[road]", id="empty-file"),
    pytest.param(_file(road=""), "[road]", id="missing-road-table"),
    pytest.param('road = "iso"\n' + _RUN, "road", id="road-is-a-string"),
    pytest.param(_file(run="run = 5\n"), "run", id="run-is-a-number"),
    pytest.param(_file(extra="description2 = 1\n"), "description2", id="description-typo"),
    pytest.param("description = 5\n" + _ROAD + _RUN, "description", id="description-number"),
    # unknown keys at every level
    pytest.param(_file(extra='colour = "red"\n'), "colour", id="unknown-top-key"),
    pytest.param(_file(run=_RUN + "[runs]\nduration = 1.0\n"), "runs", id="unknown-table"),
    pytest.param(_with("road", "hieght = 0.05"), "hieght", id="unknown-road-key"),
    pytest.param(_road("bump", 'class = "C"'), "class", id="road-key-of-another-type"),
    pytest.param(_with("run", "durration = 2.0"), "durration", id="unknown-run-key"),
    pytest.param(_with("model", 'actuator = ["13"]'), "actuator", id="unknown-model-key"),
    pytest.param(_with("controllers", 'name = ["lqr"]'), "name", id="unknown-controllers-key"),
    pytest.param(_file(road=_ROAD + "[road.extra]\nx = 1\n"), "extra", id="unknown-subtable"),
    # road: type and class
    pytest.param(_file(road='[road]\ntype = ["iso"]\n'), "road.type", id="road-type-list"),
    pytest.param(_road("gravel"), "road.type", id="road-type-unknown"),
    pytest.param(_file(road='[road]\nclass = "C"\n'), "type", id="road-type-missing"),
    pytest.param(_road("iso", "class = 3"), "road.class", id="road-class-number"),
    pytest.param(_road("iso", 'class = "Z"'), ("class", "'Z'"), id="road-class-Z"),
    # road: numbers
    pytest.param(_road("iso", "speed = -5.0"), "speed", id="road-speed-negative"),
    pytest.param(_road("iso", "speed = 0.0"), "speed", id="road-speed-zero"),
    pytest.param(_road("iso", "speed = inf"), "road.speed", id="road-speed-inf"),
    pytest.param(_road("iso", "speed = nan"), "road.speed", id="road-speed-nan"),
    pytest.param(_road("iso", 'speed = "fast"'), "road.speed", id="road-speed-string"),
    pytest.param(_road("iso", "speed = true"), "road.speed", id="road-speed-bool"),
    pytest.param(_road("iso", "seed = 1.5"), "road.seed", id="road-seed-float"),
    pytest.param(_road("iso", "seed = -1"), "seed", id="road-seed-negative"),
    pytest.param(_road("iso", 'n_waves = "many"'), "road.n_waves", id="road-n-waves-string"),
    pytest.param(
        _road("iso", "n_waves = 2000000"), ("n_waves", "5000"), id="road-n-waves-2e6-over-limit"
    ),
    pytest.param(_road("iso", "n_waves = 0"), "n_waves", id="road-n-waves-0"),
    pytest.param(_road("iso", "length = -1.0"), "length", id="road-length-negative"),
    pytest.param(
        _road("iso", "length = 100.0", "taper = 60.0"), "taper", id="road-taper-over-half-length"
    ),
    pytest.param(_road("bump", "height = 0.0"), "height", id="bump-height-zero"),
    pytest.param(_road("bump", "start = -1.0"), "start", id="bump-start-negative"),
    pytest.param(
        _road("pothole", "edge = 1.0", "length = 0.5"), "edge", id="pothole-edge-over-half-length"
    ),
    pytest.param(_road("pothole", "depth = -0.04"), "depth", id="pothole-depth-negative"),
    pytest.param(_road("paper", "unit = 0.0"), "unit", id="paper-unit-zero"),
    # run
    pytest.param(_file(run="[run]\nduration = 0.0\n"), "run.duration", id="duration-zero"),
    pytest.param(_file(run="[run]\nduration = -1.0\n"), "run.duration", id="duration-negative"),
    pytest.param(_file(run="[run]\nduration = inf\n"), "run.duration", id="duration-inf"),
    pytest.param(_file(run="[run]\nduration = nan\n"), "run.duration", id="duration-nan"),
    pytest.param(_file(run='[run]\nduration = "1 s"\n'), "run.duration", id="duration-string"),
    pytest.param(
        _file(run="[run]\nduration = 1e9\n"),
        ("run.duration", "10000"),
        id="duration-1e9-over-limit",
    ),
    pytest.param(_with("run", "force_limit = 0.0"), "run.force_limit", id="force-limit-zero"),
    pytest.param(_with("run", "force_limit = -3e4"), "run.force_limit", id="force-limit-negative"),
    pytest.param(_with("run", "force_limit = inf"), "run.force_limit", id="force-limit-inf"),
    pytest.param(_with("run", "travel_limit = 0.0"), "run.travel_limit", id="travel-limit-zero"),
    pytest.param(_with("run", "travel_limit = nan"), "run.travel_limit", id="travel-limit-nan"),
    pytest.param(_with("run", "skip = 5.0"), "run.skip", id="skip-longer-than-duration"),
    pytest.param(_with("run", "skip = 1.0"), "run.skip", id="skip-equal-to-duration"),
    pytest.param(_with("run", "skip = -1.0"), "run.skip", id="skip-negative"),
    pytest.param(_with("run", 'skip = "2 s"'), "run.skip", id="skip-string"),
    pytest.param(_with("run", 'formulation = ["ggl"]'), "run.formulation", id="formulation-list"),
    pytest.param(
        _with("run", 'formulation = "index7"'), "run.formulation", id="formulation-unknown"
    ),
    # model
    pytest.param(_with("model", 'actuators = ["99"]'), "model.actuators", id="actuator-99"),
    pytest.param(_with("model", "actuators = []"), "model.actuators", id="actuators-empty"),
    pytest.param(_with("model", 'actuators = "13"'), "model.actuators", id="actuators-string"),
    pytest.param(
        _with("model", 'actuators = ["13", "13"]'), "model.actuators", id="actuators-duplicated"
    ),
    pytest.param(_with("model", "actuators = [13, 23]"), "model.actuators", id="actuators-numbers"),
    # controllers
    pytest.param(_with("controllers", 'names = "passive"'), "controllers.names", id="names-string"),
    pytest.param(_with("controllers", "names = []"), "controllers.names", id="names-empty"),
    pytest.param(
        _with("controllers", 'names = ["lqr", "lqr"]'), "controllers.names", id="names-duplicated"
    ),
    pytest.param(_with("controllers", 'names = ["pid"]'), "controllers.names", id="names-unknown"),
    pytest.param(_with("controllers", "names = [1]"), "controllers.names", id="names-number"),
    pytest.param(
        _with("controllers", "sample_time = 0.0"), "controllers.sample_time", id="sample-time-zero"
    ),
    pytest.param(
        _with("controllers", "sample_time = -0.01"),
        "controllers.sample_time",
        id="sample-time-negative",
    ),
    pytest.param(
        _with("controllers", 'sample_time = "fast"'),
        "controllers.sample_time",
        id="sample-time-string",
    ),
    pytest.param(
        _with("controllers", "sample_time = 100.0"),
        "controllers.sample_time",
        id="sample-time-longer-than-duration",
    ),
    pytest.param(
        _with("controllers", "sample_time = 0.003"),
        "controllers.sample_time",
        id="sample-time-not-multiple-of-output-interval",
    ),
]


def _write(tmp_path, contents) -> os.PathLike:
    path = tmp_path / "bad.toml"
    if isinstance(contents, bytes):
        path.write_bytes(contents)
    else:
        path.write_text(contents, encoding="utf-8")
    return path


@pytest.mark.parametrize("contents, fragments", TOML_CASES)
def test_scenario_file_refused(contents, fragments, tmp_path):
    path = _write(tmp_path, contents)
    start = time.perf_counter()
    with pytest.raises(ScenarioError) as exc:
        Scenario.from_file(path)
    message = str(exc.value)
    assert "bad.toml" in message
    for fragment in _fragments(fragments):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert time.perf_counter() - start < FAST


@pytest.mark.parametrize("contents, fragments", TOML_CASES)
def test_scenario_file_refused_by_compare(contents, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, contents)
    try:
        load_scenario(path)
    except ValueError:
        pass
    else:  # running the whole comparison would take minutes: fail here instead
        pytest.fail(f"load_scenario accepted {path.name}; compare would run it")
    code, raised, seconds = run_cli(["compare", "--out", "", "--scenario", str(path)])
    err = capsys.readouterr().err
    assert not raised, f"traceback instead of exit 2: {raised}"
    assert code == 2, f"exit status {code!r}, stderr: {err!r}"
    assert "bad.toml" in err
    for fragment in _fragments(fragments):
        assert fragment in err
    assert seconds < FAST


def test_short_valid_scenario_file_loads(tmp_path):
    """Defaults never make a valid file invalid: a 1 s run without ``skip``."""
    path = tmp_path / "short.toml"
    path.write_text(_file(), encoding="utf-8")
    sc = load_scenario(path)
    assert sc.duration == 1.0 and sc.name == "short"
    plan = sc.plan()
    assert 0 <= plan.skip < plan.duration
    # a shorter override keeps a scoring window too
    assert Scenario.from_file(path).plan(duration=0.5).skip < 0.5


@pytest.mark.parametrize("which", ["missing", "folder", "unknown-name", "missing-no-suffix"])
def test_scenario_file_that_is_not_a_file(which, tmp_path):
    target = {
        "missing": tmp_path / "nothere.toml",
        "folder": tmp_path / "dir.toml",
        "unknown-name": "nosuch-scenario",
        "missing-no-suffix": tmp_path / "nothere",
    }[which]
    if which == "folder":
        target.mkdir()
    with pytest.raises(ScenarioError) as exc:
        load_scenario(target)
    named = target.name if hasattr(target, "name") else target
    assert str(named) in str(exc.value)
    if which in ("missing", "folder"):
        with pytest.raises(ScenarioError) as exc:
            Scenario.from_file(target)
        assert str(target) in str(exc.value)


# --------------------------------------------------------------------------------------
# (c) the Python API: (callable, exception type, fragments)
# --------------------------------------------------------------------------------------
def _sim(**kwargs):
    kwargs.setdefault("t_end", 0.1)
    return lambda: suspension.simulate(_model(), kwargs.pop("road", _flat()), **kwargs)


def _mpc(**kwargs):
    return lambda: controllers.MPCSettings(**kwargs)


API_CASES = [
    # truck parameters and model
    pytest.param(lambda: suspension.TruckParameters(m1=-1), ValueError, "m1", id="m1-negative"),
    pytest.param(lambda: suspension.TruckParameters(k10=0), ValueError, "k10", id="k10-zero"),
    pytest.param(lambda: suspension.TruckParameters(d10=-1), ValueError, "d10", id="d10-negative"),
    pytest.param(lambda: suspension.TruckParameters(I3=INF), ValueError, "I3", id="I3-inf"),
    pytest.param(
        lambda: suspension.TruckParameters(gravity=NAN), ValueError, "gravity", id="gravity-nan"
    ),
    pytest.param(lambda: suspension.TruckParameters(m7="heavy"), ValueError, "m7", id="m7-string"),
    pytest.param(lambda: suspension.TruckParameters(m1=True), ValueError, "m1", id="m1-bool"),
    pytest.param(
        lambda: suspension.TruckParameters(mass=1.0),
        TypeError,
        "mass",
        id="parameters-unknown-keyword",
    ),
    pytest.param(
        lambda: suspension.TruckParameters().replace(mass=1.0),
        ValueError,
        "mass",
        id="parameters-replace-unknown",
    ),
    pytest.param(
        lambda: suspension.TruckModel(actuators=("99",)),
        ValueError,
        "actuators",
        id="model-actuator-99",
    ),
    pytest.param(
        lambda: suspension.TruckModel(actuators=("13", "13")),
        ValueError,
        "actuators",
        id="model-actuators-duplicated",
    ),
    pytest.param(
        lambda: suspension.TruckModel(parameters={"m1": 1.0}),
        TypeError,
        "parameters",
        id="model-parameters-dict",
    ),
    pytest.param(
        lambda: suspension.TruckModel(f11_arm="middle"),
        ValueError,
        "f11_arm",
        id="model-f11-arm-unknown",
    ),
    # simulate: times
    pytest.param(_sim(t_end=0), ValueError, "t_end", id="simulate-t-end-0"),
    pytest.param(_sim(t_end=-1.0), ValueError, "t_end", id="simulate-t-end-negative"),
    pytest.param(_sim(t_end=NAN), ValueError, "t_end", id="simulate-t-end-nan"),
    pytest.param(_sim(t_end=INF), ValueError, "t_end", id="simulate-t-end-inf"),
    pytest.param(
        _sim(t_end=1e5), ValueError, ("t_end", "5e+06"), id="simulate-t-end-over-output-limit"
    ),
    pytest.param(_sim(dt_out=0), ValueError, "dt_out", id="simulate-dt-out-0"),
    pytest.param(_sim(dt_out=-0.01), ValueError, "dt_out", id="simulate-dt-out-negative"),
    pytest.param(_sim(dt_out=NAN), ValueError, "dt_out", id="simulate-dt-out-nan"),
    pytest.param(_sim(dt_out=5.0), ValueError, "dt_out", id="simulate-dt-out-longer-than-run"),
    # simulate: tolerances and options
    pytest.param(_sim(rtol=0), ValueError, "rtol", id="simulate-rtol-0"),
    pytest.param(_sim(rtol=-1e-4), ValueError, "rtol", id="simulate-rtol-negative"),
    pytest.param(_sim(rtol=NAN), ValueError, "rtol", id="simulate-rtol-nan"),
    pytest.param(_sim(rtol=1e5), ValueError, "rtol", id="simulate-rtol-1e5"),
    pytest.param(_sim(rtol="1e-4"), ValueError, "rtol", id="simulate-rtol-string"),
    pytest.param(_sim(atol=0), ValueError, "atol", id="simulate-atol-0"),
    pytest.param(_sim(max_num_steps=0), ValueError, "max_num_steps", id="simulate-max-num-steps-0"),
    pytest.param(_sim(solver="euler"), ValueError, "solver", id="simulate-solver-unknown"),
    pytest.param(_sim(rtoll=1e-4), TypeError, "rtoll", id="simulate-misspelt-option"),
    pytest.param(
        _sim(formulation="index7"), ValueError, "formulation", id="simulate-formulation-index7"
    ),
    pytest.param(_sim(engine="rk4"), ValueError, "engine", id="simulate-engine-unknown"),
    # simulate: forces, road, initial state
    pytest.param(_sim(forces=np.zeros(3)), ValueError, "forces", id="forces-three-values"),
    pytest.param(
        _sim(forces=np.zeros((5, 2))), ValueError, "forces", id="forces-wrong-number-of-intervals"
    ),
    pytest.param(
        _sim(forces=np.zeros((10, 3))), ValueError, "forces", id="forces-wrong-number-of-actuators"
    ),
    pytest.param(_sim(forces=[INF, 0.0]), ValueError, "forces", id="forces-inf"),
    pytest.param(_sim(forces=[NAN, 0.0]), ValueError, "forces", id="forces-nan"),
    pytest.param(_sim(road="paper"), TypeError, "road", id="simulate-road-is-a-string"),
    pytest.param(_sim(road=42), TypeError, "road", id="simulate-road-is-a-number"),
    pytest.param(_sim(p0=np.zeros(3)), ValueError, "p0", id="simulate-p0-wrong-shape"),
    pytest.param(_sim(v0=np.full(11, NAN)), ValueError, "v0", id="simulate-v0-nan"),
    # roads
    pytest.param(lambda: roads.ISO8608Road("Z"), ValueError, "road_class", id="iso-class-Z"),
    pytest.param(lambda: roads.ISO8608Road(3), ValueError, "road_class", id="iso-class-number"),
    pytest.param(lambda: roads.ISO8608Road(n_waves=0), ValueError, "n_waves", id="iso-n-waves-0"),
    pytest.param(
        lambda: roads.ISO8608Road(n_waves=10**7),
        ValueError,
        ("n_waves", "5000"),
        id="iso-n-waves-1e7-over-limit",
    ),
    pytest.param(
        lambda: roads.ISO8608Road(n_waves=2.5), ValueError, "n_waves", id="iso-n-waves-float"
    ),
    pytest.param(
        lambda: roads.ISO8608Road(speed=-5.0), ValueError, "speed", id="iso-speed-negative"
    ),
    pytest.param(lambda: roads.ISO8608Road(length=0.0), ValueError, "length", id="iso-length-zero"),
    pytest.param(
        lambda: roads.ISO8608Road(band=(3.0, 1.0)), ValueError, "band", id="iso-band-reversed"
    ),
    pytest.param(lambda: roads.ISO8608Road(seed=-1), ValueError, "seed", id="iso-seed-negative"),
    pytest.param(lambda: roads.ISO8608Road(seed=1.5), ValueError, "seed", id="iso-seed-float"),
    pytest.param(lambda: roads.CosineBump(height=0), ValueError, "height", id="bump-height-0"),
    pytest.param(lambda: roads.CosineBump(height=NAN), ValueError, "height", id="bump-height-nan"),
    pytest.param(lambda: roads.CosineBump(length=0), ValueError, "length", id="bump-length-0"),
    pytest.param(
        lambda: roads.CosineBump(speed=-20.0), ValueError, "speed", id="bump-speed-negative"
    ),
    pytest.param(
        lambda: roads.Pothole(edge=1, length=0.5),
        ValueError,
        "edge",
        id="pothole-edge-over-half-length",
    ),
    pytest.param(
        lambda: roads.Pothole(depth=-0.04), ValueError, "depth", id="pothole-depth-negative"
    ),
    pytest.param(lambda: roads.FlatRoad(speed=0), ValueError, "speed", id="flat-speed-0"),
    pytest.param(lambda: roads.PaperRoad(speed=NAN), ValueError, "speed", id="paper-speed-nan"),
    pytest.param(
        lambda: roads.FourierRoad([1.0], 1.0), ValueError, "samples", id="fourier-one-sample"
    ),
    pytest.param(
        lambda: roads.FourierRoad([0.0, 1.0], 0.0), ValueError, "spacing", id="fourier-spacing-0"
    ),
    pytest.param(lambda: make_road("nowhere"), ValueError, "nowhere", id="make-road-nowhere"),
    pytest.param(lambda: make_road("iso"), ValueError, "iso", id="make-road-iso-no-class"),
    # linearisation
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=("seat_acc", "seat_acc")),
        ValueError,
        ("outputs", "seat_acc"),
        id="linearize-outputs-duplicated",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=("nosuch",)),
        ValueError,
        ("outputs", "nosuch"),
        id="linearize-outputs-unknown",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=()),
        ValueError,
        "outputs",
        id="linearize-outputs-empty",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs="no_such_signal"),
        ValueError,
        ("outputs", "no_such_signal"),
        id="linearize-outputs-a-string-unknown",
    ),
    # controllers
    pytest.param(
        lambda: controllers.RideWeights(effort=0), ValueError, "effort", id="weights-effort-0"
    ),
    pytest.param(
        lambda: controllers.RideWeights(comfort=-1),
        ValueError,
        "comfort",
        id="weights-comfort-negative",
    ),
    pytest.param(
        lambda: controllers.RideWeights(travel_scale=NAN),
        ValueError,
        "travel_scale",
        id="weights-travel-scale-nan",
    ),
    pytest.param(
        lambda: controllers.RideWeights(wk_shaping="yes"),
        ValueError,
        "wk_shaping",
        id="weights-wk-shaping-string",
    ),
    pytest.param(
        lambda: controllers.RideWeights().replace(comfrot=1.0),
        TypeError,
        "comfrot",
        id="weights-replace-misspelt",
    ),
    pytest.param(
        lambda: controllers.Passive(_model(), sample_time=0),
        ValueError,
        "sample_time",
        id="passive-sample-time-0",
    ),
    pytest.param(
        lambda: controllers.Passive(_model(), sample_time=NAN),
        ValueError,
        "sample_time",
        id="passive-sample-time-nan",
    ),
    pytest.param(
        lambda: controllers.Passive("truck"), TypeError, "model", id="passive-model-string"
    ),
    pytest.param(
        lambda: controllers.Skyhook(_model(), c_sky=-1.0),
        ValueError,
        "c_sky",
        id="skyhook-c-sky-negative",
    ),
    pytest.param(
        lambda: controllers.Skyhook(suspension.TruckModel(actuators=("34",))),
        ValueError,
        "actuators",
        id="skyhook-on-engine-mount",
    ),
    pytest.param(
        lambda: HInfShaping(rolloff=0.5), ValueError, "rolloff", id="hinf-rolloff-below-1"
    ),
    pytest.param(
        lambda: HInfShaping(road_velocity=0), ValueError, "road_velocity", id="hinf-road-velocity-0"
    ),
    pytest.param(
        lambda: HInfShaping(actuator_bandwidth_hz=INF),
        ValueError,
        "actuator_bandwidth_hz",
        id="hinf-bandwidth-inf",
    ),
    pytest.param(_mpc(max_iter=0), ValueError, "max_iter", id="mpc-max-iter-0"),
    pytest.param(_mpc(horizon=1), ValueError, "horizon", id="mpc-horizon-1"),
    pytest.param(_mpc(horizon=2.5), ValueError, "horizon", id="mpc-horizon-float"),
    pytest.param(_mpc(degree=9), ValueError, "degree", id="mpc-degree-9"),
    pytest.param(_mpc(qp_solver="foo"), ValueError, "qp_solver", id="mpc-qp-solver-foo"),
    pytest.param(_mpc(mode="x"), ValueError, "mode", id="mpc-mode-x"),
    pytest.param(_mpc(force_limit=0), ValueError, "force_limit", id="mpc-force-limit-0"),
    pytest.param(_mpc(rate_limit=NAN), ValueError, "rate_limit", id="mpc-rate-limit-nan"),
    pytest.param(_mpc(tol=-1e-6), ValueError, "tol", id="mpc-tol-negative"),
    pytest.param(_mpc(time_budget=0), ValueError, "time_budget", id="mpc-time-budget-0"),
    pytest.param(_mpc(jit="yes"), ValueError, "jit", id="mpc-jit-string"),
    pytest.param(
        _mpc(weights=controllers.RideWeights(wk_shaping=False)),
        ValueError,
        "wk_shaping",
        id="mpc-weights-without-wk",
    ),
    pytest.param(
        lambda: controllers.make_controller("pid", _model(), conditions=IDEAL),
        ValueError,
        "pid",
        id="make-controller-pid",
    ),
    pytest.param(
        lambda: controllers.make_controller("lqr", _model(), sample_time=0, conditions=IDEAL),
        ValueError,
        "sample_time",
        id="make-controller-sample-time-0",
    ),
    pytest.param(
        lambda: controllers.make_controller(
            "passive", _model(), sample_time=-1.0, conditions=IDEAL
        ),
        ValueError,
        "sample_time",
        id="make-controller-sample-time-negative",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    _model()  # built outside the timing
    start = time.perf_counter()
    with pytest.raises(error) as exc:
        call()
    seconds = time.perf_counter() - start
    message = str(exc.value)
    for fragment in _fragments(fragments):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


# --------------------------------------------------------------------------------------
# cases that need setup: .mat export paths, closed loops with broken controllers
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, fragment",
    [
        ("nowhere/model.mat", "nowhere"),
        ("model.txt", ".mat"),
        ("folder.mat", "folder.mat"),
        ("a_file/model.mat", "a_file"),
    ],
    ids=["missing-folder", "wrong-suffix", "is-a-folder", "parent-is-a-file"],
)
def test_export_mat_checks_the_path_before_writing(name, fragment, tmp_path):
    _make_paths(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with pytest.raises(ValueError) as exc:
        suspension.export_mat(tmp_path / name, _linear_sys(), _model())
    assert fragment in str(exc.value)
    assert str(tmp_path / name) in str(exc.value)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


class _Scripted(Controller):
    """Returns good forces until ``t_bad``, then ``bad`` (a value or a callable of n_a)."""

    def __init__(self, model, name: str, bad, t_bad: float = 0.05) -> None:
        super().__init__(model, (), 0.01)
        self.name, self.bad, self.t_bad = name, bad, t_bad

    def update(self, t, y):
        if t < self.t_bad - 1e-9:
            return np.zeros(self.model.n_a)
        return self.bad(self.model.n_a) if callable(self.bad) else self.bad


@pytest.mark.parametrize(
    "bad",
    [
        lambda n: np.full(n, INF),
        lambda n: np.full(n, -INF),
        lambda n: np.r_[NAN, np.zeros(n - 1)],
        lambda n: np.zeros(n + 1),
        lambda n: np.zeros(n - 1),
        lambda n: None,
    ],
    ids=["plus-inf", "minus-inf", "nan", "too-many-forces", "too-few-forces", "returns-none"],
)
def test_closed_loop_refuses_bad_controller_output(bad):
    controller = _Scripted(_model(), "broken-ctrl", bad)
    start = time.perf_counter()
    with pytest.raises(ValueError) as exc:
        run_closed_loop(_model(), _flat(), controller, 0.2, conditions=IDEAL)
    message = str(exc.value)
    assert "broken-ctrl" in message and "t = 0.05" in message, message
    assert time.perf_counter() - start < FAST


def _passive(sample_time=0.01):
    return lambda: controllers.Passive(_model(), sample_time=sample_time)


CLOSED_LOOP_CASES = [
    pytest.param(
        dict(controller=_passive(2.0), t_end=1.0),
        ValueError,
        ("passive", "sample"),
        id="sample-time-longer-than-run",
    ),
    pytest.param(
        dict(controller=_passive(1.0), t_end=1.0),
        ValueError,
        ("passive", "sample"),
        id="sample-time-equal-to-run",
    ),
    pytest.param(dict(force_limit=0.0), ValueError, "force_limit", id="force-limit-0"),
    pytest.param(dict(force_limit=NAN), ValueError, "force_limit", id="force-limit-nan"),
    pytest.param(dict(dt_out=0.003), ValueError, "dt_out", id="dt-out-does-not-divide-sample-time"),
    pytest.param(dict(dt_out=0.0), ValueError, "dt_out", id="dt-out-0"),
    pytest.param(dict(t_end=0.0), ValueError, "t_end", id="t-end-0"),
    pytest.param(dict(t_end=NAN), ValueError, "t_end", id="t-end-nan"),
    pytest.param(dict(t_end=1e9), ValueError, ("t_end", "5e+06"), id="t-end-over-output-limit"),
    pytest.param(dict(skip=-1.0), ValueError, "skip", id="skip-negative"),
    pytest.param(dict(travel_limit=0.0), ValueError, "travel_limit", id="travel-limit-0"),
    pytest.param(dict(formulation="index7"), ValueError, "formulation", id="formulation-index7"),
    pytest.param(dict(rtol=0.0), ValueError, "rtol", id="rtol-0"),
    pytest.param(dict(road="paper"), TypeError, "road", id="road-is-a-string"),
    pytest.param(
        dict(controller=lambda: "lqr"), TypeError, "controller", id="controller-is-a-string"
    ),
    pytest.param(
        dict(controller=lambda: controllers.Passive(suspension.TruckModel(actuators=("13",)))),
        ValueError,
        "actuators",
        id="controller-for-other-actuators",
    ),
]


@pytest.mark.parametrize("kwargs, error, fragments", CLOSED_LOOP_CASES)
def test_closed_loop_refuses_bad_settings(kwargs, error, fragments):
    args = {"model": _model(), "road": _flat(), "controller": _passive(), "t_end": 0.1, **kwargs}
    args["controller"] = args["controller"]()
    start = time.perf_counter()
    with pytest.raises(error) as exc:
        run_closed_loop(**args)
    message = str(exc.value)
    for fragment in _fragments(fragments):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert time.perf_counter() - start < FAST


def test_a_single_output_name_is_one_output_not_its_letters():
    sys = suspension.linearize(_model(), outputs="seat_acc")
    assert list(sys.output_labels) == ["seat_acc"] and sys.noutputs == 1
