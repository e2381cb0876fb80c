"""A preview sensor on the moving chassis (suspension/hardware/preview_sensor.py, inertial.py):
raw ranges carry the body's motion, the IMU compensation takes it out, the absolute sensor
is what it was, drift and dropouts are as specified, bad input is refused.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.signal as sig
from refusals import assert_refuses

from suspension import Simulator, roads
from suspension.hardware.inertial import MountHeightFilter, RangeDrift
from suspension.hardware.preview_sensor import BODY_MOUNTED_PREVIEW, PreviewSensor, PreviewSpec
from suspension.simulation.simulator import output_grid

INF, NAN = math.inf, math.nan
BODY = PreviewSpec(look_ahead=15.0, mounting="body")
DT = 0.02  # the realistic loop's sample time


def _drive(model, road, specs, t_end, forces=None):
    """Readings of sensors ``specs`` on the passive (or force-driven) truck, and the mount.

    Returns (readings per spec, sample times, true mount heights at them).
    """
    sensors = [PreviewSensor(road, s, seed=3) for s in specs]
    readings: list[list] = [[] for _ in specs]
    times, mount = [], []
    xi = model.parameters.a23 + BODY.mount_ahead

    def feedback(t, p, v, u, a):
        for sensor, out in zip(sensors, readings):
            out.append(sensor.read(t, p, model=model))
        times.append(t)
        mount.append(p[2] - xi * math.sin(p[3]))
        return np.zeros(model.n_a) if forces is None else forces(t)

    sim = Simulator(model, road, "state-space", engine="fixed-step")
    sim.engine.run(output_grid(0.0, t_end, DT / 10), 10, feedback)
    return readings, np.array(times), np.array(mount)


def _points(readings):
    x = np.concatenate([r.positions for r in readings])
    return x, np.concatenate([r.heights for r in readings])


def _slow_part_removed(e: np.ndarray, window: int) -> np.ndarray:
    """``e`` minus its moving average over ``window`` points: what changes within seconds."""
    return e - np.convolve(e, np.ones(window) / window, mode="same")


@pytest.fixture(scope="module")
def iso_run(model):
    road = roads.ISO8608Road("C", speed=20.0, seed=0, length=400.0)
    specs = [
        PreviewSpec(look_ahead=15.0, mounting="body", compensation=False),
        PreviewSpec(look_ahead=15.0, mounting="body", imu_noise=0.0, imu_bias=0.05),
        BODY,
    ]
    return road, _drive(model, road, specs, 10.0)


def test_raw_body_readings_carry_the_mount_motion_and_compensation_removes_it(iso_run):
    road, (readings, times, mount) = iso_run
    x = _points(readings[0])[0]  # the same points for every spec
    keep = x > 3.0 * road.speed  # after the start
    raw, ideal_imu, default_imu = ((_points(out)[1] - road.height(x)[0])[keep] for out in readings)
    # the mount's height when each point was seen (the front wheel look_ahead behind it)
    h = np.interp((x[keep] - BODY.look_ahead) / road.speed, times, mount)
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))
    fast = lambda e: rms(_slow_part_removed(e, int(1.0 * road.speed / BODY.resolution)))
    # raw: the road minus the mount's heave and pitch there, as large as that motion
    assert 0.8 < rms(raw) / rms(h) < 1.2
    assert np.corrcoef(raw, -h)[0, 1] > 0.95
    # compensated: what changes within a second (the body modes, 1.1 Hz) is mostly gone,
    # with an IMU without noise (but with a bias) and with the default one; what is left
    # is slow (the road's longest waves, which the truck rides on, the IMU's wander)
    for compensated in (ideal_imu, default_imu):
        assert fast(compensated) < 0.3 * fast(raw)
        assert abs(np.corrcoef(compensated, h)[0, 1]) < 0.5
        assert rms(compensated) < 0.8 * rms(raw)


def test_compensated_readings_of_a_flat_road_stay_flat_while_the_body_moves(model):
    road = roads.FlatRoad(20.0)

    def forces(t):  # heave and pitch the chassis with the actuators, from rest
        return 15e3 * np.array([math.sin(2 * math.pi * 1.1 * t), math.sin(2 * math.pi * 0.8 * t)])

    specs = [
        PreviewSpec(look_ahead=15.0, mounting="body", compensation=False, height_noise=0.0),
        PreviewSpec(look_ahead=15.0, mounting="body", height_noise=0.0, imu_noise=0.0),
        PreviewSpec(look_ahead=15.0, mounting="body", height_noise=0.0),
    ]
    (raw, ideal_imu, default_imu), _, mount = _drive(model, road, specs, 6.0, forces)
    motion = float(np.std(mount))
    assert motion > 0.02  # the body does move (its heave mode is near 1.1 Hz)
    _, z = _points(raw)
    assert np.std(z) == pytest.approx(motion, rel=0.2)  # raw: the motion itself
    for compensated in (ideal_imu, default_imu):
        _, z = _points(compensated)
        assert np.std(z) < 0.2 * motion
        assert np.max(np.abs(z)) < 0.25 * np.max(np.abs(mount))


def _old_readings(road, spec, seed, times):
    """The absolute sensor as it was written before the body mounting: the reference."""
    rng = np.random.default_rng([seed, 0x9E71])
    covered, v, out = 0.0, road.speed, []
    for t in times:
        taken = float(t) - spec.latency
        reach = v * taken + spec.look_ahead
        n = int(math.floor((reach - covered) / spec.resolution + 1e-9))
        if taken < 0 or n < 1:
            out.append((taken, np.zeros(0), np.zeros(0), v * (1 + spec.speed_error)))
            continue
        x = covered + spec.resolution * np.arange(1, n + 1)
        covered = float(x[-1])
        z = road.height(x)[0] + spec.height_noise * rng.standard_normal(x.size)
        scale = 1 + spec.speed_error
        out.append((taken, x * scale, z, v * scale))
    return out


@pytest.mark.parametrize(
    "spec",
    [
        PreviewSpec(look_ahead=15.0),
        PreviewSpec(look_ahead=8.0, height_noise=3e-3, latency=0.03, speed_error=0.02),
        PreviewSpec(look_ahead=0.0, resolution=0.25),
    ],
    ids=["default", "late-noisy-fast", "wheelbase"],
)
def test_the_absolute_sensor_reads_what_it_always_read(model, spec):
    road = roads.ISO8608Road("C", speed=15.0, seed=4, length=200.0)
    times = np.r_[0.0, np.cumsum(np.random.default_rng(1).uniform(0.0, 0.04, 150))]
    sensor = PreviewSensor(road, spec, seed=7)
    p = np.full(model.n_p, 0.01)  # a moving truck must not matter to it
    got = [sensor.read(t, p, model=model) if i % 2 else sensor.read(t) for i, t in enumerate(times)]
    for r, (taken, x, z, speed) in zip(got, _old_readings(road, spec, 7, times)):
        assert (r.taken, r.speed) == (taken, speed)
        assert np.array_equal(r.positions, x)
        # the road's heights now come from its even-grid sum read ahead, which the
        # road's own test holds to its CasADi expression to 1e-12
        assert np.max(np.abs(r.heights - z), initial=0.0) < 1e-12


@pytest.mark.parametrize("block", [3, 16, 4096])
def test_the_road_read_ahead_in_blocks_is_the_road_across_every_block_edge(
    model, monkeypatch, block
):
    # blocks shorter than one reading (3), a few readings (16) and the default
    import suspension.hardware.preview_sensor as preview

    monkeypatch.setattr(preview, "READ_AHEAD", block)
    road = roads.ISO8608Road("D", speed=25.0, seed=2, length=300.0)
    spec = PreviewSpec(look_ahead=12.0, height_noise=0.0, resolution=0.05)
    sensor = PreviewSensor(road, spec, seed=1)
    times = np.arange(0.0, 4.0, 0.02)
    for (taken, x, z, _), t in zip(_old_readings(road, spec, 1, times), times):
        r = sensor.read(t)
        assert r.taken == taken and np.array_equal(r.positions, x)
        assert np.max(np.abs(r.heights - z), initial=0.0) < 1e-12


def test_drift_has_its_rms_and_time_constant():
    drift = RangeDrift(0.01, 2.0, np.random.default_rng(0))
    values = np.array([drift.update(0.1) for _ in range(40_000)])  # 4000 s, 2000 τ
    assert np.std(values) == pytest.approx(0.01, rel=0.08)
    lag = 20  # one time constant
    rho = np.corrcoef(values[:-lag], values[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1), abs=0.08)
    # in the sensor: a flat road read as the drift, the same for both mountings
    road = roads.FlatRoad(20.0)
    spec = PreviewSpec(look_ahead=5.0, height_noise=0.0, drift_rms=0.004, drift_time=1.0)
    sensor = PreviewSensor(road, spec, seed=2)
    z = np.concatenate([sensor.read(t).heights for t in np.arange(0.0, 400.0, 0.05)])
    assert np.std(z) == pytest.approx(0.004, rel=0.15)
    assert np.mean(np.abs(np.diff(z))) < 0.05 * 0.004  # slow: small steps between points


def test_dropouts_lose_their_share_of_readings_and_nothing_else():
    road = roads.ISO8608Road("C", speed=20.0, seed=1, length=2000.0)
    spec = PreviewSpec(look_ahead=10.0, height_noise=0.0, dropout=0.2)
    sensor = PreviewSensor(road, spec, seed=5)
    whole = PreviewSensor(road, dataclasses.replace(spec, dropout=0.0), seed=5)
    times = np.arange(0.0, 60.0, DT)
    got, full = [sensor.read(t) for t in times], [whole.read(t) for t in times]
    lost = [g.positions.size == 0 and f.positions.size > 0 for g, f in zip(got, full)]
    assert np.mean(lost) == pytest.approx(0.2, abs=0.03)
    for g, f in zip(got, full):  # a reading is all there or all gone, never made up
        if g.positions.size:
            assert np.array_equal(g.positions, f.positions) and np.array_equal(g.heights, f.heights)


def test_the_imu_filter_is_the_filtered_double_integral_of_the_measured_acceleration():
    """The split ĥ = G h + G/s² e equals filtering ḧ + e integrated finely: no truth at low
    frequency, a bias without offset, the body modes kept."""
    corner, bias = 0.05, 0.03
    w = 2 * math.pi * corner
    fine = np.arange(0.0, 60.0, 1e-3)
    ramp = np.clip(fine / 5.0, 0.0, 1.0) ** 3  # from rest
    h = ramp * (0.01 * np.sin(2 * math.pi * 1.1 * fine) + 0.005 * np.sin(2 * math.pi * 0.4 * fine))
    h = h + 0.05 * (1 - np.cos(2 * math.pi * 0.005 * fine))  # a slow rise the IMU cannot see
    acc = np.gradient(np.gradient(h, fine), fine)
    error = bias + 0.02 * np.sin(2 * math.pi * 0.3 * fine)
    # G/s² = (s² + 4ωs)/(s + ω)⁴ on the measured acceleration, from its steady state at
    # rest with the bias, integrated on a 1 ms grid (the IMU's own rate)
    A, B, C, D = _companion(w)
    steady = -np.linalg.solve(A, B.ravel()) * bias
    _, reference, _ = sig.lsim(sig.StateSpace(A, B, C, D), acc + error, fine, X0=steady)
    f = MountHeightFilter(corner, warm_up_bias=bias)
    step = 20  # 50 Hz
    got = np.array([f.update(DT if i else 0.0, h[i], error[i]) for i in range(0, fine.size, step)])
    assert np.max(np.abs(got - reference[::step])) < 1e-5  # 10 µm on a 2 cm motion
    # what it cannot see: the slow rise (5 cm), left out, not read from the truth
    assert np.max(np.abs(got - h[::step])) > 0.02


def _companion(w):
    """(A, B, C, D) of (s² + 4ωs)/(s + ω)⁴, written out again for the reference."""
    A = np.zeros((4, 4))
    A[:3, 1:] = np.eye(3)
    A[3] = -np.array([w**4, 4 * w**3, 6 * w**2, 4 * w])
    return A, np.array([[0.0], [0.0], [0.0], [1.0]]), np.array([[0.0, 4 * w, 1.0, 0.0]]), [[0.0]]


def test_a_constant_bias_leaves_no_offset():
    f = MountHeightFilter(0.05, warm_up_bias=0.2)
    heights = [f.update(DT if k else 0.0, 0.0, 0.2) for k in range(2000)]
    assert np.max(np.abs(heights)) < 1e-9


def test_the_recommended_body_sensor_is_body_mounted_and_compensated():
    spec = BODY_MOUNTED_PREVIEW
    assert spec.mounting == "body" and spec.compensation and spec.look_ahead == 15.0


def _body_sensor():
    return PreviewSensor(roads.FlatRoad(20.0), BODY)


REALISM_CASES = [
    pytest.param(
        lambda: PreviewSpec(mounting="roof"), ValueError, ("mounting", "'body'"), id="mount"
    ),
    pytest.param(lambda: PreviewSpec(mounting=None), ValueError, "mounting", id="mount-none"),
    pytest.param(
        lambda: PreviewSpec(mounting="body", mount_ahead=-0.1),
        ValueError,
        ("mount_ahead", "0 to 3 m"),
        id="mount-ahead-negative",
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", mount_ahead=3.5), ValueError, "mount_ahead", id="far"
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", mount_ahead=NAN), ValueError, "mount_ahead", id="nan"
    ),
    pytest.param(
        lambda: PreviewSpec(look_ahead=1.0, mounting="body"),
        ValueError,
        ("look_ahead", "> mount_ahead = 1.2 m"),
        id="looks-behind-its-mount",
    ),
    pytest.param(lambda: PreviewSpec(drift_rms=-1e-3), ValueError, ("drift_rms", ">= 0"), id="d"),
    pytest.param(lambda: PreviewSpec(drift_rms=INF), ValueError, "drift_rms", id="drift-inf"),
    pytest.param(lambda: PreviewSpec(drift_time=0.0), ValueError, ("drift_time", "> 0"), id="dt0"),
    pytest.param(lambda: PreviewSpec(dropout=1.0), ValueError, ("dropout", "< 1"), id="drop-1"),
    pytest.param(lambda: PreviewSpec(dropout=-0.1), ValueError, "dropout", id="drop-negative"),
    pytest.param(lambda: PreviewSpec(dropout=True), ValueError, "dropout", id="drop-bool"),
    pytest.param(
        lambda: PreviewSpec(mounting="body", compensation=1),
        ValueError,
        ("compensation", "True or False"),
        id="compensation-int",
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", imu_noise=-0.01), ValueError, "imu_noise", id="in"
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", imu_bias=2.0),
        ValueError,
        ("imu_bias", "<= 1 m/s^2"),
        id="imu-bias-large",
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", imu_bias=NAN), ValueError, "imu_bias", id="ib-nan"
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", compensation_corner=0.0),
        ValueError,
        ("compensation_corner", "0.5 Hz"),
        id="corner-0",
    ),
    pytest.param(
        lambda: PreviewSpec(mounting="body", compensation_corner=1.0),
        ValueError,
        "compensation_corner",
        id="corner-above-body-modes",
    ),
    pytest.param(
        lambda: PreviewSpec(compensation=False),
        ValueError,
        ("compensation", "mounting='body'"),
        id="absolute-has-no-compensation",
    ),
    pytest.param(
        lambda: PreviewSpec(imu_noise=0.1),
        ValueError,
        ("imu_noise", "mounting='body'"),
        id="absolute-has-no-imu",
    ),
    pytest.param(
        lambda: _body_sensor().read(0.0),
        ValueError,
        ("body-mounted", "read(t, p, model=plant)"),
        id="body-read-without-state",
    ),
    pytest.param(
        lambda: _body_sensor().read(0.0, np.zeros(11)),
        ValueError,
        "model=plant",
        id="body-read-without-model",
    ),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_body_mounting_input(call, error, fragments):
    assert_refuses(call, error, fragments)


def test_a_body_sensor_reads_in_time_order(model):
    sensor = _body_sensor()
    sensor.read(0.1, np.zeros(model.n_p), model=model)
    with pytest.raises(ValueError, match="before the last reading"):
        sensor.read(0.05, np.zeros(model.n_p), model=model)
