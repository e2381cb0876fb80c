"""Closed-loop frequency responses of any design: on the linearised truck and measured on the
nonlinear one.

The input is a multisine road (:class:`~suspension.roads.multisine.MultisineRoad`:
lines on a common period, Schroeder phases, the rear wheel one wheelbase behind
the front) or, on the linearised truck, a multisine force at one actuator.
The outputs are those of MATLAB's active-suspension example, in physical
units: the W_k-weighted seat acceleration (m/s² per m of road), the rear and
front suspension travel (m/m) and dynamic tyre loads (N/m).  Each response
is the output's line at the input's frequency (its fundamental) divided by
the input's, from whole periods after the loop has settled.

Two routes give the same numbers where the truck is linear:

- :func:`linear_response` runs the design's own sampled controller — its
  ``update``, estimator, preview knowledge and all — against the truck
  linearised at rest, with the loop's latency and actuator lag, discretised
  exactly (zero-order hold on the commands, first-order hold on the road);
- :func:`measured_response` runs the same controller in the realistic closed
  loop on the nonlinear truck (:func:`~scenarios.loop.runner.run_closed_loop`),
  the way a test engineer would on a shaker rig.

Both run under :func:`quiet_conditions`: the loop as it is, but without
sensor noise, bias, preview drift or dropouts (a frequency response is no
property of the noise), and with the idealised preview sensor; the design is
told the conditions it is made for.  A rate limit or a saturation reached at
the amplitude asked for is not in the linear route: keep the amplitude small.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from controllers import Controller, make_controller
from scenarios.loop.runner import run_closed_loop
from scenarios.loop.settings import apply_settings
from suspension import TruckModel, defaults
from suspension.analysis.linearization import linearize
from suspension.hardware.conditions import REALISTIC, Conditions, check_conditions
from suspension.hardware.preview_sensor import PreviewSensor
from suspension.metrics import ISO2631Weighting
from suspension.roads.base import FlatRoad
from suspension.roads.multisine import MultisineRoad
from suspension.truck.signals import signals_at_rest
from suspension.validation import check_number

#: The responses' outputs: (key, the signal it is made of, label, unit per input unit).
OUTPUTS = (
    ("seat_acc_wk", "seat_acc", "seat acceleration, W_k-weighted", "m/s²"),
    ("travel_rear", "x13", "rear suspension travel", "m"),
    ("travel_front", "x23", "front suspension travel", "m"),
    ("tyre_load_rear", "tyre_force_rear", "rear dynamic tyre load", "N"),
    ("tyre_load_front", "tyre_force_front", "front dynamic tyre load", "N"),
)
_SIGNALS = tuple(signal for _, signal, _, _ in OUTPUTS)
#: Steps of the linear route per output interval.
_SUBSTEPS = 4
#: Settings that take the noise out of a loop (those its conditions have).
_QUIET_SENSORS = {"noise_scale": 0.0, "accelerometer_bias": 0.0}
_QUIET_PREVIEW = {
    "preview_mounting": "absolute",
    "preview_noise": 0.0,
    "preview_drift": 0.0,
    "preview_dropout": 0.0,
}


@dataclass
class FrequencyResponse:
    """Closed-loop responses of one controller from one input.

    Attributes
    ----------
    controller : str
    route : str
        ``"linear"`` (the linearised truck) or ``"measured"`` (the nonlinear one).
    input : str
        ``"road"`` (the road profile under the front wheel, the rear one a
        wheelbase behind) or ``"force 13"`` / ``"force 23"`` (N at that actuator).
    frequencies : ndarray
        The lines (Hz).
    responses : dict
        Output key (:data:`OUTPUTS`) -> complex response at each line, in the
        output's unit per metre of road (per newton of force).
    """

    controller: str
    route: str
    input: str
    frequencies: np.ndarray
    responses: dict[str, np.ndarray] = field(default_factory=dict)

    def magnitude(self, output: str) -> np.ndarray:
        """|H| of ``output`` at each line."""
        return np.abs(self.responses[output])

    def phase(self, output: str) -> np.ndarray:
        """The phase of H of ``output`` at each line (degrees), unwrapped along the lines
        from the first one's principal value."""
        return np.degrees(np.unwrap(np.angle(self.responses[output])))

    def records(self) -> list[dict]:
        """One row per output and line: controller, route, input, output, f_hz,
        magnitude, phase_deg, unit."""
        per = "m" if self.input == "road" else "N"
        units = {key: f"{unit}/{per}" for key, _, _, unit in OUTPUTS}
        return [
            {
                "controller": self.controller,
                "route": self.route,
                "input": self.input,
                "output": key,
                "f_hz": float(f),
                "magnitude": float(abs(h)),
                "phase_deg": float(np.degrees(np.angle(h))),
                "unit": units[key],
            }
            for key, h_all in self.responses.items()
            for f, h in zip(self.frequencies, h_all)
        ]


#: Highest line the analysis takes (Hz): the truck's modes lie below 20 Hz.
MAX_LINE_HZ = 50.0


def default_lines(
    f_min: float = 0.75, f_max: float = 20.0, n: int = 40, base: float = 0.25
) -> np.ndarray:
    """About ``n`` log-spaced lines in [f_min, f_max] Hz, each an odd multiple of ``base`` Hz.

    Odd multiples only: the sum or difference of two odd multiples is even, so
    the truck's second-order distortion (its springs' curvature) falls between
    the lines, not on them.  Lower ``base`` for a finer grid (and a longer
    period: 1/base s).
    """
    check_number("base", base, "Hz", low=0.0, open_low=True)
    check_number("f_min", f_min, "Hz", low=base)
    check_number("f_max", f_max, "Hz", low=f_min, open_low=True)
    if f_max > MAX_LINE_HZ:
        raise ValueError(f"f_max must be at most {MAX_LINE_HZ:g} Hz, got {f_max!r}")
    if not (isinstance(n, int) and 2 <= n <= 400):
        raise ValueError(f"n must be an integer from 2 to 400 lines, got {n!r}")
    # the odd multiples k = 2 i + 1 of base that lie in the band
    lo = math.ceil((f_min / base - 1) / 2 - 1e-9)
    hi = math.floor((f_max / base - 1) / 2 + 1e-9)
    if hi < lo:
        raise ValueError(
            f"no line lies between f_min = {f_min:g} and f_max = {f_max:g} Hz (the lines "
            f"are the odd multiples of base = {base:g} Hz): widen the band"
        )
    odd = 2 * np.arange(lo, hi + 1) + 1
    if odd.size <= n:
        return odd * base
    # n of them, log-spaced from the first to the last: as many log-spaced targets as
    # give n distinct lines (where lines are sparse several targets meet one line)
    for targets in range(n, 100 * n):
        nearest = np.round((np.geomspace(odd[0], odd[-1], targets) - 1) / 2).astype(int) - lo
        picked = np.unique(np.clip(nearest, 0, odd.size - 1))
        if picked.size >= n:
            break
    return odd[picked] * base


def quiet_conditions(conditions: Conditions = REALISTIC) -> Conditions:
    """``conditions`` without sensor noise, bias, preview drift or dropouts, with the
    idealised preview sensor (see the module docstring)."""
    quiet = {}
    if conditions.sensors is not None:
        quiet.update(_QUIET_SENSORS)
    if conditions.preview is not None:
        quiet.update(_QUIET_PREVIEW)
    return apply_settings(conditions, quiet)


def checked_lines(frequencies_hz) -> np.ndarray:
    """``frequencies_hz`` as an array, if at least one distinct finite line in
    (0, :data:`MAX_LINE_HZ`] Hz; else a ValueError naming the rule."""
    try:
        lines = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    except (TypeError, ValueError):
        lines = np.array([np.nan])
    if (
        lines.ndim != 1
        or not lines.size
        or not np.all(np.isfinite(lines))
        or np.any(lines <= 0)
        or np.any(lines > MAX_LINE_HZ)
        or np.unique(lines).size != lines.size
    ):
        raise ValueError(
            f"frequencies_hz must be one or more distinct lines in (0, {MAX_LINE_HZ:g}] Hz, "
            f"got {frequencies_hz!r}"
        )
    return lines


def _lines_period(lines: np.ndarray) -> float:
    """The common period (s) of the lines: 1 / their greatest common divisor (to 1 mHz)."""
    milli = np.round(np.asarray(lines) * 1000).astype(int)
    if np.any(np.abs(milli - np.asarray(lines) * 1000) > 1e-6):
        raise ValueError("frequencies_hz must be multiples of 1 mHz (a common period)")
    return 1000.0 / float(np.gcd.reduce(milli))


@dataclass(frozen=True)
class _Setup:
    """What both routes share: the truck, the road, the controller, the timing."""

    model: TruckModel
    road: MultisineRoad
    controller: object
    conditions: Conditions
    t_end: float
    window: float
    dt_out: float


def _setup(name, model, lines, amplitude, speed, conditions, periods, settle, flat=False) -> _Setup:
    """The loop of one response; ``flat``: a force input, the truck on a flat road
    (the design is made for that road: a previewing design reads no multisine)."""
    model = TruckModel() if model is None else model
    lines = np.asarray(lines, dtype=float)
    period = _lines_period(lines)
    check_number("amplitude", amplitude, "m", low=0.0, open_low=True)
    road = MultisineRoad(lines, amplitude, speed)
    quiet = quiet_conditions(conditions)
    # the design is told the loop it is made for; it runs in the quiet one
    driven = FlatRoad(speed) if flat else road
    controller = make_controller(
        name, model, driven, conditions=quiet, design_conditions=conditions
    )
    window = periods * period
    lead = road.ramp_length / speed + road.delay(model.wheelbase)
    # whole samples of the controller, so whole output intervals
    ts = controller.sample_time
    t_end = float(np.ceil((lead + max(settle, period) + window) / ts - 1e-9) * ts)
    return _Setup(
        model, road, controller, quiet, t_end, window, defaults.CLOSED_LOOP_OUTPUT_INTERVAL
    )


def _lines_of(t: np.ndarray, y: np.ndarray, lines: np.ndarray, window: float) -> np.ndarray:
    """Complex amplitude Y_i of y(t) = Re Σ Y_i e^{jω_i t} over the last ``window`` s."""
    n = int(round(window / (t[1] - t[0])))
    t, y = t[-n - 1 : -1], y[-n - 1 : -1]
    y = y - y.mean()
    basis = np.exp(-2j * np.pi * np.outer(lines, t))
    return 2.0 * basis @ y / n


def _responses(t, signals: dict[str, np.ndarray], lines, window, reference) -> dict:
    """Each output's lines divided by the input's (``reference``, complex per line)."""
    wk_num, wk_den = ISO2631Weighting("k").coefficients()
    s = 2j * np.pi * lines
    wk = np.polyval(wk_num, s) / np.polyval(wk_den, s)
    out = {}
    for key, signal, _, _ in OUTPUTS:
        h = _lines_of(t, signals[signal], lines, window) / reference
        out[key] = h * wk if key == "seat_acc_wk" else h
    return out


def measured_response(
    name: str,
    frequencies_hz: Sequence[float] | None = None,
    *,
    input: str = "road",
    amplitude: float | None = None,
    speed: float = 20.0,
    model: TruckModel | None = None,
    conditions: Conditions = REALISTIC,
    periods: int = 2,
    settle: float = 12.0,
) -> FrequencyResponse:
    """The responses of design ``name`` measured on the nonlinear closed loop.

    Parameters
    ----------
    name : str
        Any design (:func:`controllers.design_names`, or yours).
    frequencies_hz : sequence of float, optional
        The lines, multiples of a common base (default :func:`default_lines`).
    input : str
        ``"road"`` (a multisine road) or ``"force 13"`` / ``"force 23"`` (a
        multisine force added to that actuator's command, :func:`force_input`,
        on a flat road).
    amplitude : float, optional
        Each line's road height (m; default 0.2 mm: small, so that the truck,
        and the actuators' rate limit, stay linear) or force (N; default 100).
    speed : float
        Forward speed (m/s).
    conditions : Conditions
        The loop (realistic by default), made quiet (:func:`quiet_conditions`).
    periods : int
        Common periods of the lines the responses are taken over.
    settle : float
        Seconds the loop settles for first (at least one common period).
    """
    lines = default_lines() if frequencies_hz is None else np.asarray(frequencies_hz, float)
    model = TruckModel() if model is None else model
    source, amplitude = _checked_input(model, input, amplitude)
    road_amplitude = amplitude if source is None else 2e-4
    flat = source is not None
    setup = _setup(name, model, lines, road_amplitude, speed, conditions, periods, settle, flat)
    road, controller = setup.road, setup.controller
    if source is not None:
        road = FlatRoad(speed)
        controller = _Disturbed(controller, force_input(setup, source, amplitude))
    run = run_closed_loop(
        setup.model,
        road,
        controller,
        setup.t_end,
        conditions=setup.conditions,
        engine="fixed-step",
        dt_out=setup.dt_out,
        force_limit=defaults.FORCE_LIMIT,
    )
    t = run.result.t
    signals = dict(zip(_SIGNALS, run.result.signals(list(_SIGNALS)).T))
    reference = _reference(setup, source, amplitude)
    responses = _responses(t, signals, lines, setup.window, reference)
    return FrequencyResponse(setup.controller.name, "measured", input, lines, responses)


class _Disturbed(Controller):
    """A controller whose commands get ``disturbance(t)`` added; it is not told of it."""

    def __init__(self, inner: Controller, disturbance) -> None:
        super().__init__(inner.model, inner.measurements, inner.sample_time)
        self.inner, self.disturbance = inner, disturbance
        self.name, self.conditions = inner.name, inner.conditions
        self.road_knowledge = inner.road_knowledge
        self._last = np.zeros(inner.model.n_a)

    def reset(self) -> None:
        super().reset()
        self.inner.reset()
        # the run's record is the wrapped controller's: its fallbacks and update times
        self.events, self.solve_times = self.inner.events, self.inner.solve_times

    def timing(self) -> dict[str, float]:
        return self.inner.timing()

    def observe_road(self, reading) -> None:
        self.inner.observe_road(reading)

    def update(self, t, y):
        self._last = self.disturbance(float(t))
        return np.asarray(self.inner.update(t, y), dtype=float) + self._last

    def applied(self, forces) -> None:
        self.inner.applied(np.asarray(forces, dtype=float) - self._last)

    def estimate(self):
        return self.inner.estimate()


def linear_response(
    name: str,
    frequencies_hz: Sequence[float] | None = None,
    *,
    input: str = "road",
    amplitude: float | None = None,
    speed: float = 20.0,
    model: TruckModel | None = None,
    conditions: Conditions = REALISTIC,
    periods: int = 2,
    settle: float = 12.0,
) -> FrequencyResponse:
    """The responses of design ``name`` on the truck linearised at rest.

    The design's own sampled controller runs (as in the realistic loop: its
    measurements at each sample under the force held so far, its preview
    readings, its command after the latency, through the actuator lag)
    against the exact discretisation of the linear truck.  ``input`` is
    ``"road"`` or ``"force 13"`` / ``"force 23"`` (:func:`force_input`); the
    other arguments are those of :func:`measured_response`.
    """
    lines = default_lines() if frequencies_hz is None else np.asarray(frequencies_hz, float)
    model = TruckModel() if model is None else model
    source, amplitude = _checked_input(model, input, amplitude)
    road_amplitude = amplitude if source is None else 2e-4
    flat = source is not None
    setup = _setup(name, model, lines, road_amplitude, speed, conditions, periods, settle, flat)
    road = setup.road if source is None else FlatRoad(speed)
    disturbance = None if source is None else force_input(setup, source, amplitude)
    t, signals = _linear_loop(setup, road, disturbance)
    reference = _reference(setup, source, amplitude)
    responses = _responses(t, signals, lines, setup.window, reference)
    return FrequencyResponse(setup.controller.name, "linear", input, lines, responses)


def force_input(setup: _Setup, actuator: int, amplitude: float):
    """The force input: ``t -> forces`` (N) added to the commands at every sample,
    a multisine of ``amplitude`` N a line on one actuator, held over the sample.

    It passes through the loop's latency and actuator as the commands do, and
    the controller is not told of it (its ``applied`` forces are its own
    commands): an input disturbance at the actuator.  Its responses are the
    outputs' lines per the sampled multisine's (N).
    """
    lines, phases = setup.road.frequencies, setup.road.phases
    n_a = setup.model.n_a

    def forces(t: float) -> np.ndarray:
        out = np.zeros(n_a)
        out[actuator] = amplitude * float(np.sum(np.sin(2 * np.pi * lines * t + phases)))
        return out

    return forces


def _checked_input(model: TruckModel, input: str, amplitude):
    """(actuator index or None for the road, the amplitude), or a ValueError."""
    forces = [f"force {e}" for e in model.actuators]
    if input not in ("road", *forces):
        raise ValueError(f"input must be one of {['road', *forces]}, got {input!r}")
    if input == "road":
        return None, 2e-4 if amplitude is None else amplitude
    amplitude = 100.0 if amplitude is None else amplitude
    check_number("amplitude", amplitude, "N", low=0.0, open_low=True)
    return forces.index(input), amplitude


def _reference(setup: _Setup, source, amplitude: float) -> np.ndarray:
    """The input's complex amplitude at each line: the front wheel's road, or the force's."""
    if source is None:
        return setup.road.front_phasors()
    return -1j * amplitude * np.exp(1j * setup.road.phases)


def _linear_loop(setup: _Setup, road, disturbance=None):
    """The sampled loop on the linearised truck: times and each of :data:`OUTPUTS`' signals.

    ``disturbance(t)`` (N, per actuator), if given, is added to each sample's
    command without the controller being told (:func:`force_input`).
    """
    model, controller, conditions = setup.model, setup.controller, setup.conditions
    measured = list(controller.measurements)
    names = list(dict.fromkeys([*measured, *_SIGNALS]))
    lin = linearize(model, outputs=names, road_inputs=True)
    A, B, C, D = (np.asarray(m) for m in (lin.A, lin.B, lin.C, lin.D))
    n_a = model.n_a
    Ba, E, Da, F = B[:, :n_a], B[:, n_a:], D[:, :n_a], D[:, n_a:]
    actuation = conditions.actuation
    latency = 0.0 if actuation.ideal else actuation.latency
    tau = 0.0 if actuation.ideal else actuation.actuator.time_constant
    if tau > 0:  # the force a state: ḟ = (command − f)/τ
        n = A.shape[0]
        A = np.block([[A, Ba], [np.zeros((n_a, n)), -np.eye(n_a) / tau]])
        Bc = np.vstack([np.zeros((n, n_a)), np.eye(n_a) / tau])
        E = np.vstack([E, np.zeros((n_a, E.shape[1]))])
        C, Dc = np.hstack([C, Da]), np.zeros_like(Da)
    else:
        Bc, Dc = Ba, Da
    # the road's first-order hold errs by (ω h)²/12: a quarter of the output interval
    # keeps that below 2e-4 at 15 Hz
    h = setup.dt_out / _SUBSTEPS
    Phi, Gc, Ge, Lam = _hold_discretisation(A, Bc, E, h)
    grid = np.arange(int(round(setup.t_end / h)) + 1) * h
    d = road.wheel_inputs(grid, model.wheelbase)
    y_rest = signals_at_rest(model, measured)
    hold = int(round(controller.sample_time / h))
    delay = int(round(latency / h))
    rows = [names.index(m) for m in measured]
    out_rows = [names.index(s) for s in _SIGNALS]
    # as the closed-loop runner does: every controller is handed the readings
    preview = None if conditions.preview is None else PreviewSensor(road, conditions.preview, 0)
    controller.reset()
    x = np.zeros(A.shape[0])
    in_effect = np.zeros(n_a)  # the command acting on the truck (before its lag)
    pending: list[tuple[int, np.ndarray]] = []
    outputs = np.zeros((grid.size, len(out_rows)))
    for i, t in enumerate(grid):
        y = C @ x + Dc @ in_effect + F @ d[i]
        outputs[i] = y[out_rows]
        if i % hold == 0 and i < grid.size - 1:
            if preview is not None:
                controller.observe_road(preview.read(float(t)))
            command = np.asarray(controller.update(float(t), y_rest + y[rows]), dtype=float)
            controller.applied(command)
            if disturbance is not None:
                command = command + disturbance(float(t))
            pending.append((i + delay, command))
        while pending and pending[0][0] <= i:
            in_effect = pending.pop(0)[1]
        if i + 1 < grid.size:
            x = Phi @ x + Gc @ in_effect + Ge @ d[i] + Lam @ (d[i + 1] - d[i])
    return grid[::_SUBSTEPS], dict(zip(_SIGNALS, outputs[::_SUBSTEPS].T))


def _hold_discretisation(A, Bc, E, h: float):
    """Φ, Γ_c (zero-order hold on the command), Γ_e and Λ (first-order hold on E's inputs):
    x⁺ = Φ x + Γ_c c + Γ_e d + Λ (d⁺ − d), exact for a held c and a linear d (Van Loan)."""
    n, m, q = A.shape[0], Bc.shape[1], E.shape[1]
    size = n + m + 2 * q
    M = np.zeros((size, size))
    M[:n, :n], M[:n, n : n + m], M[:n, n + m : n + m + q] = A, Bc, E
    M[n + m : n + m + q, n + m + q :] = np.eye(q) / h
    X = expm(M * h)
    return X[:n, :n], X[:n, n : n + m], X[:n, n + m : n + m + q], X[:n, n + m + q :]


def frequency_analysis(
    names: Sequence[str],
    frequencies_hz: Sequence[float] | None = None,
    *,
    amplitude: float = 2e-4,
    force_amplitude: float = 100.0,
    speed: float = 20.0,
    model: TruckModel | None = None,
    conditions: Conditions = REALISTIC,
    measured: bool = True,
    progress: bool = True,
) -> list[FrequencyResponse]:
    """Every response of each design in ``names`` (the passive truck first, always).

    A linear design (:attr:`controllers.Design.linear`) gets its road and force
    responses on the linearised truck; with ``measured`` every design gets the
    same responses measured on the nonlinear loop.  ``amplitude`` is the road
    height of each line (m), ``force_amplitude`` the force of each line (N).
    """
    from tqdm.auto import tqdm

    from controllers import get_design
    from controllers.registry import name_list

    names = list(dict.fromkeys(["passive", *(get_design(n).name for n in name_list(names))]))
    lines = default_lines() if frequencies_hz is None else checked_lines(frequencies_hz)
    model = TruckModel() if model is None else model
    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    check_conditions(conditions)
    check_number("amplitude", amplitude, "m", low=0.0, open_low=True)
    check_number("force_amplitude", force_amplitude, "N", low=0.0, open_low=True)
    unanswered = [n for n in names if not measured and not get_design(n).linear]
    if unanswered:  # they were left out without a word
        raise ValueError(
            f"{unanswered} have no linear route (no linear law): measured=False would "
            "draw nothing for them; measure them, or leave them out"
        )
    inputs = ["road", *(f"force {e}" for e in model.actuators)]
    jobs = []
    for name in names:
        if get_design(name).linear:
            jobs += [(name, "linear", source) for source in inputs]
        if measured:
            jobs += [(name, "measured", source) for source in inputs]
    options = dict(speed=speed, model=model, conditions=conditions)
    out = []
    bar = tqdm(jobs, desc="frequency responses", unit="response", disable=not progress)
    for name, route, source in bar:
        bar.set_postfix_str(f"{name} {route} {source}")
        size = amplitude if source == "road" else force_amplitude
        respond = measured_response if route == "measured" else linear_response
        out.append(respond(name, lines, input=source, amplitude=size, **options))
    bar.close()
    return out


def agreement(responses: Sequence[FrequencyResponse], f_max: float = 15.0) -> dict[str, float]:
    """Per design with both routes: the largest |measured| / |linear| − 1 over every
    input and output, at the lines below ``f_max`` Hz."""
    linear = {(r.controller, r.input): r for r in responses if r.route == "linear"}
    out: dict[str, float] = {}
    for r in responses:
        ref = linear.get((r.controller, r.input))
        if r.route != "measured" or ref is None:
            continue
        below = r.frequencies < f_max
        worst = max(
            float(np.max(np.abs(r.magnitude(k)[below] / ref.magnitude(k)[below] - 1)))
            for k in r.responses
        )
        out[r.controller] = max(out.get(r.controller, 0.0), worst)
    return out


def static_wheel_loads(model: TruckModel) -> tuple[float, float]:
    """The rear and front tyre loads (N) of the truck at rest."""
    rear, front = signals_at_rest(model, ["tyre_load_rear", "tyre_load_front"])
    return float(rear), float(front)
