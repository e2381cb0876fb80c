"""Sampled closed-loop stepping: the truck under forces decided as it goes.

A sampled controller decides the actuator forces every ``hold`` output
intervals from the plant's state and holds them until the next sample.
:class:`ClosedLoopEngine` is what the closed-loop runner needs of a plant
engine; :class:`AdaptiveEngine` is the reference implementation: SUNDIALS
restarted consistently at every sample and wherever a wheel passes a kink
of the road.  A faster engine (fixed steps, compiled) plugs in beside it.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .integration import PlantIntegration
from .result import SimulationResult

#: ``feedback(t, p, v, u, a_prev) -> forces``: the plant's coordinates and velocities
#: and the road inputs at the sample time t, and the forces held until then; returns
#: the forces to hold next.
Feedback = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], Sequence[float]]


@dataclass(frozen=True)
class LinearFeedback:
    """A sampled controller that is a discrete linear system on its measurements.

    At sample k, with y the measured signals (:mod:`suspension.signals`
    names ``measurements``, taken under the force held so far, a_prev):

        a_cmd = C x + D y,   a = clip(a_cmd, ±force_limit),
        x⁺ = A x + B y + E a + F a_prev.

    An engine that knows this form can run the whole loop in compiled code.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    F: np.ndarray
    measurements: tuple[str, ...]

    @classmethod
    def build(
        cls, measurements, n_a: int, *, A=None, B=None, C=None, D=None, E=None, F=None
    ) -> LinearFeedback:
        """The form with every matrix not given set to zeros of the right shape."""
        ny = len(measurements)
        nx = 0 if A is None else np.asarray(A).shape[0]
        shapes = {
            "A": (nx, nx),
            "B": (nx, ny),
            "C": (n_a, nx),
            "D": (n_a, ny),
            "E": (nx, n_a),
            "F": (nx, n_a),
        }
        given = {"A": A, "B": B, "C": C, "D": D, "E": E, "F": F}
        mats = {}
        for key, shape in shapes.items():
            m = np.zeros(shape) if given[key] is None else np.asarray(given[key], dtype=float)
            if m.shape != shape:
                raise ValueError(f"LinearFeedback.{key} must have shape {shape}, got {m.shape}")
            mats[key] = m
        return cls(measurements=tuple(measurements), **mats)


def checked_forces(values, n_a: int, t: float, who: str) -> np.ndarray:
    """``values`` as n_a finite forces, or a ValueError naming ``who`` and the time."""
    a = np.asarray(values, dtype=float)
    if a.size != n_a:
        raise ValueError(
            f"{who} returned {a.size} force(s) at t = {t:.6g} s; the truck has {n_a} actuator(s)"
        )
    a = a.reshape(n_a)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who} returned non-finite forces {a} at t = {t:.6g} s")
    return a


class ClosedLoopEngine(ABC):
    """A plant engine for sampled closed loops.

    ``run`` integrates the truck over the output ``grid``, calling
    ``feedback`` at every ``hold``-th output time and holding the forces it
    returns until the next call.
    """

    name: str = "engine"
    #: Whether :meth:`run_linear` runs a :class:`LinearFeedback` loop in compiled code.
    compiles_linear_loops: bool = False

    def __init__(self, plant: PlantIntegration) -> None:
        self.plant = plant

    def run_linear(
        self, grid: np.ndarray, hold: int, law: LinearFeedback, force_limit: float, p0=None, v0=None
    ) -> tuple[SimulationResult, float]:
        """The loop of a linear controller in compiled code: (result, saturated share)."""
        raise NotImplementedError(f"the {self.name} engine samples controllers from Python")

    @abstractmethod
    def run(
        self, grid: np.ndarray, hold: int, feedback: Feedback, p0=None, v0=None
    ) -> SimulationResult:
        """The closed-loop run over ``grid`` (output times, the first the start)."""

    def _forces(
        self,
        feedback: Feedback,
        t: float,
        p: np.ndarray,
        v: np.ndarray,
        u: np.ndarray,
        a_prev: np.ndarray,
    ) -> np.ndarray:
        """Call ``feedback`` at coordinates p, velocities v, road u; check what it returns."""
        return checked_forces(feedback(t, p, v, u, a_prev), self.plant.model.n_a, t, "feedback")


class AdaptiveEngine(ClosedLoopEngine):
    """SUNDIALS restarted at every sample: the accurate reference engine."""

    name = "adaptive"

    def __init__(self, plant: PlantIntegration) -> None:
        super().__init__(plant)
        self._steps: dict[int, ca.Function] = {}

    def run(self, grid, hold, feedback, p0=None, v0=None):
        plant, form, n_a = self.plant, self.plant.formulation, self.plant.model.n_a
        if not (isinstance(hold, (int, np.integer)) and hold >= 1):
            raise ValueError(f"hold must be an integer >= 1, got {hold!r}")
        a_values = np.zeros((grid.size - 1, n_a))
        road = plant.road_numeric(grid)
        x, z0 = plant.initial_state(p0, v0, float(grid[0]), np.zeros(n_a))
        xs = np.empty((form.n_x, grid.size))
        zs = np.empty((form.n_z, grid.size))
        xs[:, 0], zs[:, 0] = x, z0
        totals: list[dict] = []
        tic = time.perf_counter()
        self._step_integrator(hold)
        setup = plant.build_s + time.perf_counter() - tic
        a_prev = np.zeros(n_a)
        for k in range(0, grid.size - 1, hold):
            kb = min(k + hold, grid.size - 1)
            p, v, _ = form.unpack(x.reshape(-1, 1), zs[:, k : k + 1])
            a_prev = a_values[k:kb] = self._forces(
                feedback, float(grid[k]), p[0], v[0], road[k], a_prev
            )
            if k == 0:  # at t0 the first force is in effect: z consistent with it
                zs[:, 0] = plant.restart(x, float(grid[0]), a_prev)[1]
            xs[:, k + 1 : kb + 1], zs[:, k + 1 : kb + 1] = self._advance(
                x, grid[k : kb + 1], a_prev, totals
            )
            x = xs[:, kb]
        wall = time.perf_counter() - tic - (setup - plant.build_s)
        # the force in effect on (t_{k-1}, t_k]; at t0 the first interval's
        a_grid = np.vstack([a_values[:1], a_values])
        return plant.result(grid, xs, zs, a_grid, totals, wall, setup, road)

    def _step_integrator(self, n_out: int = 1) -> ca.Function:
        """Integrator over one held-force interval, built once per ``n_out``.

        Time is normalised, t = t_start + duration · s with s ∈ [0, 1] and
        outputs at s = 1/n_out, 2/n_out, …, 1; the unknowns are deviations
        from the tangent at the start, ξ = x − x₀ − (t − t₀) ẋ₀ and
        ζ = z − z₀ − (t − t₀) ż₀, so that ξ = ζ = 0 with zero derivatives is
        a consistent start for IDAS whatever the state (CasADi fixes IDAS's
        initial derivatives when the integrator is built).  Parameters
        (t₀, duration, forces, x₀, ẋ₀, z₀, ż₀).
        """
        if n_out not in self._steps:
            plant = self.plant
            form, n_a = plant.formulation, plant.model.n_a
            n_x, n_z = form.n_x, form.n_z
            s = ca.SX.sym("s")
            par = ca.SX.sym("par", 2 + n_a + 2 * n_x + 2 * n_z)
            t_start, duration, a = par[0], par[1], par[2 : 2 + n_a]
            x0, xdot0, z0, zdot0 = ca.vertsplit(
                par[2 + n_a :], np.cumsum([0, n_x, n_x, n_z, n_z]).tolist()
            )
            dae = form.dae(plant.road_inputs(t_start + duration * s), a)
            xi, zeta = ca.SX.sym("xi", n_x), ca.SX.sym("zeta", n_z)
            tau = duration * s
            ode, alg = ca.substitute(
                [dae["ode"], dae["alg"]],
                [dae["x"], dae["z"]],
                [x0 + tau * xdot0 + xi, z0 + tau * zdot0 + zeta],
            )
            self._steps[n_out] = plant.make_integrator(
                {"x": xi, "z": zeta, "p": par, "t": s, "ode": duration * (ode - xdot0), "alg": alg},
                0.0,
                np.linspace(0.0, 1.0, n_out + 1)[1:],
            )
        return self._steps[n_out]

    def _advance(
        self, x: np.ndarray, times: np.ndarray, a: np.ndarray, totals: list
    ) -> tuple[np.ndarray, np.ndarray]:
        """States x and algebraic unknowns z at times[1:], from x at times[0],
        under constant forces a; restarts where a wheel passes a kink of the road.
        """
        ta, tb = float(times[0]), float(times[-1])
        cut = next((b for b in self.plant.kink_times if ta < b < tb), None)
        if cut is not None:
            if len(times) > 2:  # split the block into single intervals
                pieces = []
                for t1, t2 in zip(times[:-1], times[1:]):
                    pieces.append(self._advance(x, np.array([t1, t2]), a, totals))
                    x = pieces[-1][0][:, -1]
                return tuple(np.hstack(part) for part in zip(*pieces))
            x = self._advance(x, np.array([ta, cut]), a, totals)[0][:, -1]
            return self._advance(x, np.array([cut, tb]), a, totals)
        step = self._step_integrator(len(times) - 1)
        x, z, xdot, zdot = self.plant.restart(x, ta, a)
        out = self.plant.call(
            step,
            {
                "x0": np.zeros_like(x),
                "z0": np.zeros_like(z),
                "p": np.r_[ta, tb - ta, a, x, xdot, z, zdot],
            },
            lambda s: ta + s * (tb - ta),
            tb - ta,
        )
        totals.append(step.stats())
        tau = times[1:] - ta
        xi = np.array(out["xf"]).reshape(x.size, -1)
        zeta = np.array(out["zf"]).reshape(z.size, -1) if z.size else np.zeros((0, tau.size))
        return (
            x.reshape(-1, 1) + np.outer(xdot, tau) + xi,
            z.reshape(-1, 1) + np.outer(zdot, tau) + zeta,
        )
