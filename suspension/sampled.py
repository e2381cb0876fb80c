"""Sampled closed-loop stepping: the truck under forces decided as it goes.

A sampled controller decides the actuator forces every ``hold`` output
intervals from the plant's state and holds them until the next sample.
:class:`ClosedLoopEngine` is what the closed-loop runner needs of a plant
engine; :class:`AdaptiveEngine` is the reference implementation: SUNDIALS
restarted consistently at every sample and wherever a wheel passes a kink
of the road.  A faster engine (fixed steps, compiled) plugs in beside it.
"""

from __future__ import annotations

import bisect
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .actuator import IDEAL_ACTUATION, Actuation, Actuator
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


def check_hold(hold) -> int:
    """``hold`` if it is an integer >= 1, else a ValueError."""
    if not (isinstance(hold, (int, np.integer)) and hold >= 1):
        raise ValueError(f"hold must be an integer >= 1, got {hold!r}")
    return int(hold)


class CommandSchedule:
    """The command in effect on every output interval of a run.

    A command computed at the sample of output index k acts, after the
    actuation's delay d (fixed, or from the measured compute time), from
    interval k + d on until a later command takes over.  Kept as change
    points, so a sample costs the same however long the run.
    """

    def __init__(self, n_intervals: int, n_a: int, actuation: Actuation, dt_out: float) -> None:
        self.n_intervals = n_intervals
        self._actuation, self._dt = actuation, dt_out
        self._fixed = None if actuation.measured_latency else actuation.delay_intervals(dt_out)
        self._starts: list[int] = [0]
        self._commands: list[np.ndarray] = [np.zeros(n_a)]

    def take(self, k: int, command: np.ndarray, compute_time: float = 0.0) -> None:
        """The command of the sample at output index k, computed in ``compute_time`` s."""
        delay = self._fixed
        if delay is None:
            delay = self._actuation.delay_intervals(self._dt, compute_time)
        start = min(k + delay, self.n_intervals)
        # from its start on it replaces whatever was scheduled
        while self._starts and self._starts[-1] >= start:
            self._starts.pop()
            self._commands.pop()
        command = np.array(command, dtype=float)
        if self._commands and np.array_equal(self._commands[-1], command):
            return  # no change: the engines restart only where the command changes
        self._starts.append(start)
        self._commands.append(command)

    def at(self, i: int) -> np.ndarray:
        """The command acting on interval i."""
        return self._commands[bisect.bisect_right(self._starts, i) - 1].copy()

    def in_effect(self, k: int) -> np.ndarray:
        """The command acting just before output time k (zero before the first)."""
        return self.at(k - 1) if k > 0 else np.zeros_like(self._commands[0])

    def pieces(self, k: int, kb: int) -> list[tuple[int, int, np.ndarray]]:
        """Runs (i, j, command) of one command over the intervals k … kb − 1."""
        first = bisect.bisect_right(self._starts, k) - 1
        edges = [k, *(i for i in self._starts[first + 1 :] if i < kb), kb]
        index = range(first, first + len(edges) - 1)
        return [(i, j, self._commands[n].copy()) for i, j, n in zip(edges[:-1], edges[1:], index)]

    @property
    def commands(self) -> np.ndarray:
        """The command of every interval, (n_intervals, n_a)."""
        counts = np.diff(np.r_[self._starts, self.n_intervals])
        return np.repeat(np.array(self._commands), counts, axis=0)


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
        self,
        grid: np.ndarray,
        hold: int,
        feedback: Feedback,
        p0=None,
        v0=None,
        actuation: Actuation | None = None,
    ) -> SimulationResult:
        """The closed-loop run over ``grid`` (output times, the first the start).

        ``actuation`` (default ideal: no lag, no latency) is how the commands
        reach the truck: with a dynamic actuator its forces are plant states,
        and ``SimulationResult.actuator_forces`` are those forces, not the
        commands.
        """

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

    def _timed_forces(self, feedback, t, p, v, u, a_prev) -> tuple[np.ndarray, float]:
        """:meth:`_forces` and the wall time it took (s): the measured latency."""
        tic = time.perf_counter()
        forces = self._forces(feedback, float(t), p, v, u, a_prev)
        return forces, time.perf_counter() - tic


class AdaptiveEngine(ClosedLoopEngine):
    """SUNDIALS restarted at every sample: the accurate reference engine."""

    name = "adaptive"

    def __init__(self, plant: PlantIntegration) -> None:
        super().__init__(plant)
        self._steps: dict[int, ca.Function] = {}

    def run(self, grid, hold, feedback, p0=None, v0=None, actuation=None):
        plant, form, n_a = self.plant, self.plant.formulation, self.plant.model.n_a
        check_hold(hold)
        actuation = IDEAL_ACTUATION if actuation is None else actuation
        dynamic = actuation.actuator.dynamic
        road = plant.road_numeric(grid)
        x, z0 = plant.initial_state(p0, v0, float(grid[0]), np.zeros(n_a))
        xs = np.empty((form.n_x, grid.size))
        zs = np.empty((form.n_z, grid.size))
        forces = np.zeros((grid.size, n_a))  # the force acting at each output time
        xs[:, 0], zs[:, 0] = x, z0
        totals: list[dict] = []
        tic = time.perf_counter()
        self._step_integrator(hold, actuation.actuator)
        lag = actuation.actuator if dynamic else None
        setup = plant.build_s + time.perf_counter() - tic
        schedule = CommandSchedule(grid.size - 1, n_a, actuation, float(grid[1] - grid[0]))
        f = np.zeros(n_a)  # the actuator forces (their state when dynamic)
        for k in range(0, grid.size - 1, hold):
            kb = min(k + hold, grid.size - 1)
            p, v, _ = form.unpack(x.reshape(-1, 1), zs[:, k : k + 1])
            a_now = f if dynamic else schedule.in_effect(k)
            command, compute = self._timed_forces(feedback, grid[k], p[0], v[0], road[k], a_now)
            schedule.take(k, command, compute)
            if k == 0:  # at t0 the first force is in effect: z consistent with it
                f = f if dynamic else schedule.at(0)
                zs[:, 0] = plant.restart(x, float(grid[0]), f)[1]
                forces[0] = f
            for i, j, command in schedule.pieces(k, kb):
                X, Z, F = self._advance(x, grid[i : j + 1], command, totals, f, lag)
                xs[:, i + 1 : j + 1], zs[:, i + 1 : j + 1], forces[i + 1 : j + 1] = X, Z, F.T
                x, f = xs[:, j], forces[j]
        wall = time.perf_counter() - tic - (setup - plant.build_s)
        return plant.result(grid, xs, zs, forces, totals, wall, setup, road)

    def _step_integrator(self, n_out: int = 1, actuator: Actuator | None = None) -> ca.Function:
        """Integrator over one constant-command interval, built once per ``n_out``.

        Time is normalised, t = t_start + duration · s with s ∈ [0, 1] and
        outputs at s = 1/n_out, 2/n_out, …, 1; the unknowns are deviations
        from the tangent at the start, ξ = x − x₀ − (t − t₀) ẋ₀ and
        ζ = z − z₀ − (t − t₀) ż₀, so that ξ = ζ = 0 with zero derivatives is
        a consistent start for IDAS whatever the state (CasADi fixes IDAS's
        initial derivatives when the integrator is built).  Parameters
        (t₀, duration, command, x₀, ẋ₀, z₀, ż₀[, f₀, ḟ₀]); with a dynamic
        ``actuator`` its forces f are states too, in the same deviation form.
        """
        dynamic = actuator is not None and actuator.dynamic
        key = (n_out, actuator if dynamic else None)
        if key not in self._steps:
            plant = self.plant
            form, n_a = plant.formulation, plant.model.n_a
            n_x, n_z = form.n_x, form.n_z
            n_f = n_a if dynamic else 0
            s = ca.SX.sym("s")
            par = ca.SX.sym("par", 2 + n_a + 2 * n_x + 2 * n_z + 2 * n_f)
            t_start, duration, command = par[0], par[1], par[2 : 2 + n_a]
            x0, xdot0, z0, zdot0, f0, fdot0 = ca.vertsplit(
                par[2 + n_a :], np.cumsum([0, n_x, n_x, n_z, n_z, n_f, n_f]).tolist()
            )
            tau = duration * s
            phi = ca.SX.sym("phi", n_f)
            force = f0 + tau * fdot0 + phi if dynamic else command
            dae = form.dae(plant.road_inputs(t_start + duration * s), force)
            xi, zeta = ca.SX.sym("xi", n_x), ca.SX.sym("zeta", n_z)
            ode, alg = ca.substitute(
                [dae["ode"], dae["alg"]],
                [dae["x"], dae["z"]],
                [x0 + tau * xdot0 + xi, z0 + tau * zdot0 + zeta],
            )
            ode = duration * (ode - xdot0)
            if dynamic:
                ode = ca.vertcat(ode, duration * (actuator.rate(command, force) - fdot0))
            self._steps[key] = plant.make_integrator(
                {"x": ca.vertcat(xi, phi), "z": zeta, "p": par, "t": s, "ode": ode, "alg": alg},
                0.0,
                np.linspace(0.0, 1.0, n_out + 1)[1:],
                n_forces=n_f,
            )
        return self._steps[key]

    def _advance(
        self,
        x: np.ndarray,
        times: np.ndarray,
        command: np.ndarray,
        totals: list,
        f: np.ndarray | None = None,
        lag: Actuator | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States x, algebraic unknowns z and forces at times[1:], from x at
        times[0], under a constant command; restarts where a wheel passes a
        kink of the road.  With a dynamic actuator ``lag`` its forces f (at
        times[0]) are states too; without, the force is the command.
        """
        f = None if lag is None else f
        ta, tb = float(times[0]), float(times[-1])
        cut = next((b for b in self.plant.kink_times if ta < b < tb), None)
        if cut is not None:
            if len(times) > 2:  # split the block into single intervals
                pieces = []
                for t1, t2 in zip(times[:-1], times[1:]):
                    pieces.append(self._advance(x, np.array([t1, t2]), command, totals, f, lag))
                    x, f = pieces[-1][0][:, -1], None if f is None else pieces[-1][2][:, -1]
                return tuple(np.hstack(part) for part in zip(*pieces))
            x, _, fc = self._advance(x, np.array([ta, cut]), command, totals, f, lag)
            return self._advance(x[:, -1], np.array([cut, tb]), command, totals, fc[:, -1], lag)
        step = self._step_integrator(len(times) - 1, lag)
        x, z, xdot, zdot = self.plant.restart(x, ta, command if f is None else f)
        extra = [] if f is None else [f, lag.rate(command, f)]
        out = self.plant.call(
            step,
            {
                "x0": np.zeros(x.size + (0 if f is None else f.size)),
                "z0": np.zeros_like(z),
                "p": np.concatenate([[ta, tb - ta], command, x, xdot, z, zdot, *extra]),
            },
            lambda s: ta + s * (tb - ta),
            tb - ta,
        )
        totals.append(step.stats())
        tau = times[1:] - ta
        xi = np.array(out["xf"]).reshape(-1, tau.size)
        zeta = np.array(out["zf"]).reshape(z.size, -1) if z.size else np.zeros((0, tau.size))
        X = x.reshape(-1, 1) + np.outer(xdot, tau) + xi[: x.size]
        Z = z.reshape(-1, 1) + np.outer(zdot, tau) + zeta
        if f is None:
            return X, Z, np.tile(np.reshape(command, (-1, 1)), (1, tau.size))
        return X, Z, f.reshape(-1, 1) + np.outer(extra[1], tau) + xi[x.size :]
