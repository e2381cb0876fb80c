"""Sensors: what a controller can know of the truck, with noise and bias.

A controller sees the plant only through a :class:`SensorSet`: named
signals of the catalogue (:mod:`suspension.truck.signals`), each with a white
noise standard deviation at the sample rate and a constant bias.  The
noise of a run comes from one seeded generator, so a run is reproducible
by its seed and two seeds give independent noise.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from suspension.truck.model import COORDINATES, ELEMENTS, ROAD_INPUTS, STOP_ELEMENTS
from suspension.validation import check_number, check_positive, check_sample_time, check_seed

#: Every name a sensor may measure: the signal catalogue's names
#: (:func:`suspension.truck.signals.signal_names`), for a truck with an actuator at
#: any element.  Kept here as plain names so that a Sensor is checked without
#: building the symbolic model; a test pins it to the catalogue.
KNOWN_SIGNALS: frozenset[str] = frozenset(
    (
        "seat_acc",
        "cabin_acc",
        "cabin_pitch_acc",
        "chassis_acc",
        "chassis_pitch_acc",
        "chassis_vel_rear",
        "chassis_vel_front",
        "tyre_force_rear",
        "tyre_force_front",
        "tyre_load_rear",
        "tyre_load_front",
        *ROAD_INPUTS,
        *(f"{kind}{c[0][1:]}" for c in COORDINATES for kind in "pva"),
        *(f"{kind}{e}{tail}" for e in ELEMENTS for kind, tail in (("x", ""), ("x", "_dot"))),
        *(f"F{e}" for e in ELEMENTS),
        *(f"stop{e}" for e in STOP_ELEMENTS),
        *(f"actuator{e}" for e in ELEMENTS),
    )
)


def _measurement_names(measurements, who: str) -> list[str]:
    """``measurements`` as a list of names; a TypeError for a lone string or non-names."""
    if isinstance(measurements, str) or not isinstance(measurements, Sequence):
        raise TypeError(
            f"the measurements of {who} must be a sequence of signal names, "
            f"got {type(measurements).__name__} {measurements!r}"
        )
    bad = [m for m in measurements if not isinstance(m, str)]
    if bad:
        raise TypeError(f"the measurements of {who} must be signal names, got {bad[0]!r}")
    return list(measurements)


@dataclass(frozen=True)
class Sensor:
    """One measured signal: y = exact + bias + σ·N(0, 1) at each sample.

    Attributes
    ----------
    signal : str
        Catalogue name (:func:`suspension.truck.signals.catalogue`).
    noise : float
        Standard deviation σ of the white noise at the controller's sample
        rate (SI units of the signal), >= 0.
    bias : float
        Constant offset (SI units).
    """

    signal: str
    noise: float
    bias: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.signal, str) or not self.signal:
            raise ValueError(f"Sensor.signal must be a signal name, got {self.signal!r}")
        if self.signal not in KNOWN_SIGNALS:
            close = difflib.get_close_matches(self.signal, sorted(KNOWN_SIGNALS), n=3)
            hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
            raise ValueError(
                f"Sensor.signal {self.signal!r} is no signal of the catalogue "
                f"(suspension.truck.signals.signal_names){hint}"
            )
        check_positive(
            f"noise of sensor {self.signal!r}", self.noise, "(SI units)", allow_zero=True
        )
        check_number(f"bias of sensor {self.signal!r}", self.bias, "(SI units)")

    @classmethod
    def from_density(
        cls, signal: str, density: float, sample_time: float, bias: float = 0.0
    ) -> Sensor:
        """A sensor given its noise density (units/√Hz), sampled every ``sample_time`` s.

        White noise of density ρ band-limited to the Nyquist frequency 1/(2T)
        has σ = ρ √(1/(2T)).
        """
        check_positive("density", density, "units/√Hz", allow_zero=True)
        check_sample_time(sample_time)
        return cls(signal, density * math.sqrt(1.0 / (2.0 * sample_time)), bias)


#: The sensors a truck can carry, at the noise the linear designs assume
#: (σ per sample, whatever the controller's rate).  Chassis velocities come from
#: integrated accelerometers (band-limited), the road height under a wheel from the
#: axle accelerometer and the suspension deflection (the wheelbase-preview signal).
SENSOR_CATALOGUE: dict[str, Sensor] = {
    s.signal: s
    for s in (
        Sensor("seat_acc", 0.05),
        Sensor("cabin_acc", 0.05),
        Sensor("chassis_acc", 0.05),
        Sensor("chassis_pitch_acc", 0.02),
        Sensor("chassis_vel_rear", 0.01),
        Sensor("chassis_vel_front", 0.01),
        Sensor("a1", 0.1),
        Sensor("a2", 0.1),
        Sensor("x13", 1e-3),
        Sensor("x23", 1e-3),
        Sensor("u_rear", 2e-3),
        Sensor("u_front", 2e-3),
    )
}


#: The accelerometers of the catalogue: the sensors whose bias the estimators learn.
ACCELEROMETERS = ("seat_acc", "cabin_acc", "chassis_acc", "chassis_pitch_acc", "a1", "a2")


class SensorSet:
    """The sensors a truck carries: the only window controllers have on the plant.

    Parameters
    ----------
    sensors : sequence of Sensor, or None
        Default :data:`SENSOR_CATALOGUE`.
    noise_scale : float
        Multiplies every σ (0: exact measurements with bias only), >= 0.
    """

    def __init__(self, sensors: Sequence[Sensor] | None = None, noise_scale: float = 1.0) -> None:
        if isinstance(sensors, (str, Mapping, Sensor)) or not (
            sensors is None or isinstance(sensors, (Sequence, set, frozenset))
        ):
            raise TypeError(
                "sensors must be a sequence of Sensor objects or None (the whole "
                f"SENSOR_CATALOGUE), got {type(sensors).__name__} {sensors!r}"
            )
        sensors = tuple(SENSOR_CATALOGUE.values()) if sensors is None else tuple(sensors)
        bad = [s for s in sensors if not isinstance(s, Sensor)]
        if bad:
            hint = (
                f" (for a name, use SENSOR_CATALOGUE[{bad[0]!r}] or Sensor({bad[0]!r}, noise))"
                if isinstance(bad[0], str)
                else ""
            )
            raise TypeError(f"sensors must be Sensor objects, got {bad[0]!r}{hint}")
        if not sensors:
            raise ValueError(
                "sensors must hold at least one Sensor (None: the whole SENSOR_CATALOGUE)"
            )
        names = [s.signal for s in sensors]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"sensors must measure distinct signals; {repeated} more than once")
        self.noise_scale = check_positive("noise_scale", noise_scale, allow_zero=True)
        self.sensors: Mapping[str, Sensor] = {s.signal: s for s in sensors}

    def _key(self) -> tuple:
        return (self.noise_scale, tuple(sorted(self.sensors.items())))

    def __eq__(self, other: object) -> bool:
        """Sets of the same sensors at the same noise scale are equal (conditions compare so)."""
        return isinstance(other, SensorSet) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.sensors)

    def check(self, measurements: Sequence[str], who: str) -> None:
        """A ValueError naming what ``who`` reads that no sensor measures."""
        missing = [m for m in _measurement_names(measurements, who) if m not in self.sensors]
        if missing:
            raise ValueError(
                f"{who} reads {missing}, which no sensor measures; the sensors are "
                f"{list(self.names)} (full-state knowledge is for ideal mode only)"
            )

    def sigma(self, measurements: Sequence[str], who: str = "the request") -> np.ndarray:
        """Noise σ of each signal in ``measurements`` (after ``noise_scale``).

        ``who`` (for example ``"controller 'lqr'"``) is named in the error
        when a signal has no sensor.
        """
        self.check(measurements, who)
        return self.noise_scale * np.array([self.sensors[m].noise for m in measurements])

    def design_sigma(self, measurements: Sequence[str], who: str = "the request") -> np.ndarray:
        """σ an estimator is designed with: :meth:`sigma`, or where that is 0 (exact
        readings) the sensor's own σ, else the catalogue's, else 1e-6 — a Kalman
        gain needs σ > 0, and trusting an exact sensor fully is what it then does.
        """
        sigma = self.sigma(measurements, who)
        for i, m in enumerate(measurements):
            if sigma[i] == 0:
                own = self.sensors[m].noise
                fallback = SENSOR_CATALOGUE[m].noise if m in SENSOR_CATALOGUE else 0.0
                sigma[i] = own or fallback or 1e-6
        return sigma

    def reader(
        self, measurements: Sequence[str], seed: int, who: str = "the request"
    ) -> SensorReader:
        """The noisy readings of ``measurements`` for one run, seeded (integer >= 0)."""
        self.check(measurements, who)
        bias = np.array([self.sensors[m].bias for m in measurements])
        return SensorReader(self.sigma(measurements, who), bias, seed)

    def describe(self) -> str:
        return ", ".join(f"{n} (σ {s.noise * self.noise_scale:g})" for n, s in self.sensors.items())


class SensorReader:
    """One run's noise stream over a fixed list of signals."""

    def __init__(self, sigma: np.ndarray, bias: np.ndarray, seed: int) -> None:
        check_seed(seed)
        self.sigma, self.bias = sigma, bias
        self._rng = np.random.default_rng([int(seed), 0x5E45])

    def __call__(self, exact: np.ndarray) -> np.ndarray:
        """The measured values of one sample."""
        return exact + self.bias + self.sigma * self._rng.standard_normal(self.sigma.size)

    def draws(self, n_samples: int) -> np.ndarray:
        """The standard normals of the next ``n_samples`` samples, (n_samples, n_signals).

        The same numbers as ``n_samples`` calls would draw, in the same order
        (the generator fills the block row by row): a compiled run reads
        ``exact + bias + sigma * draws[k]`` at sample k, as a call would.
        """
        return self._rng.standard_normal((int(n_samples), self.sigma.size))
