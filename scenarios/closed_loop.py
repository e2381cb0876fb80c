"""The closed-loop runner: any controller against the full nonlinear truck."""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numpy as np

from controllers.base import Controller, ControllerEvent
from suspension import SimulationResult, Simulator, TruckModel, defaults
from suspension.buffered import BufferedFunction
from suspension.ride import RideScorecard, scorecard
from suspension.roads import Road
from suspension.sampled import checked_forces
from suspension.signals import signal_function
from suspension.simulation import ENGINE_FORMULATIONS, output_grid, warn_if_the_road_ends

from .interrupts import InterruptGuard


@dataclass
class ClosedLoopResult:
    """A closed-loop run: the time histories, the scorecard and the loop's bookkeeping."""

    controller: str
    result: SimulationResult
    scorecard: RideScorecard
    saturated_fraction: float  # share of samples with a force at the limit
    controller_time_s: float  # total time spent in the controller's update
    wall_s: float  # the whole run
    events: list[ControllerEvent]  # samples where the controller fell back, and why
    solve_times: dict  # median / p95 / max solve time (s) of optimising controllers
    skip: float = 0.0  # seconds left out of the scores


def samples_per_period(
    t_end: float,
    sample_time: float,
    dt_out: float = defaults.CLOSED_LOOP_OUTPUT_INTERVAL,
    who: str = "the controller",
) -> int:
    """Output intervals per controller sample, checking that a closed loop makes sense.

    Raises ValueError naming ``t_end``, ``sample_time`` or ``dt_out`` when the
    run is not a finite positive duration within the output-point limit, the
    output interval does not divide the sample time, or the controller would
    act only once in the run.
    """
    for name, value in (("t_end", t_end), ("sample_time", sample_time), ("dt_out", dt_out)):
        if not (
            isinstance(value, numbers.Real)
            and not isinstance(value, bool)
            and math.isfinite(value)
            and value > 0
        ):
            raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}")
    if t_end / dt_out + 1 > defaults.MAX_OUTPUT_POINTS:
        raise ValueError(
            f"t_end = {t_end:g} s at dt_out = {dt_out:g} s would make more than "
            f"the {defaults.MAX_OUTPUT_POINTS:.0e} output points a run may hold "
            f"(at most {defaults.MAX_OUTPUT_POINTS * dt_out:g} s)"
        )
    hold = int(round(sample_time / dt_out))
    if hold < 1 or abs(hold * dt_out - sample_time) > 1e-9:
        raise ValueError(
            f"sample_time = {sample_time:g} s must be a whole multiple of the "
            f"output interval dt_out = {dt_out:g} s (e.g. {2 * dt_out:g} or {5 * dt_out:g} s; or "
            "pass a dt_out that divides it)"
        )
    intervals = t_end / dt_out
    if abs(intervals - round(intervals)) > 1e-6 * max(intervals, 1.0):
        # a grid that does not fit would be stretched, and the controller sampled off beat
        raise ValueError(
            f"t_end = {t_end:g} s must be a whole number of dt_out = {dt_out:g} s output intervals"
        )
    if sample_time >= t_end:
        raise ValueError(
            f"sample_time = {sample_time:g} s of {who} is not shorter than the "
            f"t_end = {t_end:g} s run: it would act only once"
        )
    return hold


class _Loop:
    """The controller's side of one run: measure, decide, saturate, report back."""

    def __init__(
        self,
        model: TruckModel,
        road: Road,
        controller: Controller,
        force_limit: float,
        interrupt: InterruptGuard | None,
    ) -> None:
        self.model, self.road, self.controller = model, road, controller
        self.force_limit = force_limit
        self.interrupt = interrupt
        self.measure = (
            BufferedFunction(signal_function(model, controller.measurements))
            if controller.measurements
            else None
        )
        self.saturated = self.samples = 0
        self.time = 0.0

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray, u: np.ndarray, a_prev: np.ndarray):
        if self.interrupt is not None:
            self.interrupt.check()  # a safe point: between integrator calls
        y = np.zeros(0)
        if self.measure is not None:
            y = self.measure(p, v, u, a_prev)[0].ravel()
        tic = time.perf_counter()
        raw = self.controller.update(t, y)
        self.time += time.perf_counter() - tic
        a = checked_forces(raw, self.model.n_a, t, f"controller {self.controller.name!r}")
        self.samples += 1
        clipped = np.clip(a, -self.force_limit, self.force_limit)
        self.controller.applied(clipped)
        self.saturated += int(np.any(clipped != a))
        return clipped


def _run_engine(engine, grid, hold: int, controller: Controller, loop: _Loop, force_limit: float):
    """(result, saturated share): compiled when the engine and the controller allow it."""
    law = controller.linear_form() if engine.compiles_linear_loops else None
    if law is not None and (grid.size - 1) % hold == 0:
        # the whole loop in compiled code: the same law, no Python per sample
        return engine.run_linear(grid, hold, law, force_limit)
    res = engine.run(grid, hold, loop)
    return res, loop.saturated / max(loop.samples, 1)


def run_closed_loop(
    model: TruckModel,
    road: Road,
    controller: Controller,
    t_end: float,
    *,
    formulation: str | None = None,
    force_limit: float = defaults.FORCE_LIMIT,
    dt_out: float = defaults.CLOSED_LOOP_OUTPUT_INTERVAL,
    travel_limit: float = defaults.TRAVEL_LIMIT,
    skip: float | None = None,
    rtol: float = defaults.CLOSED_LOOP_RTOL,
    atol: float = defaults.CLOSED_LOOP_ATOL,
    engine: str = "adaptive",
    interrupt: InterruptGuard | None = None,
    **simulator_options,
) -> ClosedLoopResult:
    """Simulate ``controller`` on the nonlinear truck driven by ``road``.

    The plant is the full nonlinear model (the stabilised DAE by default,
    never a linearisation); the controller is sampled every
    ``controller.sample_time`` seconds and its forces, clipped to
    ±``force_limit``, are held in between.

    Parameters
    ----------
    model : TruckModel
        The plant; its actuators must be those the controller was made for.
    road : Road
        Road profile and speed.
    controller : Controller
        Anything implementing :class:`controllers.base.Controller`.
    t_end : float
        Duration (s).
    formulation : str or None
        Plant formulation (``"ggl"`` or ``"state-space"``; both are the
        nonlinear model); default the engine's (GGL for the adaptive engine,
        the state space for the fixed-step one).
    force_limit : float
        Actuator saturation (N).
    dt_out : float
        Output interval (s); must divide the sample time.
    travel_limit : float
        Passed to :func:`suspension.ride.scorecard`.
    skip : float or None
        Seconds left out of the scores; default the toolkit's scoring window
        (:func:`suspension.defaults.scoring_skip`), as on the command line.
    engine : str
        Plant engine for the sampled loop (see :data:`suspension.ENGINES`):
        ``"adaptive"`` (SUNDIALS restarted every sample, the reference) or
        ``"fixed-step"`` (RK4, compiled per sample, many times faster).
    interrupt : InterruptGuard, optional
        Looked at once per sample: a Ctrl-C stops the run there.
    """
    if not isinstance(controller, Controller):
        raise TypeError(
            f"controller must be a controllers.Controller, got {type(controller).__name__}"
        )
    if controller.model.actuators != model.actuators:
        raise ValueError(
            f"controller {controller.name!r} drives actuators "
            f"{controller.model.actuators}, the plant has {model.actuators}"
        )
    if not (np.isfinite(force_limit) and force_limit > 0):
        raise ValueError(f"force_limit must be a finite number > 0 N, got {force_limit!r}")
    hold = samples_per_period(
        t_end, controller.sample_time, dt_out, who=f"controller {controller.name!r}"
    )
    skip = defaults.scoring_skip(t_end, skip)
    controller.reset()
    loop = _Loop(model, road, controller, force_limit, interrupt)
    if formulation is None:
        formulation = ENGINE_FORMULATIONS.get(engine, defaults.CLOSED_LOOP_FORMULATION)
    sim = Simulator(
        model, road, formulation, rtol=rtol, atol=atol, engine=engine, **simulator_options
    )
    grid = output_grid(0.0, t_end, dt_out)
    warn_if_the_road_ends(road, t_end)
    start = time.perf_counter()
    res, saturated = _run_engine(sim.engine, grid, hold, controller, loop, force_limit)
    wall = time.perf_counter() - start
    return ClosedLoopResult(
        controller.name,
        res,
        scorecard(res, travel_limit, skip),
        saturated,
        loop.time,
        wall,
        list(controller.events),
        controller.timing(),
        skip,
    )
