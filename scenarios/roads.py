"""Road profiles and the wheel inputs they produce.

A road is a height profile z(x) over the distance x travelled (z = 0 before
the start, x < 0).  Driven at constant ``speed`` v, the front wheel sees
u_front(t) = z(v t) and the rear wheel the same road one wheelbase later,
u_rear(t) = z(v (t − τ)) with τ = wheelbase / v.  Each profile is written
once as a CasADi expression; the plant's integrator uses it symbolically and
plots and tables evaluate the same expression numerically, and u̇ = v z'(x)
comes from its exact derivative.
"""

from __future__ import annotations

import math
from typing import Sequence

import casadi as ca
import numpy as np

DEFAULT_WHEELBASE = 4.5  # a13 + a23 of the paper's truck (m)


def _check_positive(name: str, value: float, unit: str, *, allow_zero: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating)) and math.isfinite(value) \
        and (value >= 0 if allow_zero else value > 0)
    if not ok:
        relation = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {relation} {unit}, got {value!r}")
    return float(value)


class Road:
    """Base class of all roads: turns a profile z(x) into wheel inputs.

    Parameters
    ----------
    speed : float
        Forward speed v > 0 (m/s).
    wheelbase : float
        Distance between the axles (m); the rear wheel lags by wheelbase / v.
    """

    def __init__(self, speed: float, wheelbase: float = DEFAULT_WHEELBASE) -> None:
        self.speed = _check_positive("speed", speed, "m/s")
        self.wheelbase = _check_positive("wheelbase", wheelbase, "m")
        self._fn: ca.Function | None = None
        self._maps: dict[int, ca.Function] = {}

    # -- to be provided -----------------------------------------------------
    def profile(self, x: ca.SX) -> ca.SX:
        """Height z (m) at distance x ≥ 0 (m), as a CasADi expression."""
        raise NotImplementedError

    def breakpoints(self) -> tuple[float, ...]:
        """Distances (m) where the slope of the profile jumps.

        There u̇ and with it the damper forces and accelerations jump, and the
        simulator restarts its integrator, as a BDF code must at a
        discontinuity.  The roads here are C¹ except where noted.
        """
        return ()

    def feature_length(self) -> float:
        """Shortest length (m) over which the profile changes appreciably.

        The simulator keeps its steps below a quarter of the time a wheel
        takes to cross it, so that no bump is stepped over.
        """
        return math.inf

    # -- shared -------------------------------------------------------------
    @property
    def delay(self) -> float:
        """Time lag τ of the rear wheel behind the front wheel (s)."""
        return self.wheelbase / self.speed

    @property
    def _height_function(self) -> ca.Function:
        if self._fn is None:
            x = ca.SX.sym("x")
            z = ca.if_else(x >= 0, self.profile(x), 0)
            self._fn = ca.Function("road_height", [x], [z, ca.jacobian(z, x)],
                                   ["x"], ["z", "dzdx"])
        return self._fn

    def height(self, x: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Height z (m) and slope dz/dx at distances ``x`` (m)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if x.size not in self._maps:
            self._maps[x.size] = self._height_function.map(x.size)
        z, dz = self._maps[x.size](x.reshape(1, -1))
        return np.array(z).ravel(), np.array(dz).ravel()

    def wheel_inputs(self, t):
        """Road inputs ``(u_rear, u_front, u_rear_dot, u_front_dot)`` at time ``t``.

        With a CasADi symbol ``t`` this returns the 4×1 expression the plant's
        integrator uses; with numbers it returns an array of shape (N, 4).
        """
        v = self.speed
        if isinstance(t, (ca.SX, ca.MX)):
            z_r, dz_r = self._height_function(v * (t - self.delay))
            z_f, dz_f = self._height_function(v * t)
            return ca.vertcat(z_r, z_f, v * dz_r, v * dz_f)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        z_r, dz_r = self.height(v * (t - self.delay))
        z_f, dz_f = self.height(v * t)
        return np.column_stack([z_r, z_f, v * dz_r, v * dz_f])

    def describe(self) -> str:
        """One line saying what this road is."""
        return f"{type(self).__name__} at {self.speed:g} m/s"

    def __repr__(self) -> str:
        return self.describe()


class FlatRoad(Road):
    """A perfectly flat road: the truck stays at rest."""

    def __init__(self, speed: float = 20.0, wheelbase: float = DEFAULT_WHEELBASE) -> None:
        super().__init__(speed, wheelbase)

    def profile(self, x):
        return 0 * x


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
    wheelbase : float
        Axle distance (m).
    """

    def __init__(self, samples: Sequence[float], spacing: float, speed: float = 20.0, *,
                 unit: float = 1.0, decay_length: float | None = None,
                 wheelbase: float = DEFAULT_WHEELBASE) -> None:
        super().__init__(speed, wheelbase)
        y = np.asarray(samples, dtype=float).ravel()
        if y.size < 2 or not np.all(np.isfinite(y)):
            raise ValueError(f"samples must hold at least 2 finite values, got {y.size}")
        self.samples = y
        self.spacing = _check_positive("spacing", spacing, "m")
        self.unit = _check_positive("unit", unit, "m")
        self.decay_length = None if decay_length is None else \
            _check_positive("decay_length", decay_length, "m")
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
        # the road starts at x = 0 with the series' slope: u̇ jumps there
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
    SAMPLES = (0, 0.125, -0.2, -1.01, -0.42, 0.4, -0.3, 0.6, 0.9, 0.35, -1.4, -1.1, 1.01,
               -0.4, -0.6, 0.6, -1.45, 0.1, 1.22, 0.08, 0.6)
    #: The published coefficients α0..α10, β1..β10 and γ.
    ALPHA = (-8.5238095238095e-2, 1.2787390025886e-1, 7.0383441249932e-4, 3.1048302053411e-1,
             -3.3706894757361e-1, 2.1524978898283e-1, -2.0360351352725e-1, 3.0976190476190e-1,
             -2.5602498162985e-1, -6.4260459387813e-2, -6.0495499212637e-2)
    BETA = (0.0, 3.2851543326605e-3, -3.9247021690475e-1, -2.1366627460535e-1,
            1.2023541777852e-1, 6.2092591111477e-2, 4.2512072003927e-1, -2.4454907830674e-1,
            -4.0881660420336e-1, 9.2395636436012e-2, 7.4654599226469e-2)
    GAMMA = 1.9047619047619e-1

    def __init__(self, speed: float = 30.0, *, sample_interval: float = 0.5,
                 unit: float = 0.01, envelope_rate: float | None = GAMMA,
                 reference_speed: float = 30.0,
                 wheelbase: float = DEFAULT_WHEELBASE) -> None:
        reference_speed = _check_positive("reference_speed", reference_speed, "m/s")
        sample_interval = _check_positive("sample_interval", sample_interval, "s")
        decay = None
        if envelope_rate is not None:
            decay = reference_speed / _check_positive("envelope_rate", envelope_rate, "1/s")
        super().__init__(self.SAMPLES, sample_interval * reference_speed, speed,
                         unit=unit, decay_length=decay, wheelbase=wheelbase)
        # evaluate with the published coefficients; the interpolation ones agree
        self.alpha = np.array(self.ALPHA)
        self.beta = np.array(self.BETA)
        self.sample_interval = sample_interval
        self.envelope_rate = envelope_rate
        self.reference_speed = reference_speed

    def describe(self) -> str:
        return (f"paper road (Simeon et al. 1994) at {self.speed:g} m/s: the paper's Fourier "
                f"data with a reconstructed time scale ({self.sample_interval:g} s per sample at "
                f"{self.reference_speed:g} m/s), unit ({self.unit:g} m) and envelope "
                f"(rate {self.envelope_rate if self.envelope_rate is not None else 0:.4g} 1/s)")


#: ISO 8608 road classes: geometric-mean displacement PSD Gd(n0) in m³ at n0 = 0.1 cycles/m.
ISO8608_CLASSES: dict[str, float] = {
    c: 16e-6 * 4.0 ** i for i, c in enumerate("ABCDEFGH")
}


class ISO8608Road(Road):
    """Random road of an ISO 8608 class, as a sum of sinusoids with random phases.

    Displacement PSD Gd(n) = Gd(n0) (n/n0)^(−w), n0 = 0.1 cycles/m, w = 2,
    sampled on ``n_waves`` log-spaced bands of spatial frequency; the profile
    is faded in and out with half-cosine ramps over ``taper`` metres and is
    flat beyond ``length``.

    Parameters
    ----------
    road_class : str
        ISO class "A" (very good) to "H" (very poor).
    speed : float
        Forward speed (m/s).
    length : float
        Length of the rough section (m).
    seed : int
        Seed of the random phases; the same seed gives the same road.
    n_waves : int
        Number of sinusoids.
    band : (float, float)
        Spatial frequency band (cycles/m).
    taper : float
        Fade-in and fade-out length (m).
    wheelbase : float
        Axle distance (m).
    """

    N0 = 0.1
    WAVINESS = 2.0

    def __init__(self, road_class: str = "C", speed: float = 20.0, *, length: float = 500.0,
                 seed: int = 0, n_waves: int = 200, band: tuple[float, float] = (0.011, 2.83),
                 taper: float = 5.0, wheelbase: float = DEFAULT_WHEELBASE) -> None:
        super().__init__(speed, wheelbase)
        key = str(road_class).strip().upper()
        if key not in ISO8608_CLASSES:
            raise ValueError(f"road_class must be one of {''.join(ISO8608_CLASSES)} (ISO 8608), "
                             f"got {road_class!r}")
        self.road_class = key
        self.length = _check_positive("length", length, "m")
        self.taper = _check_positive("taper", taper, "m")
        if 2 * self.taper > self.length:
            raise ValueError(f"taper must be at most length/2 = {self.length / 2:g} m, "
                             f"got {taper!r}")
        if not (isinstance(n_waves, (int, np.integer)) and n_waves >= 1):
            raise ValueError(f"n_waves must be an integer >= 1, got {n_waves!r}")
        lo, hi = (float(b) for b in band)
        if not (0 < lo < hi and math.isfinite(hi)):
            raise ValueError(f"band must be (low, high) with 0 < low < high cycles/m, got {band!r}")
        self.seed = int(seed)
        edges = np.geomspace(lo, hi, int(n_waves) + 1)
        self.frequencies = np.sqrt(edges[:-1] * edges[1:])
        self.amplitudes = np.sqrt(2.0 * self.psd(self.frequencies) * np.diff(edges))
        self.phases = np.random.default_rng(self.seed).uniform(0.0, 2 * np.pi, int(n_waves))

    def feature_length(self) -> float:
        return min(self.taper, 1.0 / self.frequencies[-1])

    @property
    def gd0(self) -> float:
        """Gd(n0) of the class (m³)."""
        return ISO8608_CLASSES[self.road_class]

    def psd(self, n: np.ndarray) -> np.ndarray:
        """One-sided displacement PSD Gd(n) (m³) at spatial frequencies n (cycles/m)."""
        return self.gd0 * (np.asarray(n, dtype=float) / self.N0) ** (-self.WAVINESS)

    def profile(self, x):
        z = 0
        for a, n, phi in zip(self.amplitudes, self.frequencies, self.phases):
            z = z + a * ca.sin(2 * math.pi * n * x + phi)
        L, T = self.length, self.taper
        fade = ca.if_else(x < T, 0.5 * (1 - ca.cos(math.pi * x / T)),
                          ca.if_else(x > L - T, 0.5 * (1 - ca.cos(math.pi * (L - x) / T)), 1))
        return ca.if_else(x <= L, fade * z, 0)

    def describe(self) -> str:
        return (f"ISO 8608 class {self.road_class} road at {self.speed:g} m/s "
                f"({self.length:g} m, seed {self.seed})")


class CosineBump(Road):
    """A single smooth bump z = h/2 (1 − cos(2π (x − x0)/L)) on x0 ≤ x ≤ x0 + L.

    Parameters
    ----------
    height : float
        Bump height h (m); a negative height gives a dip.
    length : float
        Bump length L along the road (m).
    start : float
        Distance x0 at which the bump begins (m).
    speed : float
        Forward speed (m/s).
    """

    def __init__(self, height: float = 0.05, length: float = 2.0, start: float = 10.0,
                 speed: float = 20.0, *, wheelbase: float = DEFAULT_WHEELBASE) -> None:
        super().__init__(speed, wheelbase)
        if not (isinstance(height, (int, float)) and math.isfinite(height) and height != 0):
            raise ValueError(f"height must be a finite, non-zero number of metres, got {height!r}")
        self.bump_height = float(height)
        self.length = _check_positive("length", length, "m")
        self.start = _check_positive("start", start, "m", allow_zero=True)

    def feature_length(self) -> float:
        return self.length

    def profile(self, x):
        s = (x - self.start) / self.length
        inside = ca.logic_and(s >= 0, s <= 1)
        return ca.if_else(inside, 0.5 * self.bump_height * (1 - ca.cos(2 * math.pi * s)), 0)

    def describe(self) -> str:
        return (f"cosine bump {self.bump_height * 1000:g} mm high, {self.length:g} m long, "
                f"at {self.start:g} m, driven at {self.speed:g} m/s")


class Pothole(Road):
    """A pothole: a flat-bottomed dip with half-cosine edges.

    Parameters
    ----------
    depth : float
        Depth (m), > 0.
    length : float
        Total length along the road, edges included (m).
    edge : float
        Length of each sloping edge (m), at most length/2.
    start : float
        Distance at which the pothole begins (m).
    speed : float
        Forward speed (m/s).
    """

    def __init__(self, depth: float = 0.04, length: float = 0.8, edge: float = 0.15,
                 start: float = 10.0, speed: float = 20.0, *,
                 wheelbase: float = DEFAULT_WHEELBASE) -> None:
        super().__init__(speed, wheelbase)
        self.depth = _check_positive("depth", depth, "m")
        self.length = _check_positive("length", length, "m")
        self.edge = _check_positive("edge", edge, "m")
        if 2 * self.edge > self.length:
            raise ValueError(f"edge must be at most length/2 = {self.length / 2:g} m, "
                             f"got {edge!r}")
        self.start = _check_positive("start", start, "m", allow_zero=True)

    def feature_length(self) -> float:
        return self.edge

    def profile(self, x):
        s = x - self.start
        L, e = self.length, self.edge
        ramp_in = 0.5 * (1 - ca.cos(math.pi * s / e))
        ramp_out = 0.5 * (1 - ca.cos(math.pi * (L - s) / e))
        shape = ca.if_else(s < e, ramp_in, ca.if_else(s > L - e, ramp_out, 1))
        return ca.if_else(ca.logic_and(s >= 0, s <= L), -self.depth * shape, 0)

    def describe(self) -> str:
        return (f"pothole {self.depth * 1000:g} mm deep, {self.length:g} m long, "
                f"at {self.start:g} m, driven at {self.speed:g} m/s")


def make_road(spec: str, speed: float | None = None, **options) -> Road:
    """A road from a short name, as the command line takes it.

    ``paper``, ``iso:<class>`` (e.g. ``iso:C``), ``bump``, ``pothole`` or
    ``flat``; ``speed`` defaults to 30 m/s for the paper road and 20 m/s
    otherwise; ``options`` go to the road's constructor.
    """
    name, _, arg = str(spec).strip().partition(":")
    name = name.lower()
    kwargs = dict(options)
    if speed is not None:
        kwargs["speed"] = speed
    if name == "paper" and not arg:
        return PaperRoad(**kwargs)
    if name == "iso" and arg:
        return ISO8608Road(arg, **kwargs)
    if name == "bump" and not arg:
        return CosineBump(**kwargs)
    if name == "pothole" and not arg:
        return Pothole(**kwargs)
    if name == "flat" and not arg:
        return FlatRoad(**kwargs)
    raise ValueError(f"unknown road {spec!r}; use 'paper', 'iso:A'..'iso:H', 'bump', "
                     "'pothole' or 'flat'")
