"""Roads given by samples: trigonometric interpolation, and the paper's road."""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension.roads.base import Road
from suspension.validation import check_positive


class FourierRoad(Road):
    """Trigonometric interpolation of equally spaced samples, optionally damped.

    z(x) = unit · F(2π x / (N Δ)) · exp(−x / decay_length), with
    F(θ) = α0/2 + Σ_k (α_k cos kθ + β_k sin kθ) the trigonometric polynomial
    through the N samples y_i at x_i = i Δ (so the undamped profile repeats
    every N Δ metres).

    Parameters
    ----------
    samples : sequence of float
        Sample heights y_0..y_{N-1} (in ``unit``); at least two.
    spacing : float
        Distance Δ between samples (m).
    speed : float
        Forward speed (m/s).
    unit : float
        Metres per sample unit (0.01 for samples in centimetres).
    decay_length : float or None
        Length (m) of the exponential envelope; None for no envelope.
    """

    def __init__(
        self,
        samples: Sequence[float],
        spacing: float,
        speed: float = 20.0,
        *,
        unit: float = 1.0,
        decay_length: float | None = None,
    ) -> None:
        super().__init__(speed)
        y = np.asarray(samples, dtype=float)
        if y.ndim != 1:  # a table of samples is no profile: raveling it made one silently
            raise ValueError(f"samples must be one sequence of heights, got shape {y.shape}")
        if y.size < 2 or not np.all(np.isfinite(y)):
            raise ValueError(f"samples must hold at least 2 finite values, got {y.size}")
        self.samples = y
        self.spacing = check_positive("spacing", spacing, "m")
        self.unit = check_positive("unit", unit, "m")
        self.decay_length = (
            None if decay_length is None else check_positive("decay_length", decay_length, "m")
        )
        self.alpha, self.beta = self.interpolation_coefficients(y)

    @staticmethod
    def interpolation_coefficients(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """α_0..α_K and β_0..β_K (β_0 = 0) of the interpolating trigonometric polynomial.

        From the discrete Fourier transform; for even N the Nyquist term is
        halved so that F(θ_i) = y_i holds exactly.
        """
        n = len(samples)
        c = np.fft.rfft(samples)
        alpha = 2.0 * c.real / n
        beta = -2.0 * c.imag / n
        if n % 2 == 0:
            alpha[-1] /= 2.0
            beta[-1] = 0.0
        return alpha, beta

    def breakpoints(self) -> tuple[float, ...]:
        # the road starts at x = 0 with the series' slope, so u̇ jumps there; and with
        # its first sample's height, so u steps there unless that sample is 0
        return (0.0,)

    def feature_length(self) -> float:
        return self.period / (2 * max(len(self.alpha) - 1, 1))

    @property
    def period(self) -> float:
        """Length after which the undamped profile repeats (m)."""
        return self.samples.size * self.spacing

    def profile(self, x):
        theta = 2 * math.pi * x / self.period
        F = self.alpha[0] / 2
        for k in range(1, len(self.alpha)):
            F = F + self.alpha[k] * ca.cos(k * theta) + self.beta[k] * ca.sin(k * theta)
        z = self.unit * F
        if self.decay_length is not None:
            z = z * ca.exp(-x / self.decay_length)
        return z


class PaperRoad(FourierRoad):
    """The sample road of Simeon et al. (1994): Fourier series of driveway data.

    The coefficients and the 21 samples they interpolate are the paper's;
    the time scale, unit and envelope are reconstructed (the scan lost the
    formula), each a named parameter with the documented default:
    u(t) = unit · F(π γ t) · e^(−γ t) at the reference speed, i.e. samples
    ``sample_interval`` = 2/(21 γ) = 0.5 s apart, in centimetres, with the
    envelope rate γ = 4/21 1/s.  At another speed the same profile (in
    metres of road) is driven faster or slower.

    Parameters
    ----------
    speed : float
        Forward speed (m/s); the paper drives at 30 m/s.
    sample_interval : float
        Time between samples at the reference speed (s).
    unit : float
        Metres per sample unit.
    envelope_rate : float or None
        Rate γ of the exponential envelope at the reference speed (1/s);
        None drops the envelope.
    reference_speed : float
        Speed at which the time scale above holds (m/s).
    """

    #: The 21 driveway samples the paper's coefficients interpolate.
    SAMPLES = (
        0,
        0.125,
        -0.2,
        -1.01,
        -0.42,
        0.4,
        -0.3,
        0.6,
        0.9,
        0.35,
        -1.4,
        -1.1,
        1.01,
        -0.4,
        -0.6,
        0.6,
        -1.45,
        0.1,
        1.22,
        0.08,
        0.6,
    )
    #: The published coefficients α0..α10, β1..β10 and γ.
    ALPHA = (
        -8.5238095238095e-2,
        1.2787390025886e-1,
        7.0383441249932e-4,
        3.1048302053411e-1,
        -3.3706894757361e-1,
        2.1524978898283e-1,
        -2.0360351352725e-1,
        3.0976190476190e-1,
        -2.5602498162985e-1,
        -6.4260459387813e-2,
        -6.0495499212637e-2,
    )
    BETA = (
        0.0,
        3.2851543326605e-3,
        -3.9247021690475e-1,
        -2.1366627460535e-1,
        1.2023541777852e-1,
        6.2092591111477e-2,
        4.2512072003927e-1,
        -2.4454907830674e-1,
        -4.0881660420336e-1,
        9.2395636436012e-2,
        7.4654599226469e-2,
    )
    GAMMA = 1.9047619047619e-1

    def __init__(
        self,
        speed: float = 30.0,
        *,
        sample_interval: float = 0.5,
        unit: float = 0.01,
        envelope_rate: float | None = GAMMA,
        reference_speed: float = 30.0,
    ) -> None:
        reference_speed = check_positive("reference_speed", reference_speed, "m/s")
        sample_interval = check_positive("sample_interval", sample_interval, "s")
        decay = None
        if envelope_rate is not None:
            decay = reference_speed / check_positive("envelope_rate", envelope_rate, "1/s")
        super().__init__(
            self.SAMPLES, sample_interval * reference_speed, speed, unit=unit, decay_length=decay
        )
        # evaluate with the published coefficients; the interpolation ones agree
        self.alpha = np.array(self.ALPHA)
        self.beta = np.array(self.BETA)
        self.sample_interval = sample_interval
        self.envelope_rate = envelope_rate
        self.reference_speed = reference_speed

    def describe(self) -> str:
        return (
            f"paper road (Simeon et al. 1994) at {self.speed:g} m/s: the paper's Fourier "
            f"data with a reconstructed time scale ({self.sample_interval:g} s per sample at "
            f"{self.reference_speed:g} m/s), unit ({self.unit:g} m) and envelope "
            f"(rate {self.envelope_rate if self.envelope_rate is not None else 0:.4g} 1/s)"
        )
