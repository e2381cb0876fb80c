"""Random roads of the ISO 8608 classes, and the constants of the standard."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from suspension.lru import LeastRecentlyUsed
from suspension.roads.base import Road
from suspension.validation import check_positive, check_seed, is_integer

#: Reference spatial frequency n0 of ISO 8608 (cycles/m).
ISO8608_N0 = 0.1
#: Waviness w of the standard's displacement PSD Gd(n) = Gd(n0) (n/n0)^(−w).
ISO8608_WAVINESS = 2.0
#: ISO 8608 road classes: geometric-mean displacement PSD Gd(n0) in m³ at n0.
ISO8608_CLASSES: dict[str, float] = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}


#: Most sinusoids of one random road (the profile is one expression of all of them).
MAX_WAVES = 5000


def iso8608_gd0(road_class: str) -> float:
    """Gd(n0) (m³) of an ISO 8608 class "A".."H" (case and blanks ignored)."""
    key = str(road_class).strip().upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(
            f"road_class must be one of {''.join(ISO8608_CLASSES)} (ISO 8608), got {road_class!r}"
        )
    return ISO8608_CLASSES[key]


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
    """

    N0 = ISO8608_N0
    WAVINESS = ISO8608_WAVINESS

    def __init__(
        self,
        road_class: str = "C",
        speed: float = 20.0,
        *,
        length: float = 500.0,
        seed: int = 0,
        n_waves: int = 200,
        band: tuple[float, float] = (0.011, 2.83),
        taper: float = 5.0,
    ) -> None:
        super().__init__(speed)
        iso8608_gd0(road_class)  # refuses an unknown class
        self.road_class = str(road_class).strip().upper()
        self.length = check_positive("length", length, "m")
        self.taper = check_positive("taper", taper, "m")
        if 2 * self.taper > self.length:
            raise ValueError(
                f"taper must be at most length/2 = {self.length / 2:g} m, got {taper!r}"
            )
        if not (is_integer(n_waves) and 1 <= n_waves <= MAX_WAVES):
            raise ValueError(
                f"n_waves must be an integer from 1 to {MAX_WAVES} (each wave is a "
                f"sine the integrator evaluates at every step), got {n_waves!r}"
            )
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):  # not two numbers: said as the band's rule below
            lo = hi = math.nan
        if not (0 < lo < hi and math.isfinite(hi)):
            raise ValueError(f"band must be (low, high) with 0 < low < high cycles/m, got {band!r}")
        check_seed(seed)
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
        fade = ca.if_else(
            x < T,
            0.5 * (1 - ca.cos(math.pi * x / T)),
            ca.if_else(x > L - T, 0.5 * (1 - ca.cos(math.pi * (L - x) / T)), 1),
        )
        return ca.if_else(x <= L, fade * z, 0)

    def height(self, x: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Height z (m) and slope dz/dx at distances ``x`` (m).

        On evenly spaced points — the time grids of simulations — evaluated
        with NumPy without 2 × ``n_waves`` sines per point: every wave is a
        rotation, and the sum over the waves a complex matrix product (the
        same profile as :meth:`profile`; a test holds the two to 1e-12).
        Other points go through the CasADi expression.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if not _evenly_spaced(x):
            return super().height(x)
        # the runs of a study that share this road (every controller, payload and
        # setting at a seed) read it on the same grids: each is summed once
        memo = self.__dict__.setdefault("_grids", LeastRecentlyUsed(_GRIDS_KEPT))
        key = (x[0], x[-1], x.size)
        kept = memo.get(key)
        if kept is None or not np.array_equal(kept[0], x):
            kept = memo.put(key, (x.copy(), *self._evenly_spaced_height(x)))
        return kept[1].copy(), kept[2].copy()

    def _evenly_spaced_height(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`height` on evenly spaced points, by rotations (no memo)."""
        z, dz = np.zeros_like(x), np.zeros_like(x)
        L, T = self.length, self.taper
        on = (x >= 0) & (x <= L)
        if not on.any():
            return z, dz
        xs = x[on]
        step = (x[-1] - x[0]) / (x.size - 1)
        waves, slopes = _wave_sums(
            x[0],
            step,
            np.nonzero(on)[0],
            self.amplitudes,
            2 * np.pi * self.frequencies,
            self.phases,
        )
        fade, dfade = np.ones_like(xs), np.zeros_like(xs)
        rise, fall = xs < T, xs > L - T
        fade[rise] = 0.5 * (1 - np.cos(np.pi * xs[rise] / T))
        dfade[rise] = 0.5 * np.pi / T * np.sin(np.pi * xs[rise] / T)
        fade[fall] = 0.5 * (1 - np.cos(np.pi * (L - xs[fall]) / T))
        dfade[fall] = -0.5 * np.pi / T * np.sin(np.pi * (L - xs[fall]) / T)
        z[on] = fade * waves
        dz[on] = dfade * waves + fade * slopes
        return z, dz

    def describe(self) -> str:
        return (
            f"ISO 8608 class {self.road_class} road at {self.speed:g} m/s "
            f"({self.length:g} m, seed {self.seed})"
        )


#: Grids whose heights a road keeps (a run reads two: the rear and the front wheel's).
_GRIDS_KEPT = 8


def _evenly_spaced(x: np.ndarray, at_least: int = 512) -> bool:
    """Whether ``x`` holds many increasing, evenly spaced points."""
    if x.size < at_least:
        return False
    step = x[1] - x[0]
    return step > 0 and bool(np.allclose(np.diff(x), step, rtol=1e-9, atol=0))


def _wave_sums(
    x0: float,
    step: float,
    index: np.ndarray,
    amplitude: np.ndarray,
    wavenumber: np.ndarray,
    phase: np.ndarray,
    block: int = 256,
) -> tuple[np.ndarray, np.ndarray]:
    """Σ a sin(k x + φ) and Σ a k cos(k x + φ) at x = x0 + i·step for i in ``index``.

    The waves at x0 + (b·block + c)·step are the product of a rotation by
    c·step and one by b·block·step: one complex matrix product of
    (block × waves) by (waves × blocks) gives every point.
    """
    first, n = int(index[0]), int(index[-1]) - int(index[0]) + 1
    n_blocks = -(-n // block)
    within = np.exp(1j * np.outer(step * np.arange(block), wavenumber))  # (block, W)
    starts = x0 + step * (first + block * np.arange(n_blocks))
    across = np.exp(1j * (np.outer(wavenumber, starts) + phase[:, None]))  # (W, blocks)
    pick = index - first
    e = (within @ (amplitude[:, None] * across)).ravel(order="F")[pick]
    de = (within @ ((amplitude * wavenumber)[:, None] * across)).ravel(order="F")[pick]
    return e.imag, de.real
