"""A multisine road: a sum of sines at chosen temporal frequencies, for frequency responses."""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension.roads.base import Road
from suspension.validation import check_positive


class MultisineRoad(Road):
    """z(x) = ramp(x) · Σ_i A_i sin(2π f_i x / v + φ_i): the front wheel sees the sines at f_i.

    Each line is a temporal frequency f_i (Hz) at the road's speed v; the
    phases are Schroeder's (a low crest factor: the sum stays small, so the
    truck stays in its linear range at a given amplitude per line).  The
    profile rises over the first ``ramp_length`` metres with a C¹ half-cosine
    so that the run starts without a kink.

    Parameters
    ----------
    frequencies_hz : sequence of float
        The lines (Hz), distinct and > 0.
    amplitude : float
        Height of each line (m), > 0.
    speed : float
        Forward speed (m/s).
    ramp_length : float
        Distance (m) over which the profile rises to full height, >= 0.
    """

    def __init__(
        self,
        frequencies_hz: Sequence[float],
        amplitude: float,
        speed: float = 20.0,
        *,
        ramp_length: float = 10.0,
    ) -> None:
        super().__init__(speed)
        f = np.asarray(frequencies_hz, dtype=float).ravel()
        if f.size == 0 or not np.all(np.isfinite(f) & (f > 0)) or np.unique(f).size != f.size:
            raise ValueError(
                f"frequencies_hz must be distinct finite frequencies > 0 Hz, got {frequencies_hz!r}"
            )
        self.frequencies = f
        self.amplitude = check_positive("amplitude", amplitude, "m")
        self.ramp_length = check_positive("ramp_length", ramp_length, "m", allow_zero=True)
        k = np.arange(1, f.size + 1)
        self.phases = -np.pi * k * (k - 1) / f.size  # Schroeder

    def profile(self, x: ca.SX) -> ca.SX:
        z = 0
        for f, phase in zip(self.frequencies, self.phases):
            z = z + self.amplitude * ca.sin(2 * math.pi * f / self.speed * x + phase)
        if self.ramp_length == 0:
            return z
        s = ca.fmin(x / self.ramp_length, 1)
        return z * 0.5 * (1 - ca.cos(math.pi * s))

    def front_phasors(self) -> np.ndarray:
        """Complex amplitude R_i of each line at the front wheel, z_front(t) = Re Σ R_i e^{jω_i t}
        once the ramp is past."""
        return -1j * self.amplitude * np.exp(1j * self.phases)

    def breakpoints(self) -> tuple[float, ...]:
        # the ramp's end: the profile's second derivative jumps there, not its slope
        return (0.0,) if self.ramp_length == 0 else ()

    def feature_length(self) -> float:
        return self.speed / float(self.frequencies.max())

    def describe(self) -> str:
        return (
            f"multisine road, {self.frequencies.size} lines {self.frequencies.min():g}–"
            f"{self.frequencies.max():g} Hz, {1e3 * self.amplitude:g} mm each, "
            f"at {self.speed:g} m/s"
        )
