"""Designs over the payload: one gain for every load, or a gain scheduled on it.

python-control and slycot give the single-model LQR (``control.lqr``, the
Riccati equation); nothing in Python designs one gain for several plants.
What is written here is the *cost*, not the optimiser:

* :func:`lq_cost` — the LQ cost of a gain K on one design plant with the
  road velocity as white noise (intensity 1): J = tr(Gᵀ X G), X from
  ``scipy.linalg.solve_continuous_lyapunov`` on the closed loop, with its
  exact gradient ∂J/∂K = 2 (R K − Nᵀ − Bᵀ X) Y (Y the closed loop's
  controllability Gramian, a second Lyapunov solve).  Each model's own LQR
  minimises it (it minimises xᵀ X x for every start), so the cost ratio
  J_i(K) / J_i(K_i*) ≥ 1 says how far K is from model i's optimum;
* :func:`multi_model_lqr` — one K minimising the mean (SciPy ``L-BFGS-B``)
  or the worst (SciPy ``SLSQP`` on the epigraph t ≥ ratio_i) of those ratios
  over a set of payload linearisations, started from the nominal LQR;
* :class:`ScheduledGain` — LQR designs on a payload grid, the gain
  interpolated entry by entry (``numpy.interp``) at the payload the truck
  carries.  The payload is taken as *known*: a levelled air suspension
  measures it in its spring pressures at rest (the static load over the
  piston area); the controllers use the truck's true m7.

:func:`payload_controller` builds them as controllers: the LQG structure
(the Kalman estimator of :class:`~controllers.lqg.LQG`, with its sensors,
latency and actuator lag) with the gain replaced — ``lqg-nominal`` the gain
of the paper's full truck whatever it carries, ``lqg-robust`` the
multi-model gain, ``lqg-scheduled`` the interpolated gain; the estimator is
the payload's own in all three (see :func:`payload_controller`).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import minimize

from controllers.design.ride_cost import RideWeights
from controllers.design.road_model import RoadDisturbance
from controllers.lqg import LQG
from controllers.lqr import LQRDesign, StateFeedback, lqr_design
from suspension import TruckModel, TruckParameters
from suspension.truck.payload import PAPER_PAYLOAD, PAYLOAD_RANGE, levelled_parameters, with_payload

#: The payload grid of the multi-model and scheduled designs (kg): 5 loads, empty to full.
PAYLOAD_GRID = tuple(float(m) for m in np.linspace(*PAYLOAD_RANGE, 5))
OBJECTIVES = ("mean", "worst")
PAYLOAD_CONTROLLERS = ("lqg-nominal", "lqg-robust", "lqg-scheduled")
#: Cost of an unstable closed loop (no gradient): the line searches step back from it.
_UNSTABLE = 1e12


def cost_matrices(design: LQRDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q, R, N) of the ride cost on ``design``'s plant, as :func:`lqr_design` forms them."""
    dp, w = design.plant, design.weights
    W = np.diag(w.output_weights())
    R = dp.Dz.T @ W @ dp.Dz + w.effort * np.eye(dp.B.shape[1]) / w.force_scale**2
    return dp.Cz.T @ W @ dp.Cz, (R + R.T) / 2, dp.Cz.T @ W @ dp.Dz


def noise_input(design: LQRDesign) -> np.ndarray:
    """Where white road velocity enters the plant's states.

    With a road model its disturbances are the road velocities already;
    without one, the road-velocity columns of the four road inputs.
    """
    E = design.plant.E
    return E if design.plant.n_road else E[:, 2:]


def lq_cost(design: LQRDesign, K: np.ndarray) -> tuple[float, np.ndarray]:
    """(J, ∂J/∂K): the LQ cost of gain ``K`` on ``design``'s plant (module docstring)."""
    dp = design.plant
    Q, R, N = cost_matrices(design)
    Acl = dp.A - dp.B @ K
    if np.max(np.linalg.eigvals(Acl).real) >= 0:
        return _UNSTABLE, np.zeros_like(K)
    G = noise_input(design)
    Qk = Q - N @ K - K.T @ N.T + K.T @ R @ K
    X = solve_continuous_lyapunov(Acl.T, -(Qk + Qk.T) / 2)
    Y = solve_continuous_lyapunov(Acl, -G @ G.T)
    gradient = 2 * (R @ K - N.T - dp.B.T @ X) @ Y
    return float(np.trace(G.T @ X @ G)), gradient


@dataclass(frozen=True)
class MultiModelLQR:
    """One gain for a set of plants, and how far it is from each plant's own LQR.

    Attributes
    ----------
    K : numpy.ndarray
        The gain (a = −K x on the design plants' states).
    payloads : tuple of float
        The payload of each plant (kg).
    ratios : numpy.ndarray
        J_i(K) / J_i(K_i*) for each plant (1: its own optimum).
    nominal_ratios : numpy.ndarray
        The same for the nominal design's gain.
    objective : str
        ``"mean"`` or ``"worst"``.
    message : str
        The optimiser's report.
    """

    K: np.ndarray
    payloads: tuple[float, ...]
    ratios: np.ndarray
    nominal_ratios: np.ndarray
    objective: str
    message: str


def multi_model_lqr(
    designs: Sequence[LQRDesign],
    payloads: Sequence[float],
    nominal: int = -1,
    objective: str = "mean",
    max_iter: int = 300,
) -> MultiModelLQR:
    """One gain minimising the mean or worst cost ratio over ``designs`` (see module doc).

    ``designs`` are each plant's own LQR (one state space: the same weights,
    road model and actuator lag); the search starts from ``designs[nominal]``'s gain.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if len(designs) < 2 or len(designs) != len(payloads):
        raise ValueError("designs and payloads must be two or more, one payload per design")
    K0 = designs[nominal].K
    # per-entry scale: the gains span orders of magnitude between states
    scale = np.abs(K0) + 1e-3 * np.max(np.abs(K0))
    best = np.array([lq_cost(d, d.K)[0] for d in designs])

    def ratios(theta):
        K = theta.reshape(K0.shape) * scale
        out = [lq_cost(d, K) for d in designs]
        r = np.array([j for j, _ in out]) / best
        g = np.array([(dj * scale).ravel() for _, dj in out]) / best[:, None]
        return r, g

    theta0 = (K0 / scale).ravel()
    if objective == "mean":
        fun = lambda th: (lambda r, g: (r.mean(), g.mean(axis=0)))(*ratios(th))
        res = minimize(fun, theta0, jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
        theta = res.x
    else:  # min t subject to t >= ratio_i: the smooth form of the worst case
        z0 = np.r_[theta0, ratios(theta0)[0].max()]
        cons = {
            "type": "ineq",
            "fun": lambda z: z[-1] - ratios(z[:-1])[0],
            "jac": lambda z: np.hstack([-ratios(z[:-1])[1], np.ones((len(designs), 1))]),
        }
        res = minimize(
            lambda z: z[-1],
            z0,
            jac=lambda z: np.r_[np.zeros(z.size - 1), 1.0],
            constraints=[cons],
            method="SLSQP",
            options={"maxiter": max_iter},
        )
        theta = res.x[:-1]
    K = theta.reshape(K0.shape) * scale
    return MultiModelLQR(
        K, tuple(payloads), ratios(theta)[0], ratios(theta0)[0], objective, str(res.message)
    )


def payload_designs(
    parameters: TruckParameters,
    actuators: tuple[str, ...],
    weights: RideWeights,
    road: RoadDisturbance | None,
    actuator_tau: float,
    payloads: Sequence[float] = PAYLOAD_GRID,
) -> list[LQRDesign]:
    """Each payload's own LQR on ``parameters`` (levelled; the other values kept)."""
    base = levelled_parameters(parameters)
    return [
        lqr_design(TruckModel(with_payload(base, m), actuators), weights, road, actuator_tau)
        for m in payloads
    ]


@dataclass(frozen=True)
class ScheduledGain:
    """LQR gains on a payload grid, interpolated linearly entry by entry."""

    payloads: tuple[float, ...]
    gains: tuple[np.ndarray, ...]

    def __call__(self, payload: float) -> np.ndarray:
        lo, hi = self.payloads[0], self.payloads[-1]
        if not lo <= payload <= hi:
            raise ValueError(f"payload must be in [{lo:g}, {hi:g}] kg, got {payload!r}")
        stack = np.array(self.gains)
        flat = stack.reshape(len(self.payloads), -1)
        values = [np.interp(payload, self.payloads, flat[:, j]) for j in range(flat.shape[1])]
        return np.array(values).reshape(stack.shape[1:])


@functools.lru_cache(maxsize=16)
def _gains(parameters, actuators, weights, road, actuator_tau, kind: str) -> np.ndarray:
    """The multi-model gain (``kind`` its objective) or the schedule, designed once."""
    designs = payload_designs(parameters, actuators, weights, road, actuator_tau)
    if kind == "schedule":
        return ScheduledGain(PAYLOAD_GRID, tuple(d.K for d in designs))
    return multi_model_lqr(designs, PAYLOAD_GRID, objective=kind).K


def paper_truck(model: TruckModel) -> TruckModel:
    """``model``'s truck (actuators, F11 arm, tyre law, end stops) carrying the paper's
    11 515 kg, levelled.

    What a design "for the one nominal mass" is made on, whatever the truck
    it then runs on carries, and whether or not it levels its load.
    """
    return TruckModel(
        with_payload(levelled_parameters(model.parameters), PAPER_PAYLOAD),
        model.actuators,
        f11_arm=model.f11_arm,
        tyre_contact=model.tyre_contact,
        end_stops=model.end_stops,
    )


def with_gain(controller: LQG, K: np.ndarray, name: str) -> LQG:
    """``controller`` (an LQG) acting with gain ``K`` instead of its own, renamed."""
    controller.lqr = dataclasses.replace(controller.lqr, K=np.asarray(K, dtype=float))
    controller.state_feedback = StateFeedback(controller.lqr, controller.sample_time)
    controller.name = name
    controller.reset()
    return controller


def payload_controller(
    key: str,
    model: TruckModel,
    weights: RideWeights,
    objective: str = "mean",
    estimator_payload: float | None = None,
    **lqg_options,
) -> LQG:
    """``lqg-nominal``, ``lqg-robust`` or ``lqg-scheduled`` for the truck ``model`` carries.

    The three differ in the gain only: the full truck's LQR, the multi-model
    gain (``objective``), the schedule at the carried payload.  The Kalman
    estimator is designed for ``estimator_payload`` (kg; default the payload
    carried, known from the spring pressures): an estimator for the full
    truck on the empty one destabilises the loop (2.1 m of travel on ISO C,
    whatever the gain) — the road states it estimates absorb the model error.
    ``lqg_options`` are :class:`~controllers.lqg.LQG`'s (sensors, noise,
    road, sample_time, latency, actuator_tau).  The designs change only m7
    and I7 of ``model``'s parameters (levelled trucks).
    """
    if key not in PAYLOAD_CONTROLLERS:
        raise ValueError(f"unknown payload controller {key!r}; choose from {PAYLOAD_CONTROLLERS}")
    params, actuators = model.parameters, model.actuators
    road, tau = lqg_options.get("road"), lqg_options.get("actuator_tau", 0.0)
    design_model = model
    if estimator_payload is not None:
        design_model = TruckModel(
            with_payload(levelled_parameters(params), estimator_payload), actuators
        )
    controller = LQG(design_model, weights, **lqg_options)
    if key == "lqg-scheduled":
        gain = _gains(params, actuators, weights, road, tau, "schedule")(params.m7)
    elif key == "lqg-nominal":
        gain = lqr_design(paper_truck(model), weights, road, tau).K
    else:
        gain = _gains(params, actuators, weights, road, tau, objective)
    return with_gain(controller, gain, key)
