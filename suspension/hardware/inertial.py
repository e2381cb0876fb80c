"""What a body-mounted preview sensor's unit computes besides ranges: its own motion.

A preview sensor on the chassis measures the road relative to its mount, so
its ECU estimates the mount's height from the accelerometer of its IMU
(:class:`MountHeightFilter`) and adds it back.  Double integration of an
accelerometer with noise and bias cannot be done open loop (a bias b grows
into b t²/2); the filter is the double integrator with a fourth-order
high-pass in front of it,

    ĥ(s) = G(s)/s² · a_m(s),    G(s) = s³ (s + 4ω) / (s + ω)⁴,

with a_m the measured acceleration (true + noise + bias).  Its error on the
true motion h is (1 − G) h ≈ 6 ω²/s² h: second order in ω/frequency, so a
corner far below the body modes (1.1–1.2 Hz) leaves them almost untouched
(4.5 % at 1.15 Hz for a 0.1 Hz corner), and a constant bias settles to no
offset at all (the final value of G/s² · b/s is 0).  What it cannot see is
the mount's motion below the corner; on a road whose waves are longer than
the truck follows that is the road itself, so the compensated profile loses
its slowest waves and wanders slowly with the integrated accelerometer
noise: an error common to both wheels that changes over tens of seconds.

How the IMU is simulated.  The plant's state reaches the sensor only at the
readings (50 Hz in the realistic loop), and the chassis vibrates there well
above 25 Hz (the axles and the road's short waves through the dampers):
accelerations sampled at that rate and integrated twice alias that
vibration into metres of drift.  A real IMU samples at ~1 kHz behind an
anti-aliasing filter and integrates itself (its delta-velocity output), so
the double integral of its true acceleration is the true change of height.
The filter is therefore evaluated in its exact linear split,

    ĥ = G · h + G/s² · (noise + bias),

G on the true mount height h (smooth enough for the readings' first-order
hold) and the double integrator with the high-pass on the accelerometer's
errors: the same ĥ as filtering a continuously integrated a_m, never h
itself at low frequency.

:class:`RangeDrift` is the slow drift of a range sensor: a first-order
Gauss–Markov process (stationary from the start, as in a unit that has been
switched on for a while).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from suspension.validation import check_number, check_positive

#: Step (s) of the warm-up at rest before the run: the IMU filter starts in the
#: state of a unit that has been on for ten time constants with the truck parked
#: (the realistic loop's sample time; its noise per step is the IMU's σ).
WARM_UP_STEP = 0.02
#: Warm-up length in filter time constants 1/ω.
WARM_UP_TIME_CONSTANTS = 10.0


def _companion(corner_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C_low, C_acc) over the denominator (s + ω)⁴, controllable canonical form.

    C_low gives 1 − G = (6ω²s² + 4ω³s + ω⁴)/(s + ω)⁴ (what the high-pass
    takes from a height), C_acc gives G/s² = (s² + 4ωs)/(s + ω)⁴ (an
    acceleration to the height estimate).
    """
    w = 2 * math.pi * corner_hz
    A = np.zeros((4, 4))
    A[:3, 1:] = np.eye(3)
    A[3] = -np.array([w**4, 4 * w**3, 6 * w**2, 4 * w])
    B = np.array([0.0, 0.0, 0.0, 1.0])
    C_low = np.array([w**4, 4 * w**3, 6 * w**2, 0.0])
    C_acc = np.array([0.0, 4 * w, 1.0, 0.0])
    return A, B, C_low, C_acc


class MountHeightFilter:
    """The mount's height from its IMU: high-passed double integration (module docstring).

    Each :meth:`update` takes the mount's true height (m, from the static
    ride height) and the accelerometer's error (m/s², noise and bias) at one
    sample and returns the unit's estimate there; between samples both are
    taken to change linearly (the exact first-order-hold discretisation, so
    uneven sample times are fine).  Before the first sample the truck was at
    rest at its static height.

    Parameters
    ----------
    corner : float
        Corner frequency of the high-pass (Hz), > 0.
    warm_up_bias : float
        The accelerometer's bias (m/s²): the filter starts in the state it
        settles to after running at rest with it (no bias transient).
    warm_up_noise : float
        The accelerometer's σ (m/s²) during a warm-up of ten time constants,
        so that the slow wander of the integrated noise is there at the start.
    rng : numpy Generator, optional
        Draws the warm-up noise (needed when ``warm_up_noise`` > 0).
    """

    def __init__(
        self,
        corner: float,
        warm_up_bias: float = 0.0,
        warm_up_noise: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.corner = check_positive("corner", corner, "Hz")
        check_number("warm_up_bias", warm_up_bias, "m/s^2")
        check_positive("warm_up_noise", warm_up_noise, "m/s^2", allow_zero=True)
        self.A, self.B, self._c_low, self._c_acc = _companion(self.corner)
        self._steps: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._zh = np.zeros(4)  # the low-pass of the height: at rest, 0
        # at rest with a constant bias the error filter's state settles to −A⁻¹ B b
        self._ze = -np.linalg.solve(self.A, self.B) * warm_up_bias
        self._h, self._e = 0.0, float(warm_up_bias)  # the last sample
        self._started = False
        if warm_up_noise > 0:
            if rng is None:
                raise ValueError("a warm-up with noise needs rng (a numpy Generator)")
            n = int(math.ceil(WARM_UP_TIME_CONSTANTS / (2 * math.pi * self.corner) / WARM_UP_STEP))
            errors = warm_up_bias + warm_up_noise * rng.standard_normal(n + 1)
            self._e = float(errors[0])
            for e in errors[1:]:
                self._advance(WARM_UP_STEP, 0.0, float(e))

    @property
    def height(self) -> float:
        """The present estimate (m)."""
        return float(self._h - self._c_low @ self._zh + self._c_acc @ self._ze)

    def _step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Φ, Γ₀, Γ₁) of z⁺ = Φ z + Γ₀ x₀ + Γ₁ x₁ with the input x linear over ``dt``."""
        key = round(dt, 12)
        if key not in self._steps:
            F = np.zeros((6, 6))
            F[:4, :4], F[:4, 4], F[4, 5] = self.A, self.B, 1.0
            E = sla.expm(F * dt)
            ramp = E[:4, 5] / dt  # the response to (x₁ − x₀)
            if len(self._steps) >= 64:  # uneven sample times: keep the cache small
                self._steps.pop(next(iter(self._steps)))
            self._steps[key] = (E[:4, :4], E[:4, 4] - ramp, ramp)
        return self._steps[key]

    def _advance(self, dt: float, h: float, e: float) -> None:
        Phi, G0, G1 = self._step(dt)
        self._zh = Phi @ self._zh + G0 * self._h + G1 * h
        self._ze = Phi @ self._ze + G0 * self._e + G1 * e
        self._h, self._e = h, e

    def update(self, dt: float, height: float, error: float) -> float:
        """The estimate at a sample ``dt`` s after the last (m).

        ``height`` is the mount's true height there (m), ``error`` the
        accelerometer's (m/s²).  The first sample follows the rest before
        it without a gap: the truck starts moving then.
        """
        if not self._started or dt <= 0:
            self._h, self._e = float(height), float(error)
            self._started = True
        else:
            self._advance(float(dt), float(height), float(error))
        return self.height


class RangeDrift:
    """A slow range drift: a first-order Gauss–Markov process, stationary.

    d(t + Δ) = φ d(t) + σ √(1 − φ²) ξ with φ = exp(−Δ/τ): RMS σ whatever the
    sample times, correlated over τ.

    Parameters
    ----------
    rms : float
        Its standard deviation σ (m), >= 0.
    time_constant : float
        Its correlation time τ (s), > 0.
    rng : numpy Generator
        Its own stream.
    """

    def __init__(self, rms: float, time_constant: float, rng: np.random.Generator) -> None:
        self.rms = check_positive("rms", rms, "m", allow_zero=True)
        self.time_constant = check_positive("time_constant", time_constant, "s")
        self._rng = rng
        self.value = self.rms * float(rng.standard_normal())

    def update(self, dt: float) -> float:
        """The drift ``dt`` s after the last value (m)."""
        if dt > 0:
            phi = math.exp(-dt / self.time_constant)
            shock = float(self._rng.standard_normal())
            self.value = phi * self.value + self.rms * math.sqrt(1 - phi * phi) * shock
        return self.value
