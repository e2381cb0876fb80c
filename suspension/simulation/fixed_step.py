"""A fast closed-loop engine: fixed Runge–Kutta steps on the state-space ODE.

The sampled closed loop holds the force over each sample, so the plant's
motion over one sample is a smooth ODE solve with known road inputs.  This
engine does it with the classical fourth-order Runge–Kutta method at a fixed
step (the output interval, or a fraction of it), compiled into one CasADi
function per sample: the state at every output time of the sample and the
full coordinates at its end come out of one call.  The road inputs at every
Runge–Kutta stage are evaluated once for the whole run, before it starts.

The truck's fastest mode has |λ| ≈ 92 1/s, so a 2 ms step (|λ h| ≈ 0.2) is
well inside RK4's stability region and its error is far below the 1 % the
scores need (``benchmarks/closed_loop.py`` and the tests measure it against
the adaptive engine at tight tolerance).  Road kinks are stepped over, not
located: the slope jump costs one step's local accuracy.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Callable

import casadi as ca
import numpy as np

from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation, Actuator
from suspension.hardware.sensors import SensorReader
from suspension.simulation import linear_loop
from suspension.simulation.buffered_function import BufferedFunction
from suspension.simulation.engine import (
    ClosedLoopEngine,
    CommandSchedule,
    Feedback,
    LinearFeedback,
    LinearRunResult,
    check_hold,
)
from suspension.simulation.linear_loop import LoopLayout
from suspension.simulation.result import SimulationResult
from suspension.simulation.rk4 import plant_rhs, rk4_step
from suspension.simulation.sundials import PlantIntegration


def _acting(commands: np.ndarray, hold: int, delay: int) -> np.ndarray:
    """The command acting on every interval: each sample's, ``delay`` intervals late
    (zero before the first), (n_samples * hold, n_a)."""
    per_interval = np.repeat(commands, hold, axis=0)
    late = np.zeros_like(per_interval)
    late[delay:] = per_interval[: per_interval.shape[0] - delay]
    return late


def held_forces(per_interval: np.ndarray) -> np.ndarray:
    """Forces at the output times from those held on each interval: at t_k the force
    on (t_{k-1}, t_k], at t0 the first interval's."""
    return np.vstack([per_interval[:1], per_interval])


#: Longest Runge–Kutta step the engine takes unless told otherwise (s).
MAX_STEP = 0.002
#: Longest step per actuator time constant: |λ h| ≤ 1 on the lag keeps RK4 accurate;
#: a fast actuator makes the engine take more steps.
LAG_STEPS = 1.0
#: Longest step per time constant a requested step count may give: RK4 is stable on a
#: lag to |λ h| = 2.78, and this keeps a margin.
LAG_STEPS_STABLE = 2.5
#: Compiled sample steps per truck: {model: {(outputs per sample, h, substeps): function}}.
_STEP_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class FixedStepEngine(ClosedLoopEngine):
    """RK4 at fixed steps on the state-space form, one compiled call per sample.

    Parameters
    ----------
    plant : PlantIntegration
        Its formulation must be ``"state-space"``.
    substeps : int
        Runge–Kutta steps per output interval.
    """

    name = "fixed-step"
    compiles_linear_loops = True

    def __init__(self, plant: PlantIntegration, substeps: int | None = None) -> None:
        if plant.formulation.name != "state-space":
            raise ValueError(
                f"the fixed-step engine integrates the state-space form; "
                f"got formulation {plant.formulation.name!r}"
            )
        if substeps is not None and not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"substeps must be None or an integer >= 1, got {substeps!r}")
        super().__init__(plant)
        self._requested = substeps
        self.substeps = substeps or 1
        # the functions are built once per truck and step layout and shared; the buffers
        # they are called through are this engine's own (safe with threads)
        self._steps = _STEP_FUNCTIONS.setdefault(plant.model, {})
        self._calls: dict[tuple, BufferedFunction] = {}

    def _use_output_interval(self, dt: float, actuator: Actuator | None = None) -> float:
        """Set the Runge–Kutta steps per output interval for ``dt``; returns the step h.

        Unless given, as many as keep h ≤ :data:`MAX_STEP` (the accuracy the
        engine is tested at) and, with ``actuator`` (one with a lag, or None),
        h ≤ :data:`LAG_STEPS` τ.

        Raises
        ------
        ValueError
            If the steps asked for are too long for the actuator's lag (RK4
            would be unstable on it).
        """
        tau = actuator.time_constant if actuator is not None else math.inf
        longest = min(MAX_STEP, LAG_STEPS * tau)
        self.substeps = self._requested or max(1, math.ceil(dt / longest - 1e-9))
        h = dt / self.substeps
        if h > LAG_STEPS_STABLE * tau:
            raise ValueError(
                f"substeps = {self.substeps} gives a {h * 1e3:g} ms step, too long for the "
                f"actuator's {tau * 1e3:.3g} ms lag (RK4 is unstable on it): "
                f"take at least {math.ceil(dt / (LAG_STEPS * tau))}, or None"
            )
        return h

    def _call(self, key: tuple) -> BufferedFunction:
        if key not in self._calls:
            self._calls[key] = BufferedFunction(self._steps[key])
        return self._calls[key]

    def _rk4(
        self, x: ca.SX, a: ca.SX, U: ca.SX, n_out: int, h: float, actuator: Actuator | None = None
    ):
        """RK4 over n_out output intervals under held forces a: (outputs, end state).

        With a dynamic ``actuator``, a is its command and x ends with its forces.
        """
        f = plant_rhs(self.plant.model, actuator)
        outputs = []
        for j in range(n_out * self.substeps):
            x = rk4_step(f, x, a, U[:, 2 * j], U[:, 2 * j + 1], U[:, 2 * j + 2], h)
            if (j + 1) % self.substeps == 0:
                outputs.append(x)
        return ca.horzcat(*outputs), x

    def _step_function(
        self, n_out: int, h: float, actuator: Actuator | None = None
    ) -> BufferedFunction:
        """(x, a, U) -> (x at the n_out output times, p and v at the end).

        U holds the road inputs at every half step: column 2j at t0 + j h.
        With a dynamic ``actuator`` x ends with the actuator forces and a is
        the command.
        """
        actuator = actuator if actuator is not None and actuator.dynamic else None
        key = (n_out, h, self.substeps, actuator)
        if key not in self._steps:
            m = self.plant.model
            nq = len(m.state_space_indices)
            x0 = ca.SX.sym("x", 2 * nq + (m.n_a if actuator is not None else 0))
            a = ca.SX.sym("a", m.n_a)
            U = ca.SX.sym("U", m.n_road, 2 * n_out * self.substeps + 1)
            X, x = self._rk4(x0, a, U, n_out, h, actuator)
            p, v = m.full_coordinates(x[:nq], x[nq : 2 * nq])
            self._steps[key] = ca.Function("rk4_sample", [x0, a, U], [X, p, v], {"cse": True})
        return self._call(key)

    def run_linear(
        self,
        grid: np.ndarray,
        hold: int,
        law: LinearFeedback,
        force_limit: float,
        p0=None,
        v0=None,
        *,
        actuation: Actuation | None = None,
        sensors: SensorReader | None = None,
        check: Callable[[], None] | None = None,
        who: str = "the linear law",
    ) -> LinearRunResult:
        """The closed loop with a linear controller, as one compiled run
        (:mod:`~suspension.simulation.linear_loop`): plant, sensors, law, latency
        and actuator, no Python between samples.

        The run must hold a whole number of samples; the latency must be a
        fixed one (not ``measured_latency``).

        Raises
        ------
        ValueError
            At the first sample whose command is not finite, naming its time.
        """
        plant, m = self.plant, self.plant.model
        n_samples, rest = divmod(grid.size - 1, hold)
        if rest:
            raise ValueError(
                f"run_linear needs a whole number of samples: {grid.size - 1} "
                f"output intervals are not a multiple of {hold}"
            )
        actuation = IDEAL_ACTUATION if actuation is None else actuation
        tic = time.perf_counter()
        layout = self._layout(grid, hold, law, actuation)
        actuator = layout.actuator
        h, x0, U = self._start(grid, p0, v0, actuator)
        ny = len(law.measurements)
        if sensors is None:
            bias, sigma, draws = np.zeros(ny), np.zeros(ny), np.zeros((n_samples, ny))
        else:
            bias, sigma, draws = sensors.bias, sensors.sigma, sensors.draws(n_samples)
        x_start = np.r_[x0, np.zeros(m.n_a)] if actuator is not None else x0
        s0 = np.r_[x_start, np.zeros(layout.n_c + layout.queue * m.n_a)]
        P = linear_loop.parameters(law, force_limit, bias, sigma)
        linear_loop.prepare(m, layout)
        setup = plant.build_s + time.perf_counter() - tic
        tic = time.perf_counter()
        try:
            run = linear_loop.run_loop(m, layout, s0, U, draws, P, n_samples, check)
        except linear_loop.NonFiniteCommand as exc:
            t = float(grid[exc.sample * hold])
            raise ValueError(
                f"{who} returned non-finite forces {exc.command} at t = {t:.6g} s"
            ) from None
        wall = time.perf_counter() - tic
        xs = np.hstack([x_start[:, None], run.states.T])
        applied = np.clip(run.commands, -force_limit, force_limit)
        saturated = float(np.mean(np.any(applied != run.commands, axis=1))) if m.n_a else 0.0
        n_x = x0.size
        if actuator is None:
            forces = held_forces(_acting(applied, hold, layout.delay))
        else:
            forces = xs[n_x:].T  # the actuator's own forces: states after the truck's
        # the start's signals (the sample function reports those at the end of each interval)
        first = linear_loop.reported_at(m, x0, U[:, 0], forces[0])
        p, v, *signals = linear_loop.result_signals(m, np.vstack([first, run.signals]))
        result = self._finish(grid, xs[:n_x], forces, U, h, wall, setup, signals, (p, v))
        estimates = None
        if law.estimate_names:
            values = run.law_states @ law.G.T + run.measured @ law.H.T
            estimates = dict(zip(law.estimate_names, values.T))
        return LinearRunResult(result, saturated, estimates)

    def prepare_linear(
        self, grid: np.ndarray, hold: int, law: LinearFeedback, actuation: Actuation | None = None
    ) -> None:
        """Build (or load) the compiled loop :meth:`run_linear` will run, ahead of it."""
        actuation = IDEAL_ACTUATION if actuation is None else actuation
        linear_loop.prepare(self.plant.model, self._layout(grid, hold, law, actuation))

    def _layout(self, grid, hold: int, law: LinearFeedback, actuation: Actuation) -> LoopLayout:
        if actuation.measured_latency:
            raise ValueError("run_linear needs a fixed latency; measured_latency is sampled")
        dt = float(grid[1] - grid[0])
        lagged = actuation.actuator if actuation.actuator.dynamic else None
        h = self._use_output_interval(dt, lagged)
        return LoopLayout(
            hold,
            h,
            self.substeps,
            law.measurements,
            law.A.shape[0],
            lagged,
            actuation.delay_intervals(dt),
        )

    def run(
        self, grid, hold, feedback: Feedback, p0=None, v0=None, actuation: Actuation | None = None
    ) -> SimulationResult:
        plant, n_a = self.plant, self.plant.model.n_a
        check_hold(hold)
        actuation = IDEAL_ACTUATION if actuation is None else actuation
        actuator = actuation.actuator if actuation.actuator.dynamic else None
        tic = time.perf_counter()
        h, x, U = self._start(grid, p0, v0, actuator)
        n_x = x.size
        if actuator is not None:
            x = np.r_[x, np.zeros(n_a)]
        stride = 2 * self.substeps
        for n in {min(hold, grid.size - 1 - k) for k in range(0, grid.size - 1, hold)}:
            self._step_function(n, h, actuator)
        setup = plant.build_s + time.perf_counter() - tic
        tic = time.perf_counter()
        xs = np.empty((x.size, grid.size))
        xs[:, 0] = x
        p, v = (
            np.array(c).ravel()
            for c in plant.model.full_coordinates(x[: n_x // 2], x[n_x // 2 : n_x])
        )
        schedule = CommandSchedule(grid.size - 1, n_a, actuation, float(grid[1] - grid[0]))
        for k in range(0, grid.size - 1, hold):
            a_now = x[n_x:] if actuator is not None else schedule.in_effect(k)
            command, compute = self._timed_forces(feedback, grid[k], p, v, U[:, k * stride], a_now)
            schedule.take(k, command, compute)
            for i, j, c in schedule.pieces(k, min(k + hold, grid.size - 1)):
                step = self._step_function(j - i, h, actuator)
                X, p_end, v_end = step(x, c, U[:, i * stride : j * stride + 1])
                xs[:, i + 1 : j + 1] = X
                x = X[:, -1]
            p, v = p_end.ravel(), v_end.ravel()
        wall = time.perf_counter() - tic
        if actuator is None:
            return self._finish(grid, xs, held_forces(schedule.commands), U, h, wall, setup)
        return self._finish(grid, xs[:n_x], xs[n_x:].T, U, h, wall, setup)

    def _start(
        self, grid: np.ndarray, p0, v0, actuator: Actuator | None = None
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """(h, x0, U): the step, the consistent start, the road inputs at every half step."""
        h = self._use_output_interval(float(grid[1] - grid[0]), actuator)
        x0, _ = self.plant.initial_state(p0, v0, float(grid[0]), np.zeros(self.plant.model.n_a))
        half_steps = grid[0] + 0.5 * h * np.arange(2 * self.substeps * (grid.size - 1) + 1)
        return h, x0, self.plant.road_numeric(half_steps).T

    def _finish(
        self,
        grid,
        xs,
        a_grid,
        U,
        h: float,
        wall: float,
        setup: float,
        signals=None,
        coordinates=None,
    ) -> SimulationResult:
        """The result of a run: states, the force at every output time, the road there."""
        steps = (grid.size - 1) * self.substeps
        stats = {"nsteps": steps, "nfevals": 4 * steps, "hlast": h, "qlast": 4}
        return self.plant.result(
            grid,
            xs,
            np.zeros((0, grid.size)),
            a_grid,
            [stats],
            wall,
            setup,
            U[:, :: 2 * self.substeps].T,
            signals,
            coordinates,
        )
