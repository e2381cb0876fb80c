"""The closed-loop runner: any controller against the full nonlinear truck."""

from __future__ import annotations

import time
import warnings
import weakref
from dataclasses import dataclass, field

import numpy as np

from controllers.design_range import OutsideDesignRangeWarning
from controllers.interface import Controller, ControllerEvent
from controllers.road_knowledge import MeasuredRoad
from scenarios.loop.compiled_route import compiled_law, run_engine, takes_readings
from scenarios.loop.feasibility import infeasibility
from scenarios.loop.interrupts import InterruptGuard
from suspension import SimulationError, SimulationResult, Simulator, TruckModel, defaults
from suspension.hardware.conditions import REALISTIC, Conditions, check_conditions
from suspension.hardware.preview_sensor import PreviewSensor, PreviewSpec
from suspension.hardware.sensors import SensorReader, SensorSet
from suspension.metrics import (
    ImplausibleResultWarning,
    RideScorecard,
    implausible,
    scorecard,
    static_load_implausible,
)
from suspension.roads import Road
from suspension.simulation.buffered_function import BufferedFunction
from suspension.simulation.engine import checked_forces, one_blas_thread
from suspension.simulation.simulator import (
    ENGINE_FORMULATIONS,
    output_grid,
    warn_if_the_road_ends,
    warn_if_the_road_is_finer,
)
from suspension.truck.signals import check_signals, signal_function
from suspension.truck.variation import NO_VARIATION
from suspension.validation import check_number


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
    solve_times: dict  # median / p95 / p99 / max update time (s), deadline misses (MPC)
    skip: float = 0.0  # seconds left out of the scores
    conditions: dict = field(default_factory=dict)  # mode, latency, actuator, sensors, preview
    estimation_error_rms: dict | None = None  # state -> RMS of estimate − truth over the scores
    infeasible: str | None = None  # why the run is no performance figure (None: it is one)
    #: a line for each part of the run no real truck could do (travel past the stops, a
    #: pulling tyre): each also warned as an ImplausibleResultWarning
    implausible: list[str] = field(default_factory=list)


class ControllerFailed(SimulationError):
    """A controller that raised in its ``update``: the run failed at that sample."""

    def __init__(self, controller: str, t: float, exc: Exception) -> None:
        reason = f"{type(exc).__name__}: {exc}"
        super().__init__("closed loop", float(t), reason)
        self.controller = controller
        # its own message: the controller raised, no integrator failed
        self.args = (f"controller {controller!r} raised at t = {t:g} s: {reason}",)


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
        check_number(name, value, "s", low=0.0, open_low=True)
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
            f"t_end = {t_end:g} s is not longer than the sample time of {who} "
            f"({sample_time:g} s): it would act only once"
        )
    return hold


#: States whose estimation error a run reports (when the controller estimates): the
#: velocities; absolute heights drift with the road and no sensor fixes them.
ESTIMATED_STATES = ("v1", "v2", "v3", "v4", "v9")


class _Loop:
    """The controller's side of one run: sense, decide, saturate, report back.

    With ``sensors`` the controller's measurements are noisy readings of
    them; with a ``preview`` sensor its readings reach the controller's road
    knowledge before every decision.  Nothing else of the plant reaches it.
    """

    def __init__(
        self,
        model: TruckModel,
        controller: Controller,
        force_limit: float,
        interrupt: InterruptGuard | None,
        sensors: SensorReader | None = None,
        preview: PreviewSensor | None = None,
        score_from: float = 0.0,
    ) -> None:
        self.model, self.controller = model, controller
        self.force_limit = force_limit
        self.interrupt = interrupt
        self.measure = (
            BufferedFunction(signal_function(model, controller.measurements))
            if controller.measurements
            else None
        )
        self.sensors, self.preview = sensors, preview
        self.score_from = score_from
        self.errors: dict[str, list[float]] = {}
        self.saturated = self.samples = 0
        self.time = 0.0

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray, u: np.ndarray, a_prev: np.ndarray):
        if self.interrupt is not None:
            self.interrupt.check()  # a safe point: between integrator calls
        y = np.zeros(0)
        if self.measure is not None:
            y = self.measure(p, v, u, a_prev)[0].ravel()
            if self.sensors is not None:
                y = self.sensors(y)
        tic = time.perf_counter()
        if self.preview is not None:
            self.controller.observe_road(self.preview.read(t, p, model=self.model))
        try:
            raw = self.controller.update(t, y)
        except Exception as exc:  # a controller's own bug: a failed run, said in one line
            raise ControllerFailed(self.controller.name, t, exc) from exc
        self.time += time.perf_counter() - tic
        self._record_estimate(t, p, v)
        a = checked_forces(raw, self.model.n_a, t, f"controller {self.controller.name!r}")
        self.samples += 1
        clipped = np.clip(a, -self.force_limit, self.force_limit)
        self.controller.applied(clipped)
        self.saturated += int(np.any(clipped != a))
        return clipped

    def _record_estimate(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        estimate = self.controller.estimate()
        if estimate is None or t < self.score_from:
            return
        for name in ESTIMATED_STATES:
            if name in estimate:
                i = int(name[1:]) - 1
                truth = p[i] if name[0] == "p" else v[i]
                self.errors.setdefault(name, []).append(estimate[name] - truth)

    def take_estimates(self, estimates: dict | None, result: SimulationResult, hold: int) -> None:
        """The estimation errors of a compiled run: its estimates at every sample."""
        if not estimates:
            return
        at = np.arange(0, result.t.size - 1, hold)
        scored = result.t[at] >= self.score_from
        for name in ESTIMATED_STATES:
            if name in estimates:
                i = int(name[1:]) - 1
                truth = (result.p if name[0] == "p" else result.v)[at, i]
                self.errors[name] = list((estimates[name] - truth)[scored])

    def estimation_error_rms(self) -> dict[str, float] | None:
        if not self.errors:
            return None
        return {k: float(np.sqrt(np.mean(np.square(e)))) for k, e in self.errors.items()}


def run_closed_loop(
    model: TruckModel,
    road: Road,
    controller: Controller,
    t_end: float,
    *,
    conditions: Conditions | None = None,
    seed: int = 0,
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
        Anything implementing :class:`controllers.interface.Controller`.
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
        Passed to :func:`suspension.metrics.scorecard`.
    skip : float or None
        Seconds left out of the scores; default the toolkit's scoring window
        (:func:`suspension.defaults.scoring_skip`), as on the command line.
    engine : str
        Plant engine for the sampled loop (see :data:`suspension.ENGINES`):
        ``"adaptive"`` (SUNDIALS restarted every sample, the reference) or
        ``"fixed-step"`` (RK4, compiled per sample, many times faster).
    interrupt : InterruptGuard, optional
        Looked at once per sample: a Ctrl-C stops the run there.
    conditions : Conditions, optional
        What stands between the controller and the truck: sensors, preview
        sensor, actuation and the plant's tyre law.  Default: the conditions
        the controller was designed for (:func:`controllers.make_controller`
        records them), else :data:`~suspension.hardware.REALISTIC`.  A
        controller designed for other conditions is refused.
    seed : int
        Seed of the sensor and preview noise.

    Notes
    -----
    ``model`` is the truck the controller was designed for; the plant is that
    truck as the conditions make it (:func:`plant_for`): their tyre law, and
    their ``plant`` variation (parameter errors, another payload), which the
    design was not told.  A plant outside the range the design declares
    (:class:`~controllers.design_range.DesignRange`) is warned about
    (:class:`~controllers.design_range.OutsideDesignRangeWarning`) and named in
    the result's ``conditions["outside_design_range"]``.
    """
    conditions = _checked_conditions(controller, conditions)
    sensors, preview = conditions.sensors, conditions.preview
    _check_controller(model, road, controller, force_limit)
    check_number("travel_limit", travel_limit, "m", low=0.0, open_low=True)
    designed = model
    model = plant_for(model, conditions)
    outside = _warn_outside_design_range(controller, model)
    hold = samples_per_period(
        t_end, controller.sample_time, dt_out, who=f"controller {controller.name!r}"
    )
    skip = defaults.scoring_skip(t_end, skip)
    actuation = conditions.actuation
    actuation.delay_intervals(dt_out)  # refuses a latency off the output grid
    reader = _sensor_reader(controller, sensors, seed)
    previewer = _preview_sensor(controller, road, preview, seed)
    controller.reset()
    loop = _Loop(model, controller, force_limit, interrupt, reader, previewer, skip)
    formulation = formulation or ENGINE_FORMULATIONS.get(engine, defaults.CLOSED_LOOP_FORMULATION)
    sim = Simulator(
        model, road, formulation, rtol=rtol, atol=atol, engine=engine, **simulator_options
    )
    grid = output_grid(0.0, t_end, dt_out)
    _check_rate(controller, conditions)  # once every setting of the run is known good
    warn_if_the_road_ends(road, t_end)
    warn_if_the_road_is_finer(road, dt_out)
    # a linear law's compiled loop is built (or loaded) as the simulator is: before the clock
    law = compiled_law(sim.engine, controller, loop, actuation, grid, hold)
    start = time.perf_counter()
    with one_blas_thread():  # the same numbers in a notebook and in a Dask worker
        res, saturated = run_engine(sim.engine, grid, hold, loop, force_limit, actuation, law)
    wall = time.perf_counter() - start
    card = scorecard(res, travel_limit, skip)
    errors = loop.estimation_error_rms()
    findings = static_load_implausible(res.model) + implausible(
        (card.travel_peak_rear, card.travel_peak_front),
        (card.tyre_load_min_rear, card.tyre_load_min_front),
        card.travel_limit,
        res.model.end_stops,
    )
    for line in findings:  # as simulate() does: a Python caller is told too
        warnings.warn(f"{controller.name}: {line}", ImplausibleResultWarning, stacklevel=2)
    return ClosedLoopResult(
        controller.name,
        res,
        card,
        saturated,
        loop.time,
        wall,
        list(controller.events),
        controller.timing(),
        skip,
        run_conditions(model, controller, conditions, designed, outside),
        errors,
        infeasibility(card, saturated, errors),
        findings,
    )


def check_road(road: Road) -> None:
    """Refuse a run's road that is not a :class:`~suspension.roads.Road`: None would
    drive a flat road without a word."""
    if not isinstance(road, Road):
        raise TypeError(
            f"road must be a suspension.roads.Road (FlatRoad() for none), got {type(road).__name__}"
        )


def _check_controller(
    model: TruckModel, road: Road, controller: Controller, force_limit: float
) -> None:
    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    check_road(road)
    if not isinstance(controller, Controller):
        raise TypeError(
            f"controller must be a controllers.Controller, got {type(controller).__name__}"
        )
    if controller.measurements:  # unknown or repeated signals, named with the controller
        try:
            check_signals(model, controller.measurements)
        except ValueError as exc:
            raise ValueError(f"controller {controller.name!r}: measurements: {exc}") from None
    if controller.model.actuators != model.actuators:
        raise ValueError(
            f"controller {controller.name!r} drives actuators "
            f"{controller.model.actuators}, the plant has {model.actuators}"
        )
    check_number("force_limit", force_limit, "N", low=0.0, open_low=True)


def _check_rate(controller: Controller, conditions: Conditions) -> None:
    """A controller made by hand runs at the conditions' rate, unless the run asks for its own.

    (One made by :func:`~controllers.make_controller` runs at the rate it was
    designed for: the conditions', or the one its caller asked for.)
    """
    rate = conditions.sample_time
    if controller.conditions is not None or rate is None:
        return
    if abs(controller.sample_time - rate) > 1e-9 * rate:
        raise ValueError(
            f"controller {controller.name!r} samples every {controller.sample_time:g} s; these "
            f"conditions run every controller every {rate:g} s ({1 / rate:g} Hz): make it with "
            f"sample_time={rate:g}, or ask for its own rate with "
            "conditions=conditions.replace(sample_time=None)"
        )


def _sensor_reader(controller: Controller, sensors: SensorSet | None, seed: int):
    if sensors is None:  # (Conditions has checked its type)
        return None
    try:
        sensors.check(controller.measurements, f"controller {controller.name!r}")
    except ValueError as exc:
        hint = "" if controller.conditions else "; run it with conditions=IDEAL"
        raise ValueError(f"{exc}{hint}") from None
    return sensors.reader(controller.measurements, seed)


def _preview_sensor(controller: Controller, road: Road, preview: PreviewSpec | None, seed: int):
    if preview is None:
        if isinstance(controller.road_knowledge, MeasuredRoad):
            raise ValueError(
                f"controller {controller.name!r} knows the road only from a preview sensor; "
                "run it under conditions that have one (REALISTIC, or "
                "conditions.replace(preview=PreviewSpec(...)))"
            )
        return None
    if controller.road_knowledge is None and not takes_readings(controller):
        return None  # nobody reads it: the run is the same without it, and faster
    return PreviewSensor(road, preview, seed)


def run_conditions(
    model: TruckModel,
    controller: Controller,
    conditions: Conditions,
    designed: TruckModel | None = None,
    outside: list[str] | None = None,
) -> dict:
    """What the controller knew and what stood between it and the truck, for reports.

    ``model`` is the plant, ``designed`` the truck the design was made for
    (default the plant), ``outside`` how the plant lies outside the design's
    declared range.
    """
    designed = model if designed is None else designed
    knowledge = controller.road_knowledge
    actuation = conditions.actuation
    if knowledge is None:
        preview_m = 0.0
    elif isinstance(knowledge, MeasuredRoad):
        preview_m = knowledge.look_ahead
    else:
        preview_m = None  # exact knowledge of the whole road (ideal)
    return {
        "mode": conditions.mode,
        "latency_s": None if actuation.measured_latency else actuation.latency,
        "actuator_bandwidth_hz": actuation.actuator.bandwidth_hz,
        "tyre_contact": model.tyre_contact,
        "end_stops": model.end_stops is not None,
        "sensors": list(controller.measurements) if conditions.sensors is not None else None,
        "estimator": controller.estimator_name,
        "preview_m": preview_m,
        "preview_mounting": None if conditions.preview is None else conditions.preview.mounting,
        # the MPC's: how its update ran and the deadline it was held to (None: not enforced)
        "backend": getattr(controller, "backend", None),
        "deadline_s": getattr(controller, "deadline", None),
        "deadline_clock": getattr(controller, "deadline_clock", None),
        # what the design was told, where that was not the truth (make_controller's
        # design_conditions, the conditions' assumptions); None: the truth
        "designed_for": _told(controller, conditions),
        # the road class of the designs' road model (None: the run road's)
        "design_road_class": conditions.assumed.road_class,
        # the truck the design was made for and how the plant differed from it
        "design_payload_kg": controller.model.parameters.m7,
        "plant_payload_kg": model.parameters.m7,
        "plant_errors": dict(conditions.plant.errors) or None,
        "parameters_differ": model.parameters != designed.parameters,
        "outside_design_range": outside or None,
    }


def _told(controller: Controller, conditions: Conditions) -> dict | None:
    told = controller.design_conditions
    truth = conditions.replace(plant=NO_VARIATION)
    if told is None or told == truth:
        return None
    return {
        "mode": told.mode,
        "latency_s": told.actuation.latency,
        "actuator_bandwidth_hz": told.actuation.actuator.bandwidth_hz,
        "road_class": told.assumed.road_class,
        "speed_m_s": told.assumed.speed,
    }


def _warn_outside_design_range(controller: Controller, plant: TruckModel) -> list[str]:
    """How ``plant`` lies outside ``controller``'s declared range; each line warned once."""
    declared = controller.design_range
    if declared is None:
        return []
    found = declared.violations(plant.parameters)
    for line in found:
        warnings.warn(
            f"controller {controller.name!r}: {line}: its scores are outside what it was "
            "designed for",
            OutsideDesignRangeWarning,
            stacklevel=3,
        )
    return found


#: The plant of each design model under other conditions: {model: {(law, variation): plant}}.
_PLANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def plant_for(model: TruckModel, conditions: Conditions | str) -> TruckModel:
    """The plant a closed loop under ``conditions`` runs for the designed truck ``model``.

    ``model`` with the conditions' tyre law, end stops and ``plant``
    variation (the same model if that changes nothing); a tyre law by name
    is that law with no variation and ``model``'s own stops.  Built once per model and
    conditions, so the engines' compiled functions, kept per plant, are
    built once too.
    """
    if isinstance(conditions, str):
        tyre_contact, variation, stops = conditions, NO_VARIATION, model.end_stops
    else:
        tyre_contact, variation = conditions.tyre_contact, conditions.plant
        stops = conditions.end_stops
    if model.tyre_contact == tyre_contact and variation.none and model.end_stops == stops:
        return model
    plants = _PLANTS.setdefault(model, {})
    key = (tyre_contact, variation, stops)
    if key not in plants:
        plants[key] = TruckModel(
            variation.apply(model.parameters),
            model.actuators,
            model.f11_arm,
            tyre_contact,
            end_stops=stops,
        )
    return plants[key]


def _checked_conditions(controller: Controller, conditions: Conditions | None) -> Conditions:
    """The conditions of the run: the given ones, checked against the controller's design."""
    designed = getattr(controller, "conditions", None)
    if conditions is None:
        return designed if designed is not None else REALISTIC
    check_conditions(conditions)
    # the plant's variation is no part of what a design is told: a design runs on any
    if designed is not None and designed.told() != conditions.told():
        raise ValueError(
            f"controller {controller.name!r} was designed for {designed.mode} conditions "
            f"and cannot run under other ({conditions.mode}) ones: design it for these "
            "conditions (make_controller(..., conditions=...)) or run it under its own "
            "(conditions=controller.conditions)"
        )
    return conditions
