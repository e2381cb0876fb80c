"""The preview sensor (suspension/hardware/preview_sensor.py): every point of the road
once, at its resolution, late by its latency, off by its speed error; seeded noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import roads
from suspension.hardware.preview_sensor import PreviewSensor, PreviewSpec
from suspension.roads import Pothole

INF, NAN = math.inf, math.nan


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _true_positions(readings, spec) -> np.ndarray:
    return np.concatenate([r.positions for r in readings]) / (1 + spec.speed_error)


def test_preview_sensor_reports_heights_ahead_with_latency_and_speed_error():
    road = Pothole(speed=20.0, depth=0.05, length=1.0, start=12.0)
    spec = PreviewSpec(look_ahead=10.0, height_noise=0.0, latency=0.05, speed_error=0.02)
    sensor = PreviewSensor(road, spec)
    first = sensor.read(0.02)
    assert first.positions.size == 0  # the first reading is still under way
    reading = sensor.read(0.2)
    true_x = reading.positions / 1.02
    assert true_x.max() == pytest.approx(20.0 * 0.15 + 10.0, abs=0.1)
    assert np.allclose(reading.heights, road.height(true_x)[0])
    assert reading.speed == pytest.approx(20.4)


@pytest.mark.parametrize(
    "spec",
    [
        PreviewSpec(look_ahead=10.0, height_noise=0.0, resolution=0.1),
        PreviewSpec(look_ahead=0.0, height_noise=0.0, latency=0.03, resolution=0.25),
        PreviewSpec(look_ahead=5.0, height_noise=0.0, speed_error=-0.03, resolution=0.07),
    ],
    ids=["10m", "wheelbase-with-latency", "odometry-slow"],
)
def test_preview_sensor_reports_every_point_once_at_its_resolution(spec):
    road = roads.ISO8608Road("C", speed=15.0, seed=2, length=200.0)
    sensor = PreviewSensor(road, spec, seed=1)
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.0, 0.05, 200))  # irregular, sometimes repeated
    readings = [sensor.read(t) for t in np.r_[0.0, 0.0, times]]
    x = _true_positions(readings, spec)
    assert x.size > 100
    assert x[0] == pytest.approx(spec.resolution)
    assert np.allclose(np.diff(x), spec.resolution, rtol=0, atol=1e-9), "gaps or repeats"
    reach = road.speed * (times[-1] - spec.latency) + spec.look_ahead
    assert reach - spec.resolution - 1e-9 <= x[-1] <= reach + 1e-9
    z, _ = road.height(x)
    assert np.allclose(np.concatenate([r.heights for r in readings]), z)
    for r in readings:
        assert r.speed == pytest.approx(road.speed * (1 + spec.speed_error))
        assert r.positions.size == r.heights.size
    # nothing is measured before the latency has passed
    assert PreviewSensor(road, spec).read(spec.latency / 2).positions.size == (
        0 if spec.latency else int(spec.look_ahead / spec.resolution + 1e-9)
    )


def test_preview_sensor_noise_is_seeded():
    road = roads.ISO8608Road("C", speed=20.0, seed=0, length=100.0)
    spec = PreviewSpec(look_ahead=5.0, height_noise=2e-3)

    def heights(seed):
        return PreviewSensor(road, spec, seed).read(0.5).heights

    assert np.array_equal(heights(4), heights(4))
    assert not np.allclose(heights(4), heights(5))
    assert np.std(heights(4) - road.height(PreviewSensor(road, spec).read(0.5).positions)[0]) == (
        pytest.approx(2e-3, rel=0.3)
    )


REALISM_CASES = [
    # the preview sensor
    pytest.param(lambda: PreviewSpec(look_ahead=-1), ValueError, "look_ahead", id="range-neg"),
    pytest.param(lambda: PreviewSpec(look_ahead=NAN), ValueError, "look_ahead", id="range-nan"),
    pytest.param(lambda: PreviewSpec(look_ahead=INF), ValueError, "look_ahead", id="range-inf"),
    pytest.param(lambda: PreviewSpec(look_ahead=True), ValueError, "look_ahead", id="range-bool"),
    pytest.param(lambda: PreviewSpec(height_noise=-1e-3), ValueError, "height_noise", id="hn-neg"),
    pytest.param(lambda: PreviewSpec(latency=-0.01), ValueError, "latency", id="preview-lat-neg"),
    pytest.param(lambda: PreviewSpec(latency=NAN), ValueError, "latency", id="preview-lat-nan"),
    pytest.param(
        lambda: PreviewSpec(speed_error=0.5),
        ValueError,
        ("speed_error", "< 0.5", "got 0.5"),
        id="speed-error-0.5",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error=-0.5),
        ValueError,
        ("speed_error", "got -0.5"),
        id="speed-error-minus-0.5-shown-as-given",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error=True),
        ValueError,
        ("speed_error", "got True"),
        id="speed-error-bool",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error="0.01"), ValueError, "speed_error", id="speed-error-str"
    ),
    pytest.param(lambda: PreviewSpec(speed_error=NAN), ValueError, "speed_error", id="se-nan"),
    pytest.param(
        lambda: PreviewSpec(resolution=0.0), ValueError, ("resolution", "> 0"), id="resolution-0"
    ),
    pytest.param(
        lambda: PreviewSpec(resolution=-0.1),
        ValueError,
        ("resolution", "> 0"),
        id="resolution-negative-says-above-zero",
    ),
    pytest.param(lambda: PreviewSpec(resolution=INF), ValueError, "resolution", id="res-inf"),
    pytest.param(lambda: PreviewSensor("iso-c"), TypeError, "road", id="preview-road-string"),
    pytest.param(lambda: PreviewSensor(_flat(), None), TypeError, "spec", id="preview-spec-none"),
    pytest.param(
        lambda: PreviewSensor(_flat(), {"look_ahead": 10}), TypeError, "spec", id="spec-dict"
    ),
    pytest.param(
        lambda: PreviewSensor(_flat(), PreviewSpec(), -1), ValueError, "seed", id="preview-seed"
    ),
    pytest.param(
        lambda: PreviewSensor(_flat(), PreviewSpec(), True), ValueError, "seed", id="seed-bool"
    ),
    pytest.param(lambda: PreviewSensor(_flat()).read(NAN), ValueError, "t ", id="read-t-nan"),
    pytest.param(lambda: PreviewSensor(_flat()).read(INF), ValueError, "t ", id="read-t-inf"),
    pytest.param(lambda: PreviewSensor(_flat()).read("1"), ValueError, "t ", id="read-t-string"),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)
