"""Sensors: what a controller can know of the truck, with noise and bias.

A controller sees the plant only through a :class:`SensorSet`: named
signals of the catalogue (:mod:`suspension.signals`), each with a white
noise standard deviation at the sample rate and a constant bias.  The
noise of a run comes from one seeded generator, so a run is reproducible
by its seed and two seeds give independent noise.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np


def _finite(name: str, value: float, unit: str, *, positive: bool = False) -> float:
    ok = (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value >= 0 if positive else True)
    )
    if not ok:
        relation = ">= 0 " if positive else ""
        raise ValueError(f"{name} must be a finite number {relation}{unit}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Sensor:
    """One measured signal: y = exact + bias + σ·N(0, 1) at each sample.

    Attributes
    ----------
    signal : str
        Catalogue name (:func:`suspension.signals.catalogue`).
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
        _finite(f"noise of sensor {self.signal!r}", self.noise, "(SI units)", positive=True)
        _finite(f"bias of sensor {self.signal!r}", self.bias, "(SI units)")

    @classmethod
    def from_density(
        cls, signal: str, density: float, sample_time: float, bias: float = 0.0
    ) -> Sensor:
        """A sensor given its noise density (units/√Hz), sampled every ``sample_time`` s.

        White noise of density ρ band-limited to the Nyquist frequency 1/(2T)
        has σ = ρ √(1/(2T)).
        """
        _finite("density", density, "units/√Hz", positive=True)
        if not (_finite("sample_time", sample_time, "s") > 0):
            raise ValueError(f"sample_time must be > 0 s, got {sample_time!r}")
        return cls(signal, density * math.sqrt(1.0 / (2.0 * sample_time)), bias)


#: The sensors a truck can carry, at the noise the linear designs assume
#: (σ at 100 Hz).  Chassis velocities come from integrated accelerometers
#: (band-limited), the road height under a wheel from the axle accelerometer and
#: the suspension deflection (the wheelbase-preview signal).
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
        sensors = tuple(SENSOR_CATALOGUE.values()) if sensors is None else tuple(sensors)
        bad = [s for s in sensors if not isinstance(s, Sensor)]
        if bad:
            raise TypeError(f"sensors must be Sensor objects, got {bad[0]!r}")
        names = [s.signal for s in sensors]
        if len(set(names)) != len(names):
            raise ValueError(f"sensors must measure distinct signals, got {names}")
        self.noise_scale = _finite("noise_scale", noise_scale, "", positive=True)
        self.sensors: Mapping[str, Sensor] = {s.signal: s for s in sensors}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.sensors)

    def check(self, measurements: Sequence[str], who: str) -> None:
        """A ValueError naming what ``who`` reads that no sensor measures."""
        missing = [m for m in measurements if m not in self.sensors]
        if missing:
            raise ValueError(
                f"{who} reads {missing}, which no sensor measures; the sensors are "
                f"{list(self.names)} (full-state knowledge is for ideal mode only)"
            )

    def sigma(self, measurements: Sequence[str]) -> np.ndarray:
        """Noise σ of each signal in ``measurements`` (after ``noise_scale``)."""
        self.check(measurements, "the request")
        return self.noise_scale * np.array([self.sensors[m].noise for m in measurements])

    def reader(self, measurements: Sequence[str], seed: int) -> SensorReader:
        """The noisy readings of ``measurements`` for one run, seeded."""
        self.check(measurements, "the request")
        bias = np.array([self.sensors[m].bias for m in measurements])
        return SensorReader(self.sigma(measurements), bias, seed)

    def describe(self) -> str:
        return ", ".join(f"{n} (σ {s.noise * self.noise_scale:g})" for n, s in self.sensors.items())


class SensorReader:
    """One run's noise stream over a fixed list of signals."""

    def __init__(self, sigma: np.ndarray, bias: np.ndarray, seed: int) -> None:
        if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        self.sigma, self.bias = sigma, bias
        self._rng = np.random.default_rng([int(seed), 0x5E45])

    def __call__(self, exact: np.ndarray) -> np.ndarray:
        """The measured values of one sample."""
        return exact + self.bias + self.sigma * self._rng.standard_normal(self.sigma.size)
