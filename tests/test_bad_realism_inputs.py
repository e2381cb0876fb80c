"""Bad and edge inputs of the realism API (issue 10), and the good behaviour around them.

Tables in the style of ``tests/test_bad_inputs.py``, each a list of ``pytest.param``
rows with a readable id:

* ``API_CASES``: ``(callable, exception type, fragments)``: actuators, latency, sensors,
  the preview sensor, road knowledge, equal-effort tuning and the closed loop under
  them.  The message must name the parameter (and its allowed range or the value).
* ``CLI_CASES``: ``(argv, fragments)`` for ``compare``'s realism flags (``--seed``,
  ``--equal-effort``, ``--ideal``): exit status 2 and one error line on stderr, without
  a traceback, within ``FAST`` seconds.

``fragments`` is a string or a tuple of strings that must all appear in the message.
Then tests of good behaviour that could be wrong: the σ of a noise density, exact
readings with ``noise_scale = 0``, reproducible noise, latency in whole output
intervals (measured latency rounded up), a preview sensor that reports every point of
the road once, at its resolution, and road knowledge held flat beyond its reach.

Problems found in modules outside this test's scope are pinned as strict xfails at the
end: they pass the day those modules are fixed, and must then lose their mark.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import pytest
from cli_run import error_lines, run_cli

from controllers import make_controller
from controllers.road_knowledge import ExactRoad, MeasuredRoad
from scenarios.experiments.equal_effort import tune_effort
from scenarios.loop import Conditions, conditions_for
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, roads
from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation, Actuator
from suspension.hardware.preview_sensor import PreviewReading, PreviewSensor, PreviewSpec
from suspension.hardware.sensors import KNOWN_SIGNALS, SENSOR_CATALOGUE, Sensor, SensorSet

#: Seconds within which a bad input must be refused (no long computation first).
FAST = 5.0
INF, NAN = math.inf, math.nan
DT_OUT = 0.002  # the closed loop's output interval


@functools.cache
def _model() -> TruckModel:
    return TruckModel()


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _fragments(fragments) -> tuple[str, ...]:
    return (fragments,) if isinstance(fragments, str) else tuple(fragments)


def _conditions(sensors=None, preview_m=None, actuation=None, preview=None) -> Conditions:
    """The conditions the old realism keywords meant: ideal but for what is given.

    ``preview_m`` is a preview sensor of that range (``preview`` one given
    whole); the tyres are ``TruckModel()``'s own two-way linear ones, and
    every design keeps its own sample time (the calls here pass 0.02 s).
    """
    if preview_m is not None:
        preview = PreviewSpec(look_ahead=preview_m)
    return Conditions(
        sensors=sensors,
        preview=preview,
        actuation=IDEAL_ACTUATION if actuation is None else actuation,
        tyre_contact="linear",
        sample_time=None,
    )


def _design(name: str, **realism):
    """``name`` designed at 0.02 s for the flat road under ``_conditions(**realism)``."""
    conditions = _conditions(**realism)
    return make_controller(name, _model(), _flat(), conditions=conditions, sample_time=0.02)


class _loop:
    """A call that designs ``name`` (with sensors and a 10 m preview sensor by default)
    and runs it for 0.1 s under the same conditions.

    ``run`` (fields of :func:`_conditions`) runs it under other conditions: the
    controller is then unstamped, as one made by hand is, so that the runner's
    own checks of those conditions refuse it (a stamped one is refused for the
    mismatch first).  ``options`` go to ``run_closed_loop``.

    :meth:`design` builds the controller ahead of the timed refusal (an MPC's
    first design compiles its QP assembly); a design that fails is left to
    the call.
    """

    def __init__(
        self, name: str = "lqr", *, design: dict | None = None, run: dict | None = None, **options
    ) -> None:
        self.name, self.run, self.options = name, run, options
        self.realism = {"sensors": SensorSet(), "preview_m": 10.0} if design is None else design
        self.controller = None

    def design(self) -> None:
        try:
            self.controller = _design(self.name, **self.realism)
        except Exception:  # refused at design: the timed call shows it
            self.controller = None

    def __call__(self):
        c = self.controller
        if c is None:
            c = _design(self.name, **self.realism)
        conditions = c.conditions
        if self.run is not None:
            conditions = _conditions(**self.run)
            c.designed_as(c.name, None)  # as if made by hand: runs under any conditions
        return run_closed_loop(
            _model(), _flat(), c, 0.1, engine="fixed-step", conditions=conditions, **self.options
        )


def _tune(name="lqr", target=2000.0, **kwargs):
    kwargs.setdefault("road", _flat())
    return lambda: tune_effort(name, target, t_end=0.1, engine="fixed-step", **kwargs)


_SMALL = [Sensor("seat_acc", 0.1)]

# --------------------------------------------------------------------------------------
# (a) the Python API: (callable, exception type, fragments)
# --------------------------------------------------------------------------------------
API_CASES = [
    # the actuator
    pytest.param(lambda: Actuator(0.0), ValueError, ("bandwidth_hz", "> 0"), id="bandwidth-0"),
    pytest.param(lambda: Actuator(-10.0), ValueError, "bandwidth_hz", id="bandwidth-negative"),
    pytest.param(lambda: Actuator(NAN), ValueError, "bandwidth_hz", id="bandwidth-nan"),
    pytest.param(lambda: Actuator(INF), ValueError, "bandwidth_hz", id="bandwidth-inf"),
    pytest.param(lambda: Actuator(True), ValueError, "bandwidth_hz", id="bandwidth-bool"),
    pytest.param(lambda: Actuator("10"), ValueError, "bandwidth_hz", id="bandwidth-string"),
    pytest.param(lambda: Actuator(10.0, 0.0), ValueError, "rate_limit", id="rate-limit-0"),
    pytest.param(lambda: Actuator(10.0, NAN), ValueError, "rate_limit", id="rate-limit-nan"),
    pytest.param(
        lambda: Actuator(None, 1e6),
        ValueError,
        ("rate_limit", "bandwidth_hz"),
        id="rate-limit-on-an-ideal-force-source",
    ),
    # latency
    pytest.param(lambda: Actuation(latency=-0.01), ValueError, ("latency", ">= 0"), id="lat-neg"),
    pytest.param(lambda: Actuation(latency=NAN), ValueError, "latency", id="latency-nan"),
    pytest.param(lambda: Actuation(latency=INF), ValueError, "latency", id="latency-inf"),
    pytest.param(lambda: Actuation(latency=True), ValueError, "latency", id="latency-bool"),
    pytest.param(lambda: Actuation(latency=None), ValueError, "latency", id="latency-none"),
    pytest.param(lambda: Actuation(actuator=None), TypeError, "actuator", id="actuator-none"),
    pytest.param(
        lambda: Actuation(measured_latency=1), ValueError, "measured_latency", id="measured-int"
    ),
    pytest.param(
        lambda: Actuation(latency=0.003).delay_intervals(DT_OUT),
        ValueError,
        ("latency = 0.003", "dt_out = 0.002", "0.004"),
        id="latency-off-the-output-grid",
    ),
    pytest.param(
        lambda: Actuation().delay_intervals(0.0), ValueError, ("dt_out", "> 0"), id="dt-out-0"
    ),
    pytest.param(lambda: Actuation().delay_intervals(NAN), ValueError, "dt_out", id="dt-out-nan"),
    pytest.param(
        lambda: Actuation(measured_latency=True).delay_intervals(DT_OUT, -1e-3),
        ValueError,
        ("compute_time", ">= 0"),
        id="compute-time-negative",
    ),
    pytest.param(
        lambda: Actuation(measured_latency=True).delay_intervals(DT_OUT, INF),
        ValueError,
        "compute_time",
        id="compute-time-inf",
    ),
    # sensors
    pytest.param(lambda: Sensor("seat_acc", -0.1), ValueError, ("noise", ">= 0"), id="noise-neg"),
    pytest.param(lambda: Sensor("seat_acc", NAN), ValueError, "noise", id="noise-nan"),
    pytest.param(lambda: Sensor("seat_acc", True), ValueError, "noise", id="noise-bool"),
    pytest.param(lambda: Sensor("seat_acc", "0.1"), ValueError, "noise", id="noise-string"),
    pytest.param(lambda: Sensor("seat_acc", 0.1, INF), ValueError, "bias", id="bias-inf"),
    pytest.param(lambda: Sensor("", 0.1), ValueError, "signal", id="signal-empty"),
    pytest.param(lambda: Sensor(3, 0.1), ValueError, "signal", id="signal-number"),
    pytest.param(lambda: Sensor("nosuch", 0.1), ValueError, "'nosuch'", id="signal-unknown"),
    pytest.param(
        lambda: Sensor("seat_accel", 0.1),
        ValueError,
        ("'seat_accel'", "did you mean", "'seat_acc'"),
        id="signal-typo-suggests-the-name",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", -1.0, 0.01),
        ValueError,
        ("density", ">= 0"),
        id="density-negative",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, 0.0),
        ValueError,
        ("sample_time", "> 0"),
        id="density-sample-time-0",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, NAN),
        ValueError,
        ("sample_time", "> 0"),
        id="density-sample-time-nan",
    ),
    pytest.param(
        lambda: Sensor.from_density("seat_acc", 0.01, True),
        ValueError,
        "sample_time",
        id="density-sample-time-bool",
    ),
    # sensor sets
    pytest.param(lambda: SensorSet([]), ValueError, ("at least one", "None"), id="set-empty"),
    pytest.param(
        lambda: SensorSet([Sensor("x13", 1e-3), Sensor("x13", 2e-3)]),
        ValueError,
        ("distinct", "x13"),
        id="set-duplicate-sensors",
    ),
    pytest.param(lambda: SensorSet("seat_acc"), TypeError, ("sequence", "str"), id="set-str"),
    pytest.param(
        lambda: SensorSet(["seat_acc"]),
        TypeError,
        ("Sensor objects", "SENSOR_CATALOGUE['seat_acc']"),
        id="set-of-names",
    ),
    pytest.param(
        lambda: SensorSet({"seat_acc": Sensor("seat_acc", 0.1)}), TypeError, "dict", id="set-dict"
    ),
    pytest.param(
        lambda: SensorSet(Sensor("seat_acc", 0.1)), TypeError, "Sensor", id="set-one-sensor"
    ),
    pytest.param(lambda: SensorSet(noise_scale=-1), ValueError, "noise_scale", id="scale-neg"),
    pytest.param(lambda: SensorSet(noise_scale=NAN), ValueError, "noise_scale", id="scale-nan"),
    pytest.param(lambda: SensorSet(noise_scale=True), ValueError, "noise_scale", id="scale-bool"),
    pytest.param(
        lambda: SensorSet(_SMALL).check(["seat_acc", "x13"], "controller 'lqr'"),
        ValueError,
        ("controller 'lqr'", "['x13']", "no sensor measures", "['seat_acc']"),
        id="check-names-the-reader-and-the-missing-sensor",
    ),
    pytest.param(
        lambda: SensorSet().check("seat_acc", "controller 'x'"),
        TypeError,
        ("controller 'x'", "sequence"),
        id="check-a-lone-string",
    ),
    pytest.param(
        lambda: SensorSet(_SMALL).sigma(["a1"], who="the EKF"),
        ValueError,
        ("the EKF", "a1"),
        id="sigma-names-who",
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], -1), ValueError, "seed", id="reader-seed-neg"
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], 1.5), ValueError, "seed", id="reader-seed-float"
    ),
    pytest.param(
        lambda: SensorSet().reader(["seat_acc"], True), ValueError, "seed", id="reader-seed-bool"
    ),
    # the preview sensor
    pytest.param(lambda: PreviewSpec(look_ahead=-1), ValueError, "look_ahead", id="range-neg"),
    pytest.param(lambda: PreviewSpec(look_ahead=NAN), ValueError, "look_ahead", id="range-nan"),
    pytest.param(lambda: PreviewSpec(look_ahead=INF), ValueError, "look_ahead", id="range-inf"),
    pytest.param(lambda: PreviewSpec(look_ahead=True), ValueError, "look_ahead", id="range-bool"),
    pytest.param(lambda: PreviewSpec(height_noise=-1e-3), ValueError, "height_noise", id="hn-neg"),
    pytest.param(lambda: PreviewSpec(latency=-0.01), ValueError, "latency", id="preview-lat-neg"),
    pytest.param(lambda: PreviewSpec(latency=NAN), ValueError, "latency", id="preview-lat-nan"),
    pytest.param(
        lambda: PreviewSpec(speed_error=0.5),
        ValueError,
        ("speed_error", "< 0.5", "got 0.5"),
        id="speed-error-0.5",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error=-0.5),
        ValueError,
        ("speed_error", "got -0.5"),
        id="speed-error-minus-0.5-shown-as-given",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error=True),
        ValueError,
        ("speed_error", "got True"),
        id="speed-error-bool",
    ),
    pytest.param(
        lambda: PreviewSpec(speed_error="0.01"), ValueError, "speed_error", id="speed-error-str"
    ),
    pytest.param(lambda: PreviewSpec(speed_error=NAN), ValueError, "speed_error", id="se-nan"),
    pytest.param(
        lambda: PreviewSpec(resolution=0.0), ValueError, ("resolution", "> 0"), id="resolution-0"
    ),
    pytest.param(
        lambda: PreviewSpec(resolution=-0.1),
        ValueError,
        ("resolution", "> 0"),
        id="resolution-negative-says-above-zero",
    ),
    pytest.param(lambda: PreviewSpec(resolution=INF), ValueError, "resolution", id="res-inf"),
    pytest.param(lambda: PreviewSensor("iso-c"), TypeError, "road", id="preview-road-string"),
    pytest.param(lambda: PreviewSensor(_flat(), None), TypeError, "spec", id="preview-spec-none"),
    pytest.param(
        lambda: PreviewSensor(_flat(), {"look_ahead": 10}), TypeError, "spec", id="spec-dict"
    ),
    pytest.param(
        lambda: PreviewSensor(_flat(), PreviewSpec(), -1), ValueError, "seed", id="preview-seed"
    ),
    pytest.param(
        lambda: PreviewSensor(_flat(), PreviewSpec(), True), ValueError, "seed", id="seed-bool"
    ),
    pytest.param(lambda: PreviewSensor(_flat()).read(NAN), ValueError, "t ", id="read-t-nan"),
    pytest.param(lambda: PreviewSensor(_flat()).read(INF), ValueError, "t ", id="read-t-inf"),
    pytest.param(lambda: PreviewSensor(_flat()).read("1"), ValueError, "t ", id="read-t-string"),
    # road knowledge
    pytest.param(lambda: MeasuredRoad(0.0, 10.0), ValueError, ("wheelbase", "> 0"), id="wb-0"),
    pytest.param(lambda: MeasuredRoad(-4.0, 10.0), ValueError, "wheelbase", id="wb-negative"),
    pytest.param(lambda: MeasuredRoad(NAN, 10.0), ValueError, "wheelbase", id="wb-nan"),
    pytest.param(lambda: MeasuredRoad(True, 10.0), ValueError, "wheelbase", id="wb-bool"),
    pytest.param(lambda: MeasuredRoad("4", 10.0), ValueError, "wheelbase", id="wb-string"),
    pytest.param(
        lambda: MeasuredRoad(4.0, -1.0), ValueError, ("look_ahead", ">= 0"), id="reach-negative"
    ),
    pytest.param(lambda: MeasuredRoad(4.0, NAN), ValueError, "look_ahead", id="reach-nan"),
    pytest.param(lambda: MeasuredRoad(4.0, INF), ValueError, "look_ahead", id="reach-inf"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, 0.0), ValueError, "smoothing", id="smooth-0"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, True), ValueError, "smoothing", id="smooth-bool"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, "0.5"), ValueError, "smoothing", id="smooth-str"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, None), ValueError, "smoothing", id="smooth-none"),
    pytest.param(
        lambda: MeasuredRoad(4.0, 10.0).observe(None), TypeError, "PreviewReading", id="observe"
    ),
    pytest.param(
        lambda: MeasuredRoad(4.0, 10.0).wheel_inputs([0.0]),
        RuntimeError,
        "no preview reading",
        id="wheel-inputs-before-any-reading",
    ),
    pytest.param(lambda: ExactRoad("iso-c", 4.0), TypeError, "road", id="exact-road-string"),
    pytest.param(lambda: ExactRoad(_flat(), 0.0), ValueError, "wheelbase", id="exact-wb-0"),
    pytest.param(lambda: ExactRoad(_flat(), NAN), ValueError, "wheelbase", id="exact-wb-nan"),
    # equal effort: every one refused before the first closed loop
    pytest.param(_tune("passive"), ValueError, ("'passive'", "effort weight"), id="tune-passive"),
    pytest.param(_tune("pid"), ValueError, ("'pid'", "lqr"), id="tune-unknown"),
    pytest.param(_tune(target=0.0), ValueError, ("target_rms", "> 0"), id="tune-target-0"),
    pytest.param(_tune(target=-1.0), ValueError, "target_rms", id="tune-target-negative"),
    pytest.param(_tune(target=NAN), ValueError, "target_rms", id="tune-target-nan"),
    pytest.param(_tune(target=INF), ValueError, "target_rms", id="tune-target-inf"),
    pytest.param(_tune(target=True), ValueError, "target_rms", id="tune-target-bool"),
    pytest.param(_tune(target="2000"), ValueError, "target_rms", id="tune-target-string"),
    pytest.param(_tune(target=None), ValueError, "target_rms", id="tune-target-none"),
    pytest.param(
        _tune(target=3e4),
        ValueError,
        ("target_rms = 30000 N", "force_limit = 30000 N"),
        id="tune-target-at-the-default-force-limit",
    ),
    pytest.param(
        _tune(target=2e4, force_limit=1e4),
        ValueError,
        ("target_rms", "force_limit = 10000 N"),
        id="tune-target-above-the-force-limit",
    ),
    pytest.param(_tune(road="iso-c"), TypeError, "road", id="tune-road-string"),
    pytest.param(_tune(conditions="ideal"), TypeError, "conditions", id="tune-conditions-str"),
    pytest.param(_tune(seed=-1), ValueError, "seed", id="tune-seed-negative"),
    pytest.param(_tune(seed=1.5), ValueError, "seed", id="tune-seed-float"),
    pytest.param(
        _tune("LQR", seed=-1), ValueError, "seed", id="tune-name-is-case-blind-as-make-controller"
    ),
    # controllers under realism
    pytest.param(
        lambda: _design("lqr", sensors=SensorSet(_SMALL)),
        ValueError,
        ("x13", "no sensor measures", "['seat_acc']"),
        id="lqr-reads-what-the-sensor-set-lacks",
    ),
    pytest.param(
        lambda: _design("mpc", sensors=SensorSet(_SMALL), preview_m=10.0),
        ValueError,
        ("cabin_acc", "no sensor measures"),
        id="mpc-ekf-reads-what-the-sensor-set-lacks",
    ),
    pytest.param(
        # refused by the Conditions now, which take the sensors
        lambda: _design("lqr", sensors=_SMALL),
        TypeError,
        "SensorSet",
        id="sensors-a-list",
    ),
    pytest.param(
        lambda: _design("mpc", actuation=Actuation(latency=0.02)),
        ValueError,
        ("latency", "sample_time = 0.02"),
        id="mpc-latency-equal-to-the-sample-time",
    ),
    pytest.param(
        lambda: _design("lqr", sensors=SensorSet(), actuation=Actuation(latency=0.03)),
        ValueError,
        ("latency", "sample_time = 0.02"),
        id="kalman-latency-beyond-the-sample-time",
    ),
    pytest.param(lambda: conditions_for("Ideal"), ValueError, ("mode", "'Ideal'"), id="mode-typo"),
    # the closed loop under realism
    pytest.param(
        _loop(design={"sensors": SensorSet(), "actuation": Actuation(latency=0.003)}),
        ValueError,
        ("latency = 0.003", "dt_out"),
        id="loop-latency-off-the-output-grid",
    ),
    pytest.param(
        _loop(design={"sensors": SensorSet()}, run={"sensors": SensorSet(_SMALL)}),
        ValueError,
        ("controller 'lqr'", "x13", "no sensor measures"),
        id="loop-sensor-set-lacks-what-the-controller-reads",
    ),
    pytest.param(
        _loop(design={}, run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'lqr'", "p1", "ideal mode"),
        id="loop-full-state-controller-under-sensors",
    ),
    pytest.param(
        _loop("mpc", run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'mpc'", "preview=PreviewSpec"),
        id="loop-mpc-without-its-preview-sensor",
    ),
    pytest.param(
        _loop("lq-preview", run={"sensors": SensorSet()}),
        ValueError,
        ("controller 'lq-preview'", "preview"),
        id="loop-lq-preview-without-its-preview-sensor",
    ),
    pytest.param(
        # refused by the Conditions now, which take the preview sensor
        _loop("mpc", run={"sensors": SensorSet(), "preview": {"look_ahead": 10.0}}),
        TypeError,
        "PreviewSpec",
        id="loop-preview-a-dict",
    ),
    pytest.param(_loop(seed=-1), ValueError, "seed", id="loop-seed-negative"),
    pytest.param(_loop(seed=True), ValueError, "seed", id="loop-seed-bool"),
    pytest.param(
        # refused by the Conditions now, which take the sensors
        _loop(run={"sensors": _SMALL}),
        TypeError,
        "SensorSet",
        id="loop-sensors-a-list",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    _model()  # built outside the timing, as is a controller to be run
    if isinstance(call, _loop):
        call.design()
    start = time.perf_counter()
    with pytest.raises(error) as exc:
        call()
    seconds = time.perf_counter() - start
    message = str(exc.value)
    assert "\n" not in message, f"more than one line: {message!r}"
    for fragment in _fragments(fragments):
        assert fragment in message, f"{fragment!r} not named in {message!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


# --------------------------------------------------------------------------------------
# (b) the command line: (argv, fragments of the one error line)
# --------------------------------------------------------------------------------------
_CMP = ["compare", "--out", "", "--t-end", "0.1", "--engine", "fixed-step"]
_PASSIVE = [*_CMP, "--controllers", "passive"]

CLI_CASES = [
    pytest.param([*_PASSIVE, "--seed", "-1"], ("--seed", ">= 0", "-1"), id="seed-negative"),
    pytest.param([*_PASSIVE, "--seed", "1.5"], ("--seed", "1.5"), id="seed-float"),
    pytest.param([*_PASSIVE, "--seed", "1e3"], ("--seed", "1e3"), id="seed-exponent"),
    pytest.param([*_PASSIVE, "--seed", "abc"], ("--seed", "abc"), id="seed-text"),
    pytest.param([*_PASSIVE, "--seed", ""], "--seed", id="seed-empty"),
    pytest.param([*_PASSIVE, "--seed"], "--seed", id="seed-without-value"),
    pytest.param([*_PASSIVE, "--equal-effort", "0"], ("--equal-effort", "> 0"), id="effort-0"),
    pytest.param([*_PASSIVE, "--equal-effort", "-2"], "--equal-effort", id="effort-negative"),
    pytest.param([*_PASSIVE, "--equal-effort", "nan"], "--equal-effort", id="effort-nan"),
    pytest.param([*_PASSIVE, "--equal-effort", "inf"], "--equal-effort", id="effort-inf"),
    pytest.param([*_PASSIVE, "--equal-effort", "2kN"], "--equal-effort", id="effort-with-unit"),
    pytest.param([*_PASSIVE, "--ideal", "yes"], "yes", id="ideal-takes-no-value"),
    pytest.param(
        [*_CMP, "--controllers", "lqr", "--equal-effort", "30"],
        ("--equal-effort", "--force-limit", "30 kN"),
        id="effort-at-the-force-limit",
    ),
    pytest.param(
        [*_CMP, "--controllers", "mpc", "--sample-time", "0.004"],
        ("latency", "sample_time = 0.004"),
        id="realistic-mpc-sampled-faster-than-the-latency",
    ),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES)
def test_cli_refuses_bad_realism_options(argv, fragments, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, raised, seconds = run_cli(argv)
    err = capsys.readouterr().err
    assert not raised, f"traceback instead of exit 2: {raised}"
    assert code == 2, f"exit status {code!r}, stderr: {err!r}"
    assert "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1, f"expected one error line, got {lines!r}"
    for fragment in _fragments(fragments):
        assert fragment in lines[0], f"{fragment!r} not named in {lines[0]!r}"
    assert seconds < FAST, f"refused only after {seconds:.1f} s"


# --------------------------------------------------------------------------------------
# (c) good behaviour that could be wrong
# --------------------------------------------------------------------------------------
def test_noise_density_sigma_is_band_limited_to_nyquist():
    """σ = ρ √(1/(2T)): 0.02 units/√Hz at 200 Hz (Nyquist 100 Hz) is σ = 0.2."""
    s = Sensor.from_density("seat_acc", 0.02, 0.005, bias=0.1)
    assert s.noise == pytest.approx(0.2, rel=1e-12) and s.bias == 0.1
    faster = Sensor.from_density("seat_acc", 0.02, 0.0025)
    assert faster.noise == pytest.approx(math.sqrt(2) * s.noise, rel=1e-12)
    assert Sensor.from_density("seat_acc", 0.0, 0.01).noise == 0.0


def test_sensor_noise_has_its_sigma_and_is_reproducible_by_seed():
    sensors = SensorSet([Sensor("seat_acc", 0.2, bias=0.05), Sensor("x13", 1e-3)])
    exact = np.array([1.0, -0.02])
    read = sensors.reader(["seat_acc", "x13"], seed=7)
    y = np.array([read(exact) for _ in range(20000)])
    assert np.allclose(y.mean(axis=0), exact + [0.05, 0.0], atol=4 * np.array([0.2, 1e-3]) / 141)
    assert np.allclose(y.std(axis=0), [0.2, 1e-3], rtol=0.03)
    again = sensors.reader(["seat_acc", "x13"], seed=7)
    other = sensors.reader(["seat_acc", "x13"], seed=8)
    first = np.array([again(exact) for _ in range(5)])
    assert np.array_equal(first, y[:5])
    assert not np.allclose(np.array([other(exact) for _ in range(5)]), first)


def test_noise_scale_zero_gives_the_exact_value_plus_bias():
    sensors = SensorSet([Sensor("seat_acc", 0.3, bias=0.05), Sensor("x13", 1e-3)], noise_scale=0)
    assert np.array_equal(sensors.sigma(["x13", "seat_acc"]), [0.0, 0.0])
    read = sensors.reader(["x13", "seat_acc"], seed=3)
    exact = np.array([0.01, -2.0])
    for _ in range(3):
        assert np.array_equal(read(exact), exact + [0.0, 0.05])
    # the scale multiplies every σ, in the order asked for
    assert np.allclose(SensorSet(noise_scale=2.0).sigma(["x13", "seat_acc"]), [2e-3, 0.1])


def test_the_sensor_catalogue_knows_every_signal_and_only_those():
    from suspension.truck.signals import signal_names

    model = TruckModel(actuators=("13", "23"))
    names = set(signal_names(model))
    assert names <= KNOWN_SIGNALS
    extra = KNOWN_SIGNALS - names
    assert all(n.startswith("actuator") for n in extra), sorted(extra)
    assert set(SENSOR_CATALOGUE) <= names
    Sensor("actuator13", 10.0)  # an actuator's force sensor is a sensor too


@pytest.mark.parametrize(
    "latency, intervals", [(0.0, 0), (0.002, 1), (0.006, 3), (0.01, 5), (0.02, 10)]
)
def test_latency_is_a_whole_number_of_output_intervals(latency, intervals):
    assert Actuation(latency=latency).delay_intervals(DT_OUT) == intervals


@pytest.mark.parametrize(
    "compute, intervals",
    [(0.0, 0), (1e-6, 1), (0.002, 1), (0.002 + 1e-7, 2), (0.0039, 2), (0.0041, 3)],
)
def test_measured_latency_rounds_the_compute_time_up(compute, intervals):
    """A command never acts before it was computed: ceil, exact multiples kept."""
    measured = Actuation(latency=0.01, measured_latency=True)
    assert measured.delay_intervals(DT_OUT, compute) == intervals


def test_first_order_actuator_time_constant_and_rate_limit():
    a = Actuator(bandwidth_hz=10.0, rate_limit=1e5)
    assert a.time_constant == pytest.approx(1 / (20 * math.pi))
    assert a.rate(1000.0, 0.0) == pytest.approx(1000.0 / a.time_constant)
    assert a.rate(1e6, 0.0) == 1e5 and a.rate(-1e6, 0.0) == -1e5
    ideal = Actuator(None, None)
    assert not ideal.dynamic and ideal.time_constant == 0.0
    assert Actuation(ideal, latency=0.0).ideal and not Actuation(ideal, latency=0.002).ideal


def _true_positions(readings, spec) -> np.ndarray:
    return np.concatenate([r.positions for r in readings]) / (1 + spec.speed_error)


@pytest.mark.parametrize(
    "spec",
    [
        PreviewSpec(look_ahead=10.0, height_noise=0.0, resolution=0.1),
        PreviewSpec(look_ahead=0.0, height_noise=0.0, latency=0.03, resolution=0.25),
        PreviewSpec(look_ahead=5.0, height_noise=0.0, speed_error=-0.03, resolution=0.07),
    ],
    ids=["10m", "wheelbase-with-latency", "odometry-slow"],
)
def test_preview_sensor_reports_every_point_once_at_its_resolution(spec):
    road = roads.ISO8608Road("C", speed=15.0, seed=2, length=200.0)
    sensor = PreviewSensor(road, spec, seed=1)
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.0, 0.05, 200))  # irregular, sometimes repeated
    readings = [sensor.read(t) for t in np.r_[0.0, 0.0, times]]
    x = _true_positions(readings, spec)
    assert x.size > 100
    assert x[0] == pytest.approx(spec.resolution)
    assert np.allclose(np.diff(x), spec.resolution, rtol=0, atol=1e-9), "gaps or repeats"
    reach = road.speed * (times[-1] - spec.latency) + spec.look_ahead
    assert reach - spec.resolution - 1e-9 <= x[-1] <= reach + 1e-9
    z, _ = road.height(x)
    assert np.allclose(np.concatenate([r.heights for r in readings]), z)
    for r in readings:
        assert r.speed == pytest.approx(road.speed * (1 + spec.speed_error))
        assert r.positions.size == r.heights.size
    # nothing is measured before the latency has passed
    assert PreviewSensor(road, spec).read(spec.latency / 2).positions.size == (
        0 if spec.latency else int(spec.look_ahead / spec.resolution + 1e-9)
    )


def test_preview_sensor_noise_is_seeded():
    road = roads.ISO8608Road("C", speed=20.0, seed=0, length=100.0)
    spec = PreviewSpec(look_ahead=5.0, height_noise=2e-3)

    def heights(seed):
        return PreviewSensor(road, spec, seed).read(0.5).heights

    assert np.array_equal(heights(4), heights(4))
    assert not np.allclose(heights(4), heights(5))
    assert np.std(heights(4) - road.height(PreviewSensor(road, spec).read(0.5).positions)[0]) == (
        pytest.approx(2e-3, rel=0.3)
    )


def _knowledge(road, spec, look_ahead, t_end, wheelbase=4.0, smoothing=0.5) -> MeasuredRoad:
    sensor, knowledge = PreviewSensor(road, spec), MeasuredRoad(wheelbase, look_ahead, smoothing)
    for t in np.arange(0.0, t_end + 1e-9, 0.02):
        knowledge.observe(sensor.read(t))
    return knowledge


def test_measured_road_is_held_flat_beyond_its_reach():
    """A ramp road: beyond what it may use, the last height, with zero slope."""
    road = roads.FourierRoad(np.linspace(0.0, 2.0, 2001), 0.1, speed=10.0)  # 1 % grade
    spec = PreviewSpec(look_ahead=10.0, height_noise=0.0, resolution=0.1)
    k = _knowledge(road, spec, look_ahead=6.0, t_end=1.0)
    front_now, reach = 10.0 * 1.0, 10.0 * 1.0 + 6.0
    held = road.height(np.array([reach]))[0][0]
    far = k.wheel_inputs(np.array([2.0, 3.0, 10.0]))  # front wheel at 20, 30, 100 m
    assert np.allclose(far[:, 1], held, atol=1e-9) and np.all(far[:, 3] == 0.0)
    # just beyond the reach, within the smoothing window: no slope made up from the hold
    edge = k.wheel_inputs(np.array([(reach + 0.1) / 10.0]))[0]
    assert edge[3] == 0.0 and edge[1] == pytest.approx(held, abs=0.01 * 0.25)
    # within the reach: the road itself, and its slope (times the speed)
    near = k.wheel_inputs(np.array([1.0, 1.2]))
    x_front = 10.0 * np.array([1.0, 1.2])
    assert np.allclose(near[:, 1], road.height(x_front)[0], atol=1e-6)
    assert np.allclose(near[:, 3], 10.0 * 0.01, rtol=1e-3)
    # the rear wheel meets the front wheel's road one wheelbase later
    assert np.allclose(near[:, 0], road.height(x_front - 4.0)[0], atol=1e-6)
    assert front_now < reach


def test_measured_road_before_the_start_is_flat_zero():
    road = roads.CosineBump(height=0.05, length=2.0, start=1.0, speed=10.0)
    k = _knowledge(road, PreviewSpec(look_ahead=5.0, height_noise=0.0), 5.0, t_end=0.0)
    rear = k.wheel_inputs(np.array([0.0, 0.1]))[:, [0, 2]]
    assert np.all(rear == 0.0)  # the rear wheel is still 4 m before the start of the road


@pytest.mark.parametrize("sensor_range", [15.0, 40.0, 100.0])
def test_wheelbase_knowledge_keeps_the_road_under_the_wheels(sensor_range):
    """A long-range sensor must not make a wheelbase-preview knowledge forget the road
    under the wheels (it kept points by the newest reading, not by the front wheel)."""
    road = roads.CosineBump(height=0.05, length=2.0, start=5.0, speed=10.0)
    spec = PreviewSpec(look_ahead=sensor_range, height_noise=0.0)
    reference = _knowledge(road, PreviewSpec(look_ahead=0.0, height_noise=0.0), 0.0, t_end=1.0)
    k = _knowledge(road, spec, 0.0, t_end=1.0)  # front wheel at 10 m, rear at 6 m: on the bump
    t = np.array([1.0])
    assert k.wheel_inputs(t)[0, 0] == pytest.approx(reference.wheel_inputs(t)[0, 0], abs=1e-9)
    assert k.wheel_inputs(t)[0, 0] > 0.04


def test_measured_road_forgets_its_readings_on_reset():
    road = roads.CosineBump(height=0.05, length=2.0, start=1.0, speed=10.0)
    k = _knowledge(road, PreviewSpec(look_ahead=5.0, height_noise=0.0), 5.0, t_end=0.5)
    k.reset()
    with pytest.raises(RuntimeError, match="no preview reading"):
        k.wheel_inputs([0.0])
    k.observe(PreviewReading(0.0, np.zeros(0), np.zeros(0), 10.0))
    assert np.all(k.wheel_inputs(np.array([0.2, 0.5])) == 0.0)


def test_equal_effort_accepts_the_controller_name_as_make_controller_does():
    """Refused for its seed, not for its name: 'LQR' is lqr, as in make_controller."""
    with pytest.raises(ValueError, match="seed"):
        tune_effort(" LQR ", 2000.0, _flat(), 0.1, seed=-1)


# --------------------------------------------------------------------------------------
# (d) known problems outside the modules this test covers: strict xfails, each the test
#     that should pass once the named module is fixed (then remove the mark)
# --------------------------------------------------------------------------------------
def _known(where: str, what: str):
    return pytest.mark.xfail(strict=True, reason=f"{where}: {what}")


def test_equal_effort_without_a_tunable_controller_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, raised, _ = run_cli([*_CMP, "--controllers", "passive,skyhook", "--equal-effort", "2"])
    lines = error_lines(capsys.readouterr().err)
    assert not raised and code == 2
    assert len(lines) == 1 and "--equal-effort" in lines[0] and "lqr" in lines[0]


def test_equal_effort_above_the_force_limit_names_the_flags(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [*_CMP, "--controllers", "lqr", "--equal-effort", "20", "--force-limit", "10000"]
    code, raised, _ = run_cli(argv)
    lines = error_lines(capsys.readouterr().err)
    assert not raised and code == 2 and len(lines) == 1
    assert "--equal-effort" in lines[0] and "--force-limit" in lines[0]


def test_realistic_sample_time_within_the_latency_names_the_flag(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, _ = run_cli([*_CMP, "--controllers", "lqr", "--sample-time", "0.01"])
    lines = error_lines(capsys.readouterr().err)
    assert code == 2 and "--sample-time" in lines[0] and "--ideal" in lines[0]


def test_study_sampled_within_the_realistic_latency_is_refused_at_load(tmp_path):
    from scenarios.study import StudyError, load_study

    path = tmp_path / "bad.toml"
    path.write_text(
        'scenario = "iso-c-20"\ncontrollers = ["lqr"]\n[run]\nduration = 1.0\n'
        'sample_time = 0.01\nmode = "realistic"\n[axes]\n"road.seed" = [0]\n'
    )
    with pytest.raises(StudyError, match=r"run\.sample_time.*latency"):
        load_study(path)


def test_closed_loop_refuses_an_actuation_of_the_wrong_type():
    # the run's actuation is a field of its Conditions now, refused as they are made
    with pytest.raises(TypeError, match="actuation"):
        _loop(run={"sensors": SensorSet(), "actuation": Actuator()})()


def test_make_controller_refuses_an_actuation_of_the_wrong_type():
    with pytest.raises(TypeError, match="actuation"):
        _design("lqr", actuation="ideal")


def test_make_controller_refuses_conditions_of_the_wrong_type():
    with pytest.raises(TypeError, match="conditions"):
        make_controller("lqr", _model(), _flat(), conditions="ideal", sample_time=0.02)


@pytest.mark.parametrize("preview_m", [-1.0, NAN, True, "10"], ids=["neg", "nan", "bool", "str"])
def test_make_controller_names_preview_m(preview_m):
    # the range is PreviewSpec's look_ahead now (make_controller's preview_m is gone)
    with pytest.raises(ValueError, match="look_ahead"):
        _design("mpc", preview_m=preview_m)


def test_make_controller_names_itself_when_a_sensor_is_missing():
    with pytest.raises(ValueError, match="controller 'lqr'"):
        _design("lqr", sensors=SensorSet(_SMALL))


@pytest.mark.parametrize("name", ["lqr", "mpc"])
def test_exact_sensors_can_design_the_estimating_controllers(name):
    exact = SensorSet(noise_scale=0.0)
    _design(name, sensors=exact, preview_m=10.0)


@pytest.mark.parametrize(
    "changes",
    [
        {"tyre_contact": "liftoff"},
        {"sample_time": -0.02},
        {"sensors": "all"},
        {"preview": 15.0},
        {"actuation": None},
    ],
    ids=["tyre-typo", "sample-time-negative", "sensors-str", "preview-number", "actuation-none"],
)
def test_conditions_refuse_bad_fields(changes):
    with pytest.raises((TypeError, ValueError), match=next(iter(changes))):
        Conditions(**changes)


def test_compare_checks_equal_effort_even_for_passive():
    from scenarios.experiments.compare import compare

    with pytest.raises(ValueError, match="equal_effort"):
        compare(_flat(), ["passive"], 0.1, equal_effort=-1.0, progress=False, engine="fixed-step")
