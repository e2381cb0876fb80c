import pytest

from scenarios.experiments.scenario_file import ScenarioError, available, load_scenario
from suspension.hardware.conditions import IDEAL
from suspension.roads import CosineBump, ISO8608Road, PaperRoad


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


def write(tmp_path, text):
    path = tmp_path / "custom.toml"
    path.write_text(text)
    return path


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


def test_an_explicit_skip_is_kept_and_the_default_follows_the_rule():
    from controllers import make_controller
    from scenarios import run_closed_loop
    from suspension import TruckModel, defaults

    model, road = TruckModel(), ISO8608Road("C", speed=20.0, length=200.0)
    c = make_controller("passive", model, conditions=IDEAL)
    assert (
        run_closed_loop(model, road, c, 6.0, engine="fixed-step", skip=4.0, conditions=IDEAL).skip
        == 4.0
    )
    assert run_closed_loop(
        model, road, c, 6.0, engine="fixed-step", conditions=IDEAL
    ).skip == pytest.approx(min(defaults.SCORING_SKIP, 0.2 * 6.0))
