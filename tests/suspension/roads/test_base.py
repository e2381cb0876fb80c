"""What every road does (suspension/roads/base.py): wheel inputs one wheelbase apart,
velocities that are the derivative of the heights, numeric and symbolic alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import roads
from suspension.roads import CosineBump, FourierRoad, ISO8608Road, PaperRoad, Pothole

WB = 4.5  # the paper truck's wheelbase a13 + a23 (m)


ROADS = [
    PaperRoad(),
    ISO8608Road("C", length=100.0),
    CosineBump(),
    Pothole(),
    FourierRoad([0, 1, -1, 0.5], spacing=3.0, decay_length=50.0),
]


@pytest.mark.parametrize("road", ROADS, ids=lambda r: type(r).__name__)
def test_rear_wheel_follows_the_front_wheel(road):
    t = np.linspace(0.0, 3.0, 301)
    front = road.wheel_inputs(t, WB)[:, 1]
    rear = road.wheel_inputs(t + road.delay(WB), WB)[:, 0]
    assert np.allclose(front, rear, atol=1e-14)
    assert np.all(road.wheel_inputs(np.array([-1.0, -0.1]), WB)[:, :2] == 0)


@pytest.mark.parametrize("road", ROADS, ids=lambda r: type(r).__name__)
def test_road_velocity_is_the_derivative_of_the_displacement(road):
    # sample between breakpoints so the central difference stays on one smooth piece
    t = np.linspace(0.3, 2.9, 53) + 1.234e-3
    h = 1e-6
    u = road.wheel_inputs(t, WB)
    du = (road.wheel_inputs(t + h, WB)[:, :2] - road.wheel_inputs(t - h, WB)[:, :2]) / (2 * h)
    scale = max(np.max(np.abs(u[:, 2:])), 1e-9)
    assert np.max(np.abs(du - u[:, 2:])) < 1e-5 * scale + 1e-9


def test_symbolic_and_numeric_wheel_inputs_agree():
    import casadi as ca

    road = ISO8608Road("D", length=80.0, seed=3)
    t = ca.SX.sym("t")
    f = ca.Function("u", [t], [road.wheel_inputs(t, WB)])
    for ti in (0.1, 0.77, 2.5):
        assert np.allclose(np.array(f(ti)).ravel(), road.wheel_inputs([ti], WB)[0], atol=1e-15)


API_CASES = [
    pytest.param(lambda: roads.FlatRoad(speed=0), ValueError, "speed", id="flat-speed-0"),
    # a million m/s passed every check and ran 70 s per simulated second
    pytest.param(
        lambda: roads.ISO8608Road("C", speed=1e6),
        ValueError,
        ("speed", "60", "1000000.0"),
        id="iso-speed-1e6",
    ),
    pytest.param(
        lambda: roads.CosineBump(speed=60.001),
        ValueError,
        ("speed", "(0, 60]"),
        id="bump-speed-past-the-limit",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_time_or_distance_that_is_not_finite_is_refused(bad):
    """A NaN time read as before the road (x < 0) and gave a height of 0."""
    for road in (PaperRoad(), ISO8608Road("C", speed=20.0, length=100.0), CosineBump()):
        with pytest.raises(ValueError, match="t must be finite"):
            road.wheel_inputs(np.array([0.0, bad]), WB)
        with pytest.raises(ValueError, match="x must be finite"):
            road.height(np.array([1.0, bad, 3.0]))
