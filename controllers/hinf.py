"""H-infinity output feedback with python-control's ``hinfsyn`` (SLICOT via slycot)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from suspension import TruckModel
from suspension.linear import linearize
from suspension.ride import ISO2631Weighting

from .base import Controller
from .estimation import DEFAULT_NOISE, DEFAULT_SENSORS, RoadDisturbance
from .lqr import PERFORMANCE_OUTPUTS


@dataclass(frozen=True)
class HInfWeights:
    """Weights of the H-infinity design, on the same normalised signals as the LQR.

    Attributes
    ----------
    comfort : float
        On W_k-weighted seat acceleration (per m/s²).
    road_holding : float
        On dynamic tyre load / static load.
    travel : float
        On suspension deflection / ``travel_scale``.
    effort : float
        Low-frequency weight on actuator force / ``force_scale``.
    actuator_bandwidth_hz : float
        Above this frequency the force weight rises (×``rolloff`` at high frequency).
    rolloff : float
        High-frequency over low-frequency force weight.
    road_velocity : float
        Road velocity at a wheel taken as unit disturbance (m/s).
    """

    comfort: float = 2.0
    road_holding: float = 2.0
    travel: float = 0.5
    effort: float = 0.3
    actuator_bandwidth_hz: float = 2.0
    rolloff: float = 20.0
    road_velocity: float = 0.15
    travel_scale: float = 0.1
    force_scale: float = 1e4

    def __post_init__(self):
        for name, v in self.__dict__.items():
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.rolloff < 1:
            raise ValueError(f"rolloff must be >= 1, got {self.rolloff!r}")


def generalized_plant(model: TruckModel, weights: HInfWeights, sensors=DEFAULT_SENSORS,
                      noise: dict | None = None,
                      road: RoadDisturbance = RoadDisturbance()) -> control.StateSpace:
    """The generalised plant P: inputs [w; u], outputs [z; y].

    w = (road velocities / road_velocity, sensor noises / σ), u = forces /
    force_scale; z = (comfort·W_k a_seat, road_holding·ΔF/F_static ×2,
    travel·x/travel_scale ×2, W_u·u), y = sensors / σ.
    """
    noise = {**DEFAULT_NOISE, **(noise or {})}
    sensors = tuple(sensors)
    n_a = model.n_a
    lin = linearize(model, outputs=PERFORMANCE_OUTPUTS + sensors, road_inputs=True)
    A0, B0, C0, D0 = (np.asarray(M) for M in (lin.A, lin.B, lin.C, lin.D))
    nz0, ny = len(PERFORMANCE_OUTPUTS), len(sensors)
    # truck + road states; w_road enters as road velocity
    A, G, C, Fv = road.augment(A0, B0[:, n_a:], C0, D0[:, n_a:])
    Bw, Dw = G * weights.road_velocity, Fv * weights.road_velocity
    Bu = np.vstack([B0[:, :n_a] * weights.force_scale, np.zeros((2, n_a))])
    Da = D0[:, :n_a] * weights.force_scale
    rest = model.equilibrium.rest_forces
    zscale = np.array([1.0, -rest["10"], -rest["20"], weights.travel_scale,
                       weights.travel_scale])
    zgain = np.array([weights.comfort, weights.road_holding, weights.road_holding,
                      weights.travel, weights.travel]) / zscale
    sigma = np.array([noise[s] for s in sensors])
    P_truck = control.ss(A, np.hstack([Bw, np.zeros((A.shape[0], ny)), Bu]),
                         np.vstack([C[:nz0] * zgain[:, None], C[nz0:] / sigma[:, None]]),
                         np.block([[Dw[:nz0] * zgain[:, None], np.zeros((nz0, ny)),
                                    Da[:nz0] * zgain[:, None]],
                                   [Dw[nz0:] / sigma[:, None], np.eye(ny),
                                    Da[nz0:] / sigma[:, None]]]))
    # W_k on the comfort channel (output 0), actuator weight W_u on u
    Wk = ISO2631Weighting("k", band_limiting=False).state_space()
    wb = 2 * np.pi * weights.actuator_bandwidth_hz
    Wu1 = control.tf([weights.effort * weights.rolloff / (wb * weights.rolloff), weights.effort],
                     [1 / (wb * weights.rolloff), 1])
    Wu = control.append(*[control.ss(Wu1)] * n_a) if n_a > 1 else control.ss(Wu1)
    ones = [control.ss([], [], [], np.eye(1))] * (nz0 - 1 + ny)
    Wout = control.append(Wk, *ones)
    P_shaped = Wout * P_truck  # outputs [Wk z0, z1..z4, y]
    n_w = 2 + ny
    # add W_u·u as the last performance outputs
    Pu = control.ss(np.asarray(Wu.A), np.hstack([np.zeros((Wu.nstates, n_w)), np.asarray(Wu.B)]),
                    np.asarray(Wu.C), np.hstack([np.zeros((n_a, n_w)), np.asarray(Wu.D)]))
    Pa = control.ss(
        np.block([[np.asarray(P_shaped.A), np.zeros((P_shaped.nstates, Pu.nstates))],
                  [np.zeros((Pu.nstates, P_shaped.nstates)), np.asarray(Pu.A)]]),
        np.vstack([np.asarray(P_shaped.B), np.asarray(Pu.B)]),
        np.block([[np.asarray(P_shaped.C)[:nz0], np.zeros((nz0, Pu.nstates))],
                  [np.zeros((n_a, P_shaped.nstates)), np.asarray(Pu.C)],
                  [np.asarray(P_shaped.C)[nz0:], np.zeros((ny, Pu.nstates))]]),
        np.vstack([np.asarray(P_shaped.D)[:nz0], np.asarray(Pu.D), np.asarray(P_shaped.D)[nz0:]]))
    return Pa


class HInfinity(Controller):
    """H-infinity output-feedback controller from sensors to actuator forces.

    Parameters
    ----------
    model : TruckModel
        The plant.
    weights : HInfWeights
        The design weights.
    sensors, noise : as for :class:`controllers.lqr.LQG`.
    road : RoadDisturbance
        Sets the road model (leak corner); the disturbance scale is
        ``weights.road_velocity``.
    order : int or None
        Reduce the controller to this order by balanced truncation (None keeps
        the full order); the reduced controller must still stabilise the
        linear plant, or the full one is kept.
    sample_time : float
        The controller is discretised (Tustin) at this interval.

    Attributes
    ----------
    gamma : float
        The H-infinity norm achieved by the full-order design.
    """

    name = "hinf"

    def __init__(self, model: TruckModel, weights: HInfWeights = HInfWeights(),
                 sensors=DEFAULT_SENSORS, noise=None, road: RoadDisturbance = RoadDisturbance(),
                 order: int | None = None, sample_time: float = 0.01) -> None:
        sensors = tuple(sensors)
        super().__init__(model, sensors, sample_time)
        self.weights = weights
        self.noise = {**DEFAULT_NOISE, **(noise or {})}
        self.plant = generalized_plant(model, weights, sensors, self.noise, road)
        ny, nu = len(sensors), model.n_a
        K, gamma, norm = verified_hinfsyn(self.plant, ny, nu)
        self.gamma = gamma
        self.closed_loop_norm = norm
        self.full_order = K.nstates
        if order is not None and order < K.nstates:
            Kr = control.balred(K, order)
            if _stabilises(self.plant, Kr, ny, nu):
                K = Kr
        self.K = K
        self._sigma = np.array([self.noise[s] for s in sensors])
        Kd = control.c2d(K, sample_time, method="tustin")
        self._A, self._B, self._C, self._D = (np.asarray(M) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
        self.reset()

    def reset(self) -> None:
        self._x = np.zeros(self._A.shape[0])

    def update(self, t, y):
        ys = np.asarray(y, dtype=float) / self._sigma
        u = self._C @ self._x + self._D @ ys
        self._x = self._A @ self._x + self._B @ ys
        return u * self.weights.force_scale


def verified_hinfsyn(P: control.StateSpace, nmeas: int, ncon: int, *, gamma_max: float = 1e3,
                     rel_tol: float = 0.02) -> tuple[control.StateSpace, float, float]:
    """H-infinity synthesis with a γ-bisection whose every step is checked.

    SLICOT's SB10AD (through slycot, as python-control's ``hinfsyn`` uses it)
    solves the Riccati equations for a given γ; its own γ iteration can
    accept a γ at which the near-singular X-Riccati solution gives a
    controller that does not achieve it.  Here a γ counts as achieved only
    if the closed loop is stable and its H-infinity norm, computed
    independently, is at most γ.

    Returns
    -------
    K : control.StateSpace
        The controller of the smallest achieved γ.
    gamma : float
        That γ (within ``rel_tol`` of the smallest achievable).
    norm : float
        The verified closed-loop H-infinity norm (≤ gamma).

    Raises
    ------
    RuntimeError
        If no γ up to ``gamma_max`` is achieved.
    """
    from slycot import sb10ad

    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))

    def attempt(gamma):
        try:
            out = sb10ad(A.shape[0], B.shape[1], C.shape[0], ncon, nmeas, gamma, A, B, C, D,
                         job=4)
        except Exception:  # slycot raises when γ is not achievable
            return None
        K = control.ss(*out[1:5])
        CL = P.lft(K, nu=ncon, ny=nmeas)
        if np.any(np.real(CL.poles()) >= 0):
            return None
        norm = float(control.system_norm(CL, p="inf"))
        return (K, norm) if norm <= gamma * (1 + 1e-6) else None

    hi, best = gamma_max, attempt(gamma_max)
    if best is None:
        raise RuntimeError(f"H-infinity synthesis found no stabilising controller with "
                           f"gamma <= {gamma_max:g}; check the weights")
    hi = min(hi, best[1] * (1 + 1e-6))
    lo = 0.0
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 4
        trial = attempt(mid)
        if trial is None:
            lo = mid
        else:
            best, hi = trial, min(mid, trial[1] * (1 + 1e-6))
    return best[0], float(hi), float(best[1])


def _stabilises(P: control.StateSpace, K: control.StateSpace, ny: int, nu: int) -> bool:
    """Whether K internally stabilises the generalised plant P (lower LFT)."""
    CL = P.lft(K, nu=nu, ny=ny)
    return bool(np.all(np.real(CL.poles()) < 0))
