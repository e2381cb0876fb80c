"""Scenario files (scenarios/experiments/scenario_file.py): the shipped ones, one by path,
and every bad file refused, naming the file and the key, by the loader and by compare.
"""

from __future__ import annotations

import os

import pytest
from refusals import assert_cli_refuses, assert_refuses, fragments_of

from scenarios.experiments.scenario_file import Scenario, ScenarioError, available, load_scenario
from suspension.roads import CosineBump, ISO8608Road, PaperRoad


def write(tmp_path, text):
    path = tmp_path / "custom.toml"
    path.write_text(text)
    return path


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


def test_shipped_scenarios_load_and_cover_the_required_cases():
    names = available()
    for required in ("paper-30", "iso-b-20", "iso-c-20", "iso-d-20", "large-bump"):
        assert required in names
    speeds = {load_scenario(n).road.speed for n in names if n.startswith("iso-c")}
    assert len(speeds) >= 2  # several speeds
    paper = load_scenario("paper-30")
    assert isinstance(paper.road, PaperRoad) and paper.road.speed == 30.0
    iso = load_scenario("iso-c-20")
    assert isinstance(iso.road, ISO8608Road) and iso.road.road_class == "C"
    assert isinstance(load_scenario("large-bump").road, CosineBump)
    for n in names:  # the ISO roads are long enough for the run
        s = load_scenario(n)
        if isinstance(s.road, ISO8608Road):
            assert s.road.length >= s.road.speed * s.duration


def test_a_scenario_file_by_path(tmp_path):
    s = load_scenario(
        write(
            tmp_path,
            """
description = "mine"
[road]
type = "bump"
height = 0.05
speed = 12.0
[run]
duration = 4.0
skip = 0.5
[model]
actuators = ["13", "23"]
[controllers]
names = ["passive", "lqr"]
sample_time = 0.004
""",
        )
    )
    assert s.name == "custom" and s.road.speed == 12.0 and s.duration == 4.0
    assert s.controllers == ("passive", "lqr") and s.sample_time == 0.004


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('[road]\ntype = "iso"\nclass = "C"\nspeeed = 20.0', "unknown key(s) ['speeed']"),
        ('[road]\ntype = "gravel"', "road.type must be one of"),
        ('[road]\ntype = "iso"\nclass = "Q"', "road_class must be one of"),
        (
            '[road]\ntype = "flat"\n[run]\nduration = -1.0',
            "run.duration must be a finite number > 0",
        ),
        ('[road]\ntype = "flat"\n[run]\nformulation = "index7"', "run.formulation"),
        ('[road]\ntype = "flat"\n[controllers]\nnames = ["pid"]', "controllers.names"),
        ('[road]\ntype = "flat"\n[model]\nactuators = ["99"]', "model.actuators"),
        ('colour = "red"\n[road]\ntype = "flat"', "unknown key(s) ['colour']"),
        ("[run]\nduration = 1.0", "a [road] table with a 'type' key is required"),
        ('[road\ntype = "flat"', "not valid TOML"),
    ],
)
def test_bad_scenarios_are_refused_clearly(tmp_path, text, fragment):
    with pytest.raises(
        ScenarioError,
        match=fragment.replace("[", r"\[")
        .replace("]", r"\]")
        .replace("(", r"\(")
        .replace(")", r"\)"),
    ):
        load_scenario(write(tmp_path, text))


def test_unknown_scenario_name():
    with pytest.raises(ScenarioError, match="unknown scenario 'iso-z-99'"):
        load_scenario("iso-z-99")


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


@pytest.mark.parametrize("contents, fragments", TOML_CASES)
def test_scenario_file_refused(contents, fragments, tmp_path):
    path = _write(tmp_path, contents)
    named = ("bad.toml", *fragments_of(fragments))
    assert_refuses(lambda: Scenario.from_file(path), ScenarioError, named)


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
    argv = ["compare", "--out", "", "--scenario", str(path)]
    assert_cli_refuses(argv, ("bad.toml", *fragments_of(fragments)), capsys)


@pytest.mark.parametrize("engine", ["adaptive", "fixed-step"])
def test_a_scenarios_plan_runs_on_either_engine_from_python(engine):
    # a scenario that names no formulation leaves it to the engine (the fixed-step one
    # refused the GGL form the plan used to carry)
    from scenarios import compare, load_scenario

    plan = load_scenario("pothole-15").plan(controllers=["passive"], duration=0.5)
    assert plan.run_options()["formulation"] is None
    runs = compare(
        plan.road,
        plan.controllers,
        plan.duration,
        progress=False,
        engine=engine,
        **plan.run_options(),
    )
    assert (
        runs["passive"].result.formulation
        == {"adaptive": "ggl", "fixed-step": "state-space"}[engine]
    )
