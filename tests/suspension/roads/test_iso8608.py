"""ISO 8608 random roads (suspension/roads/iso8608.py): seeded, of their class's spectrum,
and as fast as NumPy can sum them.
"""

from __future__ import annotations

import numpy as np
import pytest
from refusals import assert_refuses
from scipy.signal import welch

from suspension import roads
from suspension.roads import ISO8608_CLASSES, ISO8608Road
from suspension.roads.base import Road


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


def test_fast_iso_road_heights_are_the_symbolic_profile():
    road = ISO8608Road("D", length=300.0, seed=4)
    for x in (np.linspace(-10.0, 320.0, 40002), 20.0 * (np.linspace(0, 20, 20001) - 0.225)):
        z, dz = road.height(x)  # NumPy, rotations on an even grid
        z0, dz0 = Road.height(road, x)  # the CasADi expression, sine by sine
        assert np.max(np.abs(z - z0)) < 1e-12 * np.max(np.abs(z0))
        assert np.max(np.abs(dz - dz0)) < 1e-11 * np.max(np.abs(dz0))


API_CASES = [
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
    # one number, None, text: "not enough values to unpack", "'NoneType' is not iterable"
    pytest.param(
        lambda: roads.ISO8608Road(band=(0.011,)), ValueError, "band must be", id="iso-band-one"
    ),
    pytest.param(
        lambda: roads.ISO8608Road(band=None), ValueError, "band must be", id="iso-band-none"
    ),
    pytest.param(
        lambda: roads.ISO8608Road(band=("a", "b")), ValueError, "band must be", id="iso-band-text"
    ),
    pytest.param(lambda: roads.ISO8608Road(seed=-1), ValueError, "seed", id="iso-seed-negative"),
    pytest.param(lambda: roads.ISO8608Road(seed=1.5), ValueError, "seed", id="iso-seed-float"),
    pytest.param(
        lambda: ISO8608Road("Z"),
        ValueError,
        "road_class must be one of ABCDEFGH",
        id="iso-class-Z-lists-the-classes",
    ),
    pytest.param(
        lambda: ISO8608Road("C", length=-1.0), ValueError, "length", id="iso-length-negative"
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)


def test_a_grid_read_again_gives_the_same_heights_summed_once_and_unshared():
    road = ISO8608Road("D", seed=3)
    x = np.linspace(0.0, 300.0, 4001)
    z, _ = road.height(x)
    z[:] = 0.0  # a caller's change reaches no other reader
    again, slope = road.height(x.copy())
    fresh = ISO8608Road("D", seed=3)._evenly_spaced_height(x)
    assert np.array_equal(again, fresh[0]) and np.array_equal(slope, fresh[1])
    # a grid with the same ends and size but other points is summed for itself
    other = x.copy()
    other[1:-1] += 1e-12
    expected = road._evenly_spaced_height(other)[0]
    assert np.array_equal(road.height(other)[0], expected) and not np.array_equal(expected, again)
