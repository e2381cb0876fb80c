"""Roads by name (scenarios/experiments/road_names.py): the names and the ones refused."""

from __future__ import annotations

import pytest
from refusals import assert_refuses

from scenarios.experiments.road_names import make_road
from suspension.roads import CosineBump, ISO8608Road, PaperRoad, Pothole


def test_make_road_specs():
    assert isinstance(make_road("paper"), PaperRoad) and make_road("paper").speed == 30.0
    iso = make_road("iso:b", speed=25.0)
    assert isinstance(iso, ISO8608Road) and iso.road_class == "B" and iso.speed == 25.0
    assert isinstance(make_road("bump"), CosineBump)
    assert isinstance(make_road("pothole"), Pothole)
    assert "reconstructed" in PaperRoad().describe()


API_CASES = [
    pytest.param(lambda: make_road("nowhere"), ValueError, "nowhere", id="make-road-nowhere"),
    pytest.param(lambda: make_road("iso"), ValueError, "iso", id="make-road-iso-no-class"),
    pytest.param(
        lambda: make_road("gravel"), ValueError, "unknown road 'gravel'", id="make-road-gravel"
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
