"""Fourier roads (suspension/roads/fourier.py): the paper's road and any sampled profile."""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import roads
from suspension.roads import FourierRoad, PaperRoad

WB = 4.5  # the paper truck's wheelbase a13 + a23 (m)


INF, NAN = math.inf, math.nan


def test_paper_coefficients_are_the_interpolation_of_the_samples():
    alpha, beta = FourierRoad.interpolation_coefficients(np.array(PaperRoad.SAMPLES))
    assert np.allclose(alpha, PaperRoad.ALPHA, atol=1e-12)
    assert np.allclose(beta, PaperRoad.BETA, atol=1e-12)
    assert PaperRoad.ALPHA[0] == pytest.approx(-1.79 / 21, abs=1e-13)
    # rational as an interpolant of 21 two-decimal samples must be (the reference
    # page prints this as 1.301/42, a slip for 13.01/42 = 0.30976...)
    assert PaperRoad.ALPHA[7] == pytest.approx(13.01 / 42, abs=1e-13)


def test_paper_road_passes_through_the_samples_at_its_time_scale():
    road = PaperRoad()
    t = 0.5 * np.arange(21)
    u_front = road.wheel_inputs(t, WB)[:, 1]
    samples = u_front / (0.01 * np.exp(-PaperRoad.GAMMA * t))
    assert np.allclose(samples, PaperRoad.SAMPLES, atol=1e-12)
    assert road.delay(WB) == pytest.approx(0.15)


def test_paper_road_assumptions_are_parameters():
    slow = PaperRoad(speed=15.0)  # the same road in metres, driven at half speed
    assert np.allclose(
        slow.wheel_inputs([2.0], WB)[0, 1], PaperRoad().wheel_inputs([1.0], WB)[0, 1]
    )
    undamped = PaperRoad(envelope_rate=None)
    assert undamped.wheel_inputs([10.5], WB)[0, 1] == pytest.approx(0.0, abs=1e-12)  # periodic
    mm = PaperRoad(unit=0.001)
    full = PaperRoad().wheel_inputs([3.0], WB)[0, 1]
    assert mm.wheel_inputs([3.0], WB)[0, 1] == pytest.approx(0.1 * full)


@pytest.mark.parametrize("n", [5, 8])
def test_fourier_road_interpolates_any_samples(n):
    y = np.random.default_rng(n).normal(size=n)
    road = FourierRoad(y, spacing=2.0, speed=10.0)
    z, _ = road.height(2.0 * np.arange(n))
    assert np.allclose(z, y, atol=1e-12)


API_CASES = [
    pytest.param(lambda: roads.PaperRoad(speed=NAN), ValueError, "speed", id="paper-speed-nan"),
    pytest.param(
        lambda: roads.FourierRoad([1.0], 1.0), ValueError, "samples", id="fourier-one-sample"
    ),
    pytest.param(
        lambda: roads.FourierRoad([[1.0, 2.0], [3.0, 4.0]], 1.0),
        ValueError,
        ("samples", "shape (2, 2)"),
        id="fourier-samples-2d",
    ),
    pytest.param(
        lambda: roads.FourierRoad([0.0, 1.0], 0.0), ValueError, "spacing", id="fourier-spacing-0"
    ),
    pytest.param(
        lambda: PaperRoad(speed=-30.0),
        ValueError,
        "speed must be a finite number > 0",
        id="paper-speed-negative",
    ),
    pytest.param(
        lambda: FourierRoad([], spacing=1.0),
        ValueError,
        "samples must hold at least 2",
        id="fourier-no-samples",
    ),
    pytest.param(
        lambda: FourierRoad([0, np.nan], spacing=1.0), ValueError, "samples", id="fourier-nan"
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
