"""The preview sensor: the only way a controller learns the road ahead.

A look-ahead sensor (a laser or camera on the cab) reports road heights up
to ``look_ahead`` metres in front of the front wheel, with height noise,
a latency and positions from the truck's own odometry, whose speed is off
by ``speed_error``.  With ``look_ahead = 0`` it is the wheelbase preview
every truck has without extra hardware: the road under the front wheel,
estimated from the front axle's own measurements, which the rear wheel
meets one wheelbase later.

Two mountings (:data:`MOUNTINGS`):

``"absolute"``
    The idealised sensor: it reports the road's own heights (plus noise),
    as if it hung from a frame that does not move with the truck.
``"body"``
    A real one, on the front of the chassis ``mount_ahead`` metres ahead of
    the front axle.  It measures the range from its mount down to the road,
    so its raw reading holds the chassis's heave and pitch at the mount:
    raw = mount height − road height (+ noise + drift).  Its unit estimates
    the mount's height from its own accelerometer (noise ``imu_noise``,
    bias ``imu_bias``; :class:`~suspension.hardware.inertial.MountHeightFilter`)
    and reports estimated mount height − raw (with ``compensation`` off:
    −raw, the road relative to the moving mount).  It reads the plant's
    motion, so :meth:`PreviewSensor.read` takes the plant's coordinates and
    the plant (whose geometry places the mount).

    Assumed: the unit resolves each return into a vertical distance below
    its mount (the tilt of its beam with the chassis's pitch, which on a
    13.8 m beam would add 13.8 m × pitch, is not modelled); its IMU sits at
    the mount and measures the vertical acceleration (gravity removed, the
    tilt's cos p4 ≈ 1 neglected); each point is measured when the front wheel
    is ``look_ahead`` behind it, the mount's motion at that time interpolated
    between the readings; the unit has been on, at rest, long before the run.

Either may drift slowly (``drift_rms``, ``drift_time``: a first-order
Gauss–Markov offset of the range) and lose readings (``dropout``: the share
of readings lost, independently; their points are simply absent).

The sensor reads the plant's road; what it hands out is a
:class:`PreviewReading` — measured positions and heights — never the road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from suspension.hardware.inertial import MountHeightFilter, RangeDrift
from suspension.hardware.sensors import SENSOR_CATALOGUE
from suspension.roads import Road
from suspension.truck.model import TruckModel
from suspension.validation import check_bool, check_positive, check_seed, is_number

#: Where the preview sensor sits: on an ideal fixed frame, or on the chassis.
MOUNTINGS = ("absolute", "body")
#: Longest front overhang (m ahead of the front axle) a mount may have on the rigid chassis.
MAX_MOUNT_AHEAD = 3.0
#: Points of its grid the sensor takes from the road at once: one evaluation on an even
#: grid (summed by NumPy for an ISO road) instead of one small one per reading.
READ_AHEAD = 4096
#: Highest corner of the mount-height filter (Hz): well below the body modes (1.1 Hz).
MAX_COMPENSATION_CORNER = 0.5
#: The IMU's accelerometer: the toolkit's chassis accelerometer (noise per sample, bias).
CHASSIS_ACCELEROMETER = SENSOR_CATALOGUE["chassis_acc"]
#: Fields that only a body-mounted sensor has (an absolute one keeps their defaults).
_BODY_ONLY = ("mount_ahead", "compensation", "imu_noise", "imu_bias", "compensation_corner")


@dataclass(frozen=True)
class PreviewSpec:
    """What the preview sensor is.

    Attributes
    ----------
    look_ahead : float
        Range ahead of the front wheel (m), >= 0; 0 is wheelbase preview only.
    height_noise : float
        Standard deviation of each height point (m), >= 0.
    latency : float
        Age of a reading when it reaches the controller (s), >= 0.
    speed_error : float
        Relative error of the odometry speed, |e| < 0.5 (0.01: 1 % fast).
    resolution : float
        Spacing of the height points along the road (m), > 0.
    mounting : str
        ``"absolute"`` (the idealised sensor, the default) or ``"body"``
        (on the chassis; see the module docstring).
    mount_ahead : float
        Body mounting: the mount's distance ahead of the front axle (m),
        0 to :data:`MAX_MOUNT_AHEAD`; default 1.2, the front end of the
        modelled chassis (the cab's front mount, a53 = a23 + 1.2 from the
        chassis's centre).  ``look_ahead`` must reach past it.
    drift_rms : float
        RMS of a slow range drift (m), >= 0; 0 (default): none.
    drift_time : float
        Correlation time of that drift (s), > 0; default 30 s, a thermal drift.
    dropout : float
        Share of readings lost, 0 <= dropout < 1 (default 0).
    compensation : bool
        Body mounting: whether the unit adds back its IMU's mount-height
        estimate (default True).
    imu_noise : float
        Body mounting: σ of the IMU's vertical acceleration per reading
        (m/s²), >= 0; default the chassis accelerometer's (0.05).
    imu_bias : float
        Body mounting: its constant bias (m/s²), |bias| <= 1; default the
        chassis accelerometer's (0).
    compensation_corner : float
        Body mounting: corner of the mount-height filter's high-pass (Hz),
        0 < corner <= :data:`MAX_COMPENSATION_CORNER`; default 0.1, the best
        of 0.02–0.2 Hz for the LQ preview on iso-c-20 over three noise seeds (lower
        lets the integrated IMU noise wander further, higher loses more of the
        body's motion).
    """

    look_ahead: float = 10.0
    height_noise: float = 1e-3
    latency: float = 0.0
    speed_error: float = 0.0
    resolution: float = 0.1
    mounting: str = "absolute"
    mount_ahead: float = 1.2
    drift_rms: float = 0.0
    drift_time: float = 30.0
    dropout: float = 0.0
    compensation: bool = True
    imu_noise: float = CHASSIS_ACCELEROMETER.noise
    imu_bias: float = CHASSIS_ACCELEROMETER.bias
    compensation_corner: float = 0.1

    def __post_init__(self) -> None:
        check_positive("look_ahead", self.look_ahead, "m", allow_zero=True)
        check_positive("height_noise", self.height_noise, "m", allow_zero=True)
        check_positive("latency", self.latency, "s", allow_zero=True)
        if not (is_number(self.speed_error) and abs(self.speed_error) < 0.5):
            raise ValueError(
                "speed_error must be a finite number with |speed_error| < 0.5 (relative "
                f"odometry speed error, 0.01: 1 % fast), got {self.speed_error!r}"
            )
        check_positive("resolution", self.resolution, "m")
        if not isinstance(self.mounting, str) or self.mounting not in MOUNTINGS:
            raise ValueError(
                f"mounting must be one of {MOUNTINGS} (an idealised sensor, or one on the "
                f"chassis), got {self.mounting!r}"
            )
        self._check_body_fields()
        check_positive("drift_rms", self.drift_rms, "m", allow_zero=True)
        check_positive("drift_time", self.drift_time, "s")
        if not (is_number(self.dropout) and 0 <= self.dropout < 1):
            raise ValueError(
                "dropout must be a finite number with 0 <= dropout < 1 (the share of "
                f"readings lost), got {self.dropout!r}"
            )

    def _check_body_fields(self) -> None:
        ahead = self.mount_ahead
        if not (is_number(ahead) and 0 <= ahead <= MAX_MOUNT_AHEAD):
            raise ValueError(
                f"mount_ahead must be a finite number from 0 to {MAX_MOUNT_AHEAD:g} m "
                f"(the mount's distance ahead of the front axle), got {ahead!r}"
            )
        check_bool("compensation", self.compensation)
        check_positive("imu_noise", self.imu_noise, "m/s^2", allow_zero=True)
        if not (is_number(self.imu_bias) and abs(self.imu_bias) <= 1.0):
            raise ValueError(
                f"imu_bias must be a finite number with |imu_bias| <= 1 m/s^2, "
                f"got {self.imu_bias!r}"
            )
        corner = self.compensation_corner
        if not (is_number(corner) and 0 < corner <= MAX_COMPENSATION_CORNER):
            raise ValueError(
                "compensation_corner must be a finite number with 0 < compensation_corner <= "
                f"{MAX_COMPENSATION_CORNER:g} Hz (well below the 1.1 Hz body modes), "
                f"got {corner!r}"
            )
        if self.mounting == "absolute":
            changed = [n for n in _BODY_ONLY if getattr(self, n) != _BODY_DEFAULTS[n]]
            if changed:
                raise ValueError(
                    f"{changed[0]} applies only to a body-mounted preview sensor "
                    "(mounting='body'); the absolute sensor does not move with the truck"
                )
        elif self.look_ahead <= ahead:
            raise ValueError(
                f"look_ahead must be > mount_ahead = {ahead:g} m for a body-mounted "
                f"sensor (it looks at the road ahead of its mount), got {self.look_ahead!r}"
            )

    @property
    def body_mounted(self) -> bool:
        return self.mounting == "body"


_BODY_DEFAULTS = {n: PreviewSpec.__dataclass_fields__[n].default for n in _BODY_ONLY}

#: The body-mounted sensor recommended as the realistic default: 15 m ahead of the
#: front wheel from the front of the chassis, compensated by its IMU (the chassis
#: accelerometer's noise), with a 2 mm thermal range drift over 30 s and 1 % of its
#: readings lost (spray, dust, a wet road's reflections).
BODY_MOUNTED_PREVIEW = PreviewSpec(
    look_ahead=15.0, mounting="body", drift_rms=0.002, drift_time=30.0, dropout=0.01
)


@dataclass(frozen=True)
class PreviewReading:
    """Road heights measured since the last reading, in the odometry frame.

    ``positions`` (m) are distances travelled by the front wheel as the
    odometry counts them (true distance × (1 + speed error)); ``speed`` is
    the odometry's speed (m/s); ``taken`` the time the heights were measured.
    """

    taken: float
    positions: np.ndarray
    heights: np.ndarray
    speed: float


class PreviewSensor:
    """A preview sensor on one truck over one road, with its own seeded noise.

    Parameters
    ----------
    road : Road
        The road the plant drives on (read here, never handed out).
    spec : PreviewSpec
        Range, noise, latency, odometry error, resolution, mounting.
    seed : int
        Seed of the height noise (and of the IMU noise, drift and dropouts,
        each from its own stream), >= 0.
    """

    def __init__(self, road: Road, spec: PreviewSpec = PreviewSpec(), seed: int = 0) -> None:
        if not isinstance(road, Road):
            raise TypeError(f"road must be a Road, got {type(road).__name__}")
        if not isinstance(spec, PreviewSpec):
            raise TypeError(f"spec must be a PreviewSpec, got {type(spec).__name__}")
        check_seed(seed)
        self._road, self.spec, self.seed = road, spec, int(seed)
        self.reset()

    def reset(self) -> None:
        spec, seed = self.spec, self.seed
        self._rng = np.random.default_rng([seed, 0x9E71])
        self._covered = 0.0  # true distance up to which heights have been reported
        self._lost = np.random.default_rng([seed, 0xD20F]) if spec.dropout else None
        self._drift = (
            RangeDrift(spec.drift_rms, spec.drift_time, np.random.default_rng([seed, 0xD71F]))
            if spec.drift_rms
            else None
        )
        self._imu_rng = np.random.default_rng([seed, 0x1A7C])
        self._ahead = (0, np.zeros(0))  # the road's heights from a grid point on
        self._mount: MountHeightFilter | None = None
        if spec.body_mounted and spec.compensation:
            self._mount = MountHeightFilter(
                spec.compensation_corner, spec.imu_bias, spec.imu_noise, self._imu_rng
            )
        # what the unit recorded at each read: time, true mount height, its estimate, drift
        self._history: list[tuple[float, float, float, float]] = []

    @property
    def look_ahead(self) -> float:
        return self.spec.look_ahead

    def read(
        self, t: float, p: np.ndarray | None = None, *, model: TruckModel | None = None
    ) -> PreviewReading:
        """The reading that reaches the controller at time ``t`` (s).

        A body-mounted sensor moves with the plant: give the plant's
        coordinates ``p`` at ``t`` and the plant ``model`` (a
        :class:`~suspension.TruckModel`, whose geometry places the mount) at
        every reading, in time order.  The absolute sensor needs neither.
        """
        if not is_number(t):
            raise ValueError(f"t must be a finite number of seconds, got {t!r}")
        spec, v0 = self.spec, self._road.speed
        if spec.body_mounted or self._drift is not None:
            self._record(float(t), p, model)
        taken = float(t) - spec.latency
        reach = v0 * taken + spec.look_ahead  # true distance the sensor sees to
        n = int(math.floor((reach - self._covered) / spec.resolution + 1e-9))
        scale = 1 + spec.speed_error
        if taken < 0 or n < 1:
            return PreviewReading(taken, np.zeros(0), np.zeros(0), v0 * scale)
        x = self._covered + spec.resolution * np.arange(1, n + 1)
        self._covered = float(x[-1])
        z = self._road_heights(x)
        z = z + spec.height_noise * self._rng.standard_normal(x.size)
        if self._history:
            z = self._as_measured(x, z)
        if self._lost is not None and self._lost.random() < spec.dropout:
            x, z = x[:0], z[:0]  # this reading is lost: its points are never reported
        return PreviewReading(taken, x * scale, z, v0 * scale)

    def _road_heights(self, x: np.ndarray) -> np.ndarray:
        """The road's heights at ``x``, increasing points of the sensor's grid (multiples
        of the resolution), from a block of :data:`READ_AHEAD` points read ahead."""
        resolution = self.spec.resolution
        k = np.rint(x / resolution).astype(np.int64)
        start, block = self._ahead
        if k[0] < start or k[-1] >= start + block.size:
            start = int(k[0])
            grid = resolution * np.arange(start, start + max(READ_AHEAD, k.size))
            block = np.asarray(self._road.height(grid)[0], dtype=float)
            self._ahead = (start, block)
        return block[k - start]

    def _record(self, t: float, p, model) -> None:
        """The unit's own sample at ``t``: its mount's motion and its drift."""
        history = self._history
        if history and t < history[-1][0]:
            raise ValueError(
                f"t = {t:g} s is before the last reading ({history[-1][0]:g} s): a "
                "body-mounted or drifting preview sensor reads in time order"
            )
        dt = t - history[-1][0] if history else 0.0
        h = h_est = 0.0
        if self.spec.body_mounted:
            h = _mount_height(model, p, self.spec.mount_ahead)
            if self._mount is not None:
                error = self.spec.imu_bias + self.spec.imu_noise * self._imu_rng.standard_normal()
                h_est = self._mount.update(dt, h, error)
        drift = self._drift.update(dt) if self._drift is not None else 0.0
        if history and dt == 0:
            history[-1] = (t, h, h_est, drift)
        else:
            history.append((t, h, h_est, drift))
        # keep what points still to come may need: from the last sample before them
        first = (self._covered - self.spec.look_ahead) / self._road.speed
        old = 0
        while old + 1 < len(history) and history[old + 1][0] <= first:
            old += 1
        del history[:old]

    def _as_measured(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The heights the unit reports for road ``z`` (noise in) at true positions ``x``.

        Each point was measured when the front wheel was ``look_ahead``
        behind it; the mount's motion and the drift at that time are
        interpolated between the unit's samples.
        """
        times, h, h_est, drift = (np.array(c) for c in zip(*self._history))
        when = (x - self.spec.look_ahead) / self._road.speed
        d = np.interp(when, times, drift)
        if not self.spec.body_mounted:
            return z + d
        raw = np.interp(when, times, h) - z + d  # range below the static ride height
        return np.interp(when, times, h_est) - raw


def _mount_height(model: TruckModel | None, p, mount_ahead: float) -> float:
    """Height of the chassis point ``mount_ahead`` ahead of the front axle (m, from the
    static position): p3 − ξ sin p4, ξ its lever ahead of the chassis's centre."""
    if not isinstance(model, TruckModel) or p is None:
        raise ValueError(
            "a body-mounted preview sensor reads the chassis's motion: call "
            "read(t, p, model=plant) with the plant's coordinates p at t"
        )
    p = np.asarray(p, dtype=float).ravel()
    xi = float(model.parameters.a23) + mount_ahead
    return float(p[2] - xi * math.sin(p[3]))
