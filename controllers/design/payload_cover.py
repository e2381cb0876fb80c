"""The payload range as an unstructured uncertainty: error bound and fitted weight.

For plants P_i (one per payload, the same generalised plant on each truck)
the loop block G_i (scaled forces u → scaled sensors y) differs from the
nominal one's by E_i(jω); :func:`payload_cover` bounds
l(ω) = max_i σ̄(E_i(jω)) by a scalar weight w(s), so that every G_i is
G_0 + w Δ with ‖Δ‖∞ ≤ 1 (an additive cover, Skogestad & Postlethwaite,
*Multivariable Feedback Control*, 2nd ed., §7.4, §8.2).

* **Grid** (:func:`fit_grid`) — ω = 0, a log grid from 1 mHz to 10 kHz
  (rad/s: 2π times that; in the w-plane for a sampled design), five points
  across every pole of every plant damped below ζ = 0.1 (the engine mount,
  ζ ≈ 0.007, would fall between log-grid points), and ω = ∞ (the D matrices).
* **Weight** (:func:`fit_weight`) — w(s) = k ∏ (s/z_j + 1)/(s/p_j + 1) with
  z_j, p_j > 0: stable, minimum-phase and biproper by construction (so Δ =
  E/w is a stable, proper perturbation).  SciPy ``SLSQP`` on (log k, log z,
  log p) minimises the mean log-gap log|w| − log l over the grid subject to
  |w| ≥ (1 + margin)·l at every grid point, from the constant max l (feasible);
  the gain is then lifted to meet the constraint exactly, and again if a grid
  four times denser finds the weight short anywhere.
* **Nominal** — by default the payload whose bound has the least peak (the
  Chebyshev centre of the plants): the smallest cover.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from suspension.lazy_modules import control
from suspension.validation import is_number

#: Orders of the weight w(s) accepted.
WEIGHT_ORDERS = (0, 1, 2, 3)
#: |w| ≥ (1 + COVER_MARGIN)·l on the fit grid.
COVER_MARGIN = 0.02
#: Damping ratio below which a pole's neighbourhood is sampled explicitly.
LIGHT_DAMPING = 0.1
#: Points of the log part of the fit grid (the certification grid has four times as many).
GRID_POINTS = 400


def fit_grid(plants: Sequence[control.StateSpace], points: int = GRID_POINTS) -> np.ndarray:
    """Frequencies (rad/s) of the cover: 0, a log grid, every light pole's neighbourhood, ∞."""
    grid = [np.geomspace(2 * np.pi * 1e-3, 2 * np.pi * 1e4, points)]
    for P in plants:
        poles = P.poles()
        wn = np.abs(poles)
        zeta = -poles.real / np.maximum(wn, 1e-300)
        for w0, z in zip(wn[zeta < LIGHT_DAMPING], zeta[zeta < LIGHT_DAMPING]):
            grid.append(w0 * (1 + max(z, 1e-4) * np.arange(-2, 3)))
    finite = np.unique(np.concatenate(grid))
    return np.r_[0.0, finite[finite > 0], np.inf]


def loop_response(P: control.StateSpace, nmeas: int, ncon: int, omega) -> np.ndarray:
    """G(jω) of P's u → y block, shape (nω, nmeas, ncon); ω = ∞ gives its D."""
    omega = np.asarray(omega, dtype=float)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    B, C, D = B[:, -ncon:], C[-nmeas:], D[-nmeas:, -ncon:]
    out = np.empty((omega.size, nmeas, ncon), dtype=complex)
    finite = ~np.isinf(omega)
    out[~finite] = D
    # every frequency in one batched LAPACK call (a Python loop cost ~1 s a design)
    pencil = 1j * omega[finite, None, None] * np.eye(A.shape[0]) - A
    out[finite] = C @ np.linalg.solve(pencil, B) + D
    return out


def model_error(responses: Sequence[np.ndarray], nominal: int) -> np.ndarray:
    """l(ω) = max_i σ̄(G_i(jω) − G_nominal(jω)) over the payloads' loop responses."""
    G0 = responses[nominal]
    return np.max([np.linalg.norm(G - G0, ord=2, axis=(1, 2)) for G in responses], axis=0)


def _log_magnitude(theta: np.ndarray, omega: np.ndarray, order: int) -> np.ndarray:
    """log|w(jω)| of w = k ∏ (s/z + 1)/(s/p + 1), θ = (log k, log z…, log p…)."""
    z, p = np.exp(theta[1 : 1 + order]), np.exp(theta[1 + order :])
    out = np.full(omega.shape, theta[0])
    finite = np.isfinite(omega)
    w = omega[finite][:, None]
    out[finite] += 0.5 * (np.log1p((w / z) ** 2) - np.log1p((w / p) ** 2)).sum(axis=1)
    out[~finite] += np.sum(np.log(p) - np.log(z))
    return out


def weight_tf(theta: np.ndarray, order: int) -> control.TransferFunction:
    """w(s) of parameters θ (see :func:`fit_weight`)."""
    z, p = np.exp(theta[1 : 1 + order]), np.exp(theta[1 + order :])
    num, den = np.array([np.exp(theta[0])]), np.array([1.0])
    for zj, pj in zip(z, p):
        num, den = np.polymul(num, [1 / zj, 1]), np.polymul(den, [1 / pj, 1])
    return control.tf(num, den)


def fit_weight(
    omega: np.ndarray, bound: np.ndarray, order: int = 2, margin: float = COVER_MARGIN
) -> tuple[control.TransferFunction, np.ndarray]:
    """A stable, minimum-phase, biproper w(s) of ``order`` with |w(jω)| ≥ (1 + margin) l(ω).

    Returns (w, θ); ``omega`` may hold 0 and ∞.  The start is the constant
    weight max l (feasible), the corners spread over the grid.
    """
    if order not in WEIGHT_ORDERS:
        raise ValueError(f"order must be one of {WEIGHT_ORDERS}, got {order!r}")
    if not (is_number(margin) and 0 <= margin <= 1):
        raise ValueError(f"margin must be a number in [0, 1], got {margin!r}")
    bound = np.asarray(bound, dtype=float)
    if bound.shape != np.shape(omega) or not (np.all(np.isfinite(bound)) and bound.max() > 0):
        raise ValueError("bound must be finite, >= 0, not all 0, one value per frequency of omega")
    # a zero error (the nominal plant's own D at ω = ∞, say) would be log 0: floor it
    bound = np.maximum(bound, 1e-9 * bound.max())
    omega, target = np.asarray(omega, dtype=float), np.log(bound * (1 + margin))
    corners = np.log(np.geomspace(1.0, 1e3, order)) if order else np.empty(0)
    theta0 = np.r_[target.max() + 1e-3, corners, corners]
    if order:
        res = minimize(
            lambda th: np.mean(_log_magnitude(th, omega, order) - target),
            theta0,
            method="SLSQP",
            constraints=[
                {"type": "ineq", "fun": lambda th: _log_magnitude(th, omega, order) - target}
            ],
            bounds=[(None, None)] + [(np.log(1e-4), np.log(1e7))] * (2 * order),
            options={"maxiter": 300},
        )
        theta = res.x
    else:
        theta = theta0
    # the optimiser's constraint is met to its tolerance: lift the gain to make it exact
    theta = theta.copy()
    theta[0] += max(0.0, float(np.max(target - _log_magnitude(theta, omega, order))))
    return weight_tf(theta, order), theta


@dataclass(frozen=True)
class PayloadCover:
    """The additive uncertainty that covers the payload range.

    Attributes
    ----------
    payloads : tuple of float
        The payloads of the plants covered (kg).
    nominal : float
        The payload of the nominal plant (kg).
    omega : numpy.ndarray
        The fit grid (rad/s, with 0 and ∞).
    bound : numpy.ndarray
        l(ω) on it.
    weight : control.TransferFunction
        w(s), |w(jω)| ≥ l(ω) on ``omega`` and on a grid four times denser.
    theta : numpy.ndarray
        (log k, log z…, log p…) of w.
    """

    payloads: tuple[float, ...]
    nominal: float
    omega: np.ndarray
    bound: np.ndarray
    weight: control.TransferFunction
    theta: np.ndarray


def payload_cover(
    plants: Sequence[control.StateSpace],
    payloads: Sequence[float],
    nmeas: int,
    ncon: int,
    order: int = 2,
    nominal: float | None = None,
) -> PayloadCover:
    """The cover of ``plants`` (one per payload): nominal, error bound and fitted weight.

    ``nominal`` (kg, one of ``payloads``) defaults to the Chebyshev centre:
    the payload whose error bound has the least peak.
    """
    if len(plants) != len(payloads) or len(plants) < 2:
        raise ValueError("plants and payloads must be two or more, one payload per plant")
    if nominal is not None and nominal not in payloads:
        raise ValueError(
            f"nominal must be None or one of the payloads {payloads} kg, got {nominal!r}"
        )
    payloads = list(payloads)
    omega = fit_grid(plants)
    responses = [loop_response(P, nmeas, ncon, omega) for P in plants]
    if nominal is None:
        peaks = [model_error(responses, i).max() for i in range(len(plants))]
        i0 = int(np.argmin(peaks))
    else:
        i0 = payloads.index(nominal)
    bound = model_error(responses, i0)
    weight, theta = fit_weight(omega, bound, order)
    # certify on a grid four times denser (light poles included), lifting the gain if short
    dense = fit_grid(plants, 4 * GRID_POINTS)
    dense_bound = model_error([loop_response(P, nmeas, ncon, dense) for P in plants], i0)
    short = np.max(np.log(dense_bound * (1 + COVER_MARGIN)) - _log_magnitude(theta, dense, order))
    if short > 0:
        theta = theta.copy()
        theta[0] += short
        weight = weight_tf(theta, order)
    return PayloadCover(tuple(payloads), float(payloads[i0]), omega, bound, weight, theta)
