"""The closed-loop runner: any controller against the full nonlinear truck."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controllers.base import Controller
from suspension import SimulationResult, Simulator, TruckModel
from suspension.ride import RideScorecard, scorecard
from suspension.signals import signal_function


@dataclass
class ClosedLoopResult:
    """A closed-loop run: the time histories, the scorecard and the loop's bookkeeping."""

    controller: str
    result: SimulationResult
    scorecard: RideScorecard
    saturated_fraction: float      # share of samples with a force at the limit
    controller_time_s: float       # total time spent in the controller's update
    wall_s: float                  # the whole run
    events: list                   # samples where a controller fell back, and why
    solve_times: dict              # median / p95 / max solve time (s) of optimising controllers


def run_closed_loop(model: TruckModel, road, controller: Controller, t_end: float, *,
                    formulation: str = "ggl", force_limit: float = 30e3, dt_out: float = 0.002,
                    travel_limit: float = 0.1, skip: float = 0.0, rtol: float = 1e-5,
                    atol: float = 1e-7, **simulator_options) -> ClosedLoopResult:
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
    formulation : str
        Plant formulation (``"ggl"`` or ``"state-space"``; both are the
        nonlinear model).
    force_limit : float
        Actuator saturation (N).
    dt_out : float
        Output interval (s); must divide the sample time.
    travel_limit, skip : float
        Passed to :func:`suspension.ride.scorecard`.
    """
    if controller.model.actuators != model.actuators:
        raise ValueError(f"controller {controller.name!r} drives actuators "
                         f"{controller.model.actuators}, the plant has {model.actuators}")
    if not (np.isfinite(force_limit) and force_limit > 0):
        raise ValueError(f"force_limit must be a finite number > 0 N, got {force_limit!r}")
    hold = int(round(controller.sample_time / dt_out))
    if hold < 1 or abs(hold * dt_out - controller.sample_time) > 1e-9:
        raise ValueError(f"dt_out = {dt_out} s must divide the sample time "
                         f"{controller.sample_time} s")
    measure = signal_function(model, controller.measurements) if controller.measurements \
        else None
    counters = {"saturated": 0, "samples": 0, "time": 0.0}
    controller.reset()

    def feedback(t, p, v, a_prev):
        y = np.zeros(0)
        if measure is not None:
            u = road.wheel_inputs(np.array([t]))[0]
            y = np.array(measure(p, v, u, a_prev)).ravel()
        tic = time.perf_counter()
        a = np.asarray(controller.update(t, y), dtype=float).reshape(model.n_a)
        counters["time"] += time.perf_counter() - tic
        counters["samples"] += 1
        clipped = np.clip(a, -force_limit, force_limit)
        controller.applied(clipped)
        counters["saturated"] += int(np.any(clipped != a))
        return clipped

    sim = Simulator(model, road, formulation, rtol=rtol, atol=atol, **simulator_options)
    start = time.perf_counter()
    res = sim.run(t_end, dt_out=dt_out, feedback=feedback, hold=hold)
    wall = time.perf_counter() - start
    events = list(getattr(controller, "events", []))
    timing = controller.timing() if hasattr(controller, "timing") else {}
    solve = {k: timing[k] for k in ("median", "p95", "max") if k in timing}
    return ClosedLoopResult(controller.name, res, scorecard(res, travel_limit, skip),
                            counters["saturated"] / max(counters["samples"], 1),
                            counters["time"], wall, events, solve)
