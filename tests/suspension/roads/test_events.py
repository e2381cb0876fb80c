"""Single events (suspension/roads/events.py): the cosine bump and the pothole."""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import roads
from suspension.roads import CosineBump, FlatRoad, Pothole

WB = 4.5  # the paper truck's wheelbase a13 + a23 (m)


INF, NAN = math.inf, math.nan


def test_bump_and_pothole_shapes():
    bump = CosineBump(height=0.08, length=2.0, start=10.0, speed=10.0)
    z, _ = bump.height(np.array([9.9, 11.0, 12.1]))
    assert np.allclose(z, [0.0, 0.08, 0.0])
    hole = Pothole(depth=0.04, length=1.0, edge=0.2, start=5.0)
    z, _ = hole.height(np.array([4.9, 5.5, 6.1]))
    assert np.allclose(z, [0.0, -0.04, 0.0])
    assert np.all(FlatRoad().wheel_inputs(np.linspace(0, 5, 11), WB) == 0)


API_CASES = [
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
    pytest.param(lambda: CosineBump(height=0.0), ValueError, "height", id="bump-height-0.0"),
    pytest.param(
        lambda: Pothole(edge=1.0, length=1.0),
        ValueError,
        "edge must be at most",
        id="pothole-edge-equal-to-length",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
