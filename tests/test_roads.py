import numpy as np
import pytest
from scipy.signal import welch

from scenarios.experiments.road_names import make_road
from suspension.roads import (
    ISO8608_CLASSES,
    CosineBump,
    FlatRoad,
    FourierRoad,
    ISO8608Road,
    PaperRoad,
    Pothole,
)

WB = 4.5  # the paper truck's wheelbase a13 + a23 (m)

ROADS = [
    PaperRoad(),
    ISO8608Road("C", length=100.0),
    CosineBump(),
    Pothole(),
    FourierRoad([0, 1, -1, 0.5], spacing=3.0, decay_length=50.0),
]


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


def test_iso_road_is_reproducible_and_seeded():
    a = ISO8608Road("C", seed=7).height(np.linspace(0, 100, 500))[0]
    b = ISO8608Road("C", seed=7).height(np.linspace(0, 100, 500))[0]
    c = ISO8608Road("C", seed=8).height(np.linspace(0, 100, 500))[0]
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_iso_classes_double_in_amplitude():
    x = np.linspace(0, 200, 4001)
    rms = {k: np.sqrt(np.mean(ISO8608Road(k, seed=1).height(x)[0] ** 2)) for k in "BCD"}
    assert rms["C"] / rms["B"] == pytest.approx(2.0, rel=1e-12)
    assert rms["D"] / rms["C"] == pytest.approx(2.0, rel=1e-12)
    assert ISO8608_CLASSES["C"] == pytest.approx(256e-6)


def test_iso_road_has_the_class_spectrum():
    road = ISO8608Road("C", length=2000.0, seed=11, taper=5.0)
    dx = 0.05
    z = road.height(np.arange(20.0, 1980.0, dx))[0]
    n, G = welch(z, fs=1 / dx, nperseg=8192)
    # power in octave bands: Welch estimate against ∫ Gd0 (n/n0)^-2 dn
    for lo in (0.05, 0.1, 0.2, 0.4, 0.8):
        hi = 2 * lo
        band = (n >= lo) & (n < hi)
        measured = np.sum(G[band]) * (n[1] - n[0])
        expected = road.gd0 * road.N0**2 * (1 / lo - 1 / hi)
        assert 0.7 < measured / expected < 1.4, (lo, measured / expected)
    assert road.psd(0.1) == pytest.approx(256e-6)


def test_bump_and_pothole_shapes():
    bump = CosineBump(height=0.08, length=2.0, start=10.0, speed=10.0)
    z, _ = bump.height(np.array([9.9, 11.0, 12.1]))
    assert np.allclose(z, [0.0, 0.08, 0.0])
    hole = Pothole(depth=0.04, length=1.0, edge=0.2, start=5.0)
    z, _ = hole.height(np.array([4.9, 5.5, 6.1]))
    assert np.allclose(z, [0.0, -0.04, 0.0])
    assert np.all(FlatRoad().wheel_inputs(np.linspace(0, 5, 11), WB) == 0)


@pytest.mark.parametrize(
    "build, fragment",
    [
        (lambda: PaperRoad(speed=-30.0), "speed must be a finite number > 0"),
        (lambda: ISO8608Road("Z"), "road_class must be one of ABCDEFGH"),
        (lambda: ISO8608Road("C", length=-1.0), "length"),
        (lambda: FourierRoad([], spacing=1.0), "samples must hold at least 2"),
        (lambda: FourierRoad([0, np.nan], spacing=1.0), "samples"),
        (lambda: CosineBump(height=0.0), "height"),
        (lambda: Pothole(edge=1.0, length=1.0), "edge must be at most"),
        (lambda: make_road("gravel"), "unknown road 'gravel'"),
    ],
)
def test_bad_road_input_is_refused_clearly(build, fragment):
    with pytest.raises(ValueError, match=fragment):
        build()


def test_make_road_specs():
    assert isinstance(make_road("paper"), PaperRoad) and make_road("paper").speed == 30.0
    iso = make_road("iso:b", speed=25.0)
    assert isinstance(iso, ISO8608Road) and iso.road_class == "B" and iso.speed == 25.0
    assert isinstance(make_road("bump"), CosineBump)
    assert isinstance(make_road("pothole"), Pothole)
    assert "reconstructed" in PaperRoad().describe()
