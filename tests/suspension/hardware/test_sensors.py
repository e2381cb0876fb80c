"""Sensors (suspension/hardware/sensors.py): noise of its σ, reproducible by seed, exact
readings at noise scale 0, the catalogue of signals, and the values refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import assert_refuses

from suspension import TruckModel
from suspension.hardware.sensors import KNOWN_SIGNALS, SENSOR_CATALOGUE, Sensor, SensorSet

INF, NAN = math.inf, math.nan


_SMALL = [Sensor("seat_acc", 0.1)]


def test_sensor_noise_is_reproducible_by_seed_and_differs_between_seeds():
    sensors = SensorSet([Sensor("seat_acc", 0.1, bias=0.02), Sensor("x13", 1e-3)])
    draws = [sensors.reader(["seat_acc", "x13"], s)(np.zeros(2)) for s in (3, 3, 4)]
    assert np.array_equal(draws[0], draws[1]) and not np.allclose(draws[0], draws[2])
    many = sensors.reader(["seat_acc"], 0)
    values = np.array([many(np.zeros(1))[0] for _ in range(4000)])
    assert values.mean() == pytest.approx(0.02, abs=0.01)
    assert values.std() == pytest.approx(0.1, rel=0.05)


def test_noise_density_sigma_is_band_limited_to_nyquist():
    """σ = ρ √(1/(2T)): 0.02 units/√Hz at 200 Hz (Nyquist 100 Hz) is σ = 0.2."""
    s = Sensor.from_density("seat_acc", 0.02, 0.005, bias=0.1)
    assert s.noise == pytest.approx(0.2, rel=1e-12) and s.bias == 0.1
    faster = Sensor.from_density("seat_acc", 0.02, 0.0025)
    assert faster.noise == pytest.approx(math.sqrt(2) * s.noise, rel=1e-12)
    assert Sensor.from_density("seat_acc", 0.0, 0.01).noise == 0.0


def test_sensor_noise_has_its_sigma_and_is_reproducible_by_seed():
    sensors = SensorSet([Sensor("seat_acc", 0.2, bias=0.05), Sensor("x13", 1e-3)])
    exact = np.array([1.0, -0.02])
    read = sensors.reader(["seat_acc", "x13"], seed=7)
    y = np.array([read(exact) for _ in range(20000)])
    assert np.allclose(y.mean(axis=0), exact + [0.05, 0.0], atol=4 * np.array([0.2, 1e-3]) / 141)
    assert np.allclose(y.std(axis=0), [0.2, 1e-3], rtol=0.03)
    again = sensors.reader(["seat_acc", "x13"], seed=7)
    other = sensors.reader(["seat_acc", "x13"], seed=8)
    first = np.array([again(exact) for _ in range(5)])
    assert np.array_equal(first, y[:5])
    assert not np.allclose(np.array([other(exact) for _ in range(5)]), first)


def test_noise_scale_zero_gives_the_exact_value_plus_bias():
    sensors = SensorSet([Sensor("seat_acc", 0.3, bias=0.05), Sensor("x13", 1e-3)], noise_scale=0)
    assert np.array_equal(sensors.sigma(["x13", "seat_acc"]), [0.0, 0.0])
    read = sensors.reader(["x13", "seat_acc"], seed=3)
    exact = np.array([0.01, -2.0])
    for _ in range(3):
        assert np.array_equal(read(exact), exact + [0.0, 0.05])
    # the scale multiplies every σ, in the order asked for
    assert np.allclose(SensorSet(noise_scale=2.0).sigma(["x13", "seat_acc"]), [2e-3, 0.1])


def test_the_sensor_catalogue_knows_every_signal_and_only_those():
    from suspension.truck.signals import signal_names

    model = TruckModel(actuators=("13", "23"))
    names = set(signal_names(model))
    assert names <= KNOWN_SIGNALS
    extra = KNOWN_SIGNALS - names
    assert all(n.startswith("actuator") for n in extra), sorted(extra)
    assert set(SENSOR_CATALOGUE) <= names
    Sensor("actuator13", 10.0)  # an actuator's force sensor is a sensor too


REALISM_CASES = [
    # sensors
    pytest.param(lambda: Sensor("seat_acc", -0.1), ValueError, ("noise", ">= 0"), id="noise-neg"),
    pytest.param(lambda: Sensor("seat_acc", NAN), ValueError, "noise", id="noise-nan"),
    pytest.param(lambda: Sensor("seat_acc", True), ValueError, "noise", id="noise-bool"),
    pytest.param(lambda: Sensor("seat_acc", "0.1"), ValueError, "noise", id="noise-string"),
    pytest.param(lambda: Sensor("seat_acc", 0.1, INF), ValueError, "bias", id="bias-inf"),
    pytest.param(lambda: Sensor("", 0.1), ValueError, "signal", id="signal-empty"),
    pytest.param(lambda: Sensor(3, 0.1), ValueError, "signal", id="signal-number"),
    pytest.param(lambda: Sensor("nosuch", 0.1), ValueError, "'nosuch'", id="signal-unknown"),
    pytest.param(
        lambda: Sensor("seat_accel", 0.1),
        ValueError,
        ("'seat_accel'", "did you mean", "'seat_acc'"),
        id="signal-typo-suggests-the-name",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", -1.0, 0.01),
        ValueError,
        ("density", ">= 0"),
        id="density-negative",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, 0.0),
        ValueError,
        ("sample_time", "> 0"),
        id="density-sample-time-0",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, NAN),
        ValueError,
        ("sample_time", "> 0"),
        id="density-sample-time-nan",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, True),
        ValueError,
        "sample_time",
        id="density-sample-time-bool",
    ),
    # sensor sets
    pytest.param(lambda: SensorSet([]), ValueError, ("at least one", "None"), id="set-empty"),
    pytest.param(
        lambda: SensorSet([Sensor("x13", 1e-3), Sensor("x13", 2e-3)]),
        ValueError,
        ("distinct", "x13"),
        id="set-duplicate-sensors",
    ),
    pytest.param(lambda: SensorSet("seat_acc"), TypeError, ("sequence", "str"), id="set-str"),
    pytest.param(
        lambda: SensorSet(["seat_acc"]),
        TypeError,
        ("Sensor objects", "SENSOR_CATALOGUE['seat_acc']"),
        id="set-of-names",
    ),
    pytest.param(
        lambda: SensorSet({"seat_acc": Sensor("seat_acc", 0.1)}), TypeError, "dict", id="set-dict"
    ),
    pytest.param(
        lambda: SensorSet(Sensor("seat_acc", 0.1)), TypeError, "Sensor", id="set-one-sensor"
    ),
    pytest.param(lambda: SensorSet(noise_scale=-1), ValueError, "noise_scale", id="scale-neg"),
    pytest.param(lambda: SensorSet(noise_scale=NAN), ValueError, "noise_scale", id="scale-nan"),
    pytest.param(lambda: SensorSet(noise_scale=True), ValueError, "noise_scale", id="scale-bool"),
    pytest.param(
        lambda: SensorSet(_SMALL).check(["seat_acc", "x13"], "controller 'lqr'"),
        ValueError,
        ("controller 'lqr'", "['x13']", "no sensor measures", "['seat_acc']"),
        id="check-names-the-reader-and-the-missing-sensor",
    ),
    pytest.param(
        lambda: SensorSet().check("seat_acc", "controller 'x'"),
        TypeError,
        ("controller 'x'", "sequence"),
        id="check-a-lone-string",
    ),
    pytest.param(
        lambda: SensorSet(_SMALL).sigma(["a1"], who="the EKF"),
        ValueError,
        ("the EKF", "a1"),
        id="sigma-names-who",
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], -1), ValueError, "seed", id="reader-seed-neg"
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], 1.5), ValueError, "seed", id="reader-seed-float"
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], True), ValueError, "seed", id="reader-seed-bool"
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)
