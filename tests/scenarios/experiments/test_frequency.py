"""Closed-loop frequency responses: the linear route against python-control's own response of
the linearised truck, and the nonlinear loop measured against the linear route."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from controllers.design.linear_ride import road_to_output_response
from scenarios.cli import main
from scenarios.experiments.frequency import (
    OUTPUTS,
    agreement,
    default_lines,
    frequency_analysis,
    linear_response,
    measured_response,
)
from suspension import TruckModel
from suspension.analysis.linearization import linearize
from suspension.hardware.conditions import REALISTIC
from suspension.metrics import ISO2631Weighting
from suspension.roads import MultisineRoad

LINES = default_lines(0.75, 14.0, n=14)
SIGNALS = {key: signal for key, signal, _, _ in OUTPUTS}


def _open_loop(model: TruckModel, lines: np.ndarray, speed: float = 20.0):
    """The passive truck's continuous responses, from python-control's evaluation."""
    sys = linearize(model, outputs=list(SIGNALS.values()), road_inputs=True)
    road = road_to_output_response(
        sys, lines, model.wheelbase / speed, list(sys.input_labels).index("u_rear")
    )
    force = np.asarray(sys(2j * np.pi * lines))[:, 0, :]  # the force at element 13
    return road, force


def test_the_passive_trucks_linear_route_is_python_controls_response():
    """No controller force: the sampled loop's responses are the linear truck's own (to
    the transients left after 24 s and the road's hold); a force added to the command
    at each sample reaches the truck held, after the latency, through the actuator lag."""
    model = TruckModel()
    road, force = _open_loop(model, LINES)
    wk = ISO2631Weighting("k")
    num, den = wk.coefficients()
    jw = 2j * np.pi * LINES
    weight = np.polyval(num, jw) / np.polyval(den, jw)
    actuation = REALISTIC.actuation
    ts, latency = REALISTIC.sample_time, actuation.latency
    hold = (1 - np.exp(-jw * ts)) / (jw * ts) * np.exp(-jw * latency)
    lag = 1 / (1 + jw * actuation.actuator.time_constant)
    for source, reference in (("road", road), ("force 13", force * hold * lag)):
        got = linear_response("passive", LINES, input=source, model=model, settle=24.0)
        for i, key in enumerate(SIGNALS):
            expected = reference[i] * (weight if key == "seat_acc_wk" else 1)
            scale = 1e-3 * np.abs(expected).max()  # the lines near a notch: to the peak
            np.testing.assert_allclose(
                got.responses[key], expected, rtol=1e-3, atol=scale, err_msg=key
            )


@pytest.mark.parametrize("name, source", [("lqg", "force 13"), ("hinf", "force 23")])
def test_the_nonlinear_loop_measures_the_force_responses_too(name, source):
    lin = linear_response(name, LINES[::2], input=source)
    measured = measured_response(name, LINES[::2], input=source)
    for key in SIGNALS:
        ratio = measured.magnitude(key) / lin.magnitude(key)
        assert np.max(np.abs(ratio - 1)) < 0.01, (key, ratio)


@pytest.mark.parametrize("name", ["lqg", "hinf", "lq-preview"])
def test_the_nonlinear_loop_measures_the_linear_designs_linear_response(name):
    """At 0.2 mm a line the nonlinear realistic loop gives the linear route's magnitudes
    to 1 % at every line below 15 Hz, for every output."""
    lin = linear_response(name, LINES, amplitude=2e-4)
    measured = measured_response(name, LINES, amplitude=2e-4)
    for key in SIGNALS:
        ratio = measured.magnitude(key) / lin.magnitude(key)
        assert np.max(np.abs(ratio - 1)) < 0.01, (key, ratio)
    assert agreement([lin, measured])[name] < 0.01


def test_feedback_changes_the_response_and_the_routes_see_it():
    """The LQ preview's seat response is far from the passive truck's: a route that lost
    the controller would not be."""
    passive = linear_response("passive", LINES)
    preview = linear_response("lq-preview", LINES)
    below = LINES < 4
    assert np.all(
        preview.magnitude("seat_acc_wk")[below] < 0.5 * passive.magnitude("seat_acc_wk")[below]
    )


def test_the_multisine_road_is_its_phasors_once_the_ramp_is_past():
    road = MultisineRoad(LINES, 1e-3, 20.0, ramp_length=10.0)
    t = np.linspace(1.0, 3.0, 400)
    z_front = road.wheel_inputs(t, 4.0)[:, 1]
    phasor = np.real(np.exp(2j * np.pi * np.outer(t, LINES)) @ road.front_phasors())
    np.testing.assert_allclose(z_front, phasor, atol=1e-12)
    with pytest.raises(ValueError, match="frequencies_hz"):
        MultisineRoad([1.0, 1.0], 1e-3)
    with pytest.raises(ValueError, match="amplitude"):
        MultisineRoad([1.0], -1.0)


def test_analysis_gives_every_route_and_refuses_bad_input():
    out = frequency_analysis(["lqr"], LINES[:4], measured=False, progress=False)
    assert [(r.controller, r.route, r.input) for r in out] == [
        (name, "linear", source)
        for name in ("passive", "lqr")
        for source in ("road", "force 13", "force 23")
    ]
    # the MPC is no linear law: measured only; it was left out without a word
    with pytest.raises(ValueError, match=r"\['mpc-no-preview'\] have no linear route"):
        frequency_analysis(["mpc-no-preview"], LINES[:4], measured=False, progress=False)
    # no line, a zero line, one above the analysis's 50 Hz (NaN, a ZeroDivisionError)
    for lines in ([], [0.0], [1e6], [1.0, 1.0]):
        with pytest.raises(ValueError, match="frequencies_hz must be one or more distinct"):
            frequency_analysis(["lqr"], lines, measured=False, progress=False)
    with pytest.raises(TypeError, match="conditions must be a Conditions"):
        frequency_analysis(["lqr"], LINES[:4], conditions="realistic", progress=False)
    with pytest.raises(ValueError, match="force_amplitude"):
        frequency_analysis(["lqr"], LINES[:4], force_amplitude=0.0, progress=False)
    with pytest.raises(ValueError, match="amplitude"):
        measured_response("passive", LINES, input="force 13", amplitude=-5.0)
    with pytest.raises(ValueError, match="input must be one of"):
        linear_response("passive", LINES, input="force 99")
    with pytest.raises(ValueError, match="amplitude"):
        measured_response("passive", LINES, amplitude=0.0)
    with pytest.raises(ValueError, match="common period"):
        linear_response("passive", [1.0, np.pi])


def test_the_frequency_command_writes_its_plots_and_curves(tmp_path, capsys):
    out = tmp_path / "fr"
    # the linearised truck only: the measured route has its own tests above
    argv = ["frequency", "--controllers", "lqr", "--out", str(out), "--f-max", "4"]
    code = main([*argv, "--lines", "6", "--no-measured", "--json"])
    assert code == 0
    for name in ("frequency.png", "frequency_phase.png", "force_response.png", "frequency.csv"):
        assert (out / name).stat().st_size > 0
    with (out / "frequency.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["controller"] for r in rows} == {"passive", "lqr"}
    assert {r["route"] for r in rows} == {"linear"}
    assert {r["input"] for r in rows} == {"road", "force 13", "force 23"}
    assert {r["unit"] for r in rows if r["output"] == "travel_rear"} == {"m/m", "m/N"}


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--controllers", "nope"], "--controllers: 'nope' is not a design"),
        (["--f-min", "5", "--f-max", "2"], "--f-max must be above --f-min"),
        (["--latency", "-1"], "--latency"),
    ],
)
def test_the_frequency_command_refuses_bad_input_in_one_line(tmp_path, capsys, argv, fragment):
    try:
        code = main(["frequency", "--out", str(tmp_path / "x"), *argv])
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and fragment in err, err


def test_a_previewing_design_under_a_force_input_reads_the_flat_road_the_truck_drives():
    # the force inputs drive the truck on a flat road: an ideal previewing design must
    # not be told of the multisine the road input would have used
    from scenarios.experiments.frequency import _setup, default_lines
    from suspension import IDEAL, FlatRoad
    from suspension.roads.multisine import MultisineRoad

    args = ("lq-preview", None, default_lines()[:4], 2e-4, 20.0, IDEAL, 2, 1.0)
    road_input, force_input = _setup(*args), _setup(*args, flat=True)
    assert isinstance(road_input.controller.road_knowledge.road, MultisineRoad)
    assert isinstance(force_input.controller.road_knowledge.road, FlatRoad)
    assert force_input.t_end == road_input.t_end  # the same analysis window either way


def test_a_disturbed_controller_reports_the_wrapped_ones_fallbacks_and_times():
    # under a force input the design runs wrapped: what it records is the run's record
    from controllers import Controller
    from scenarios.experiments.frequency import _Disturbed

    class Recording(Controller):
        def update(self, t, y):
            self.solve_times.append(1e-3 * (1 + t))
            if t > 0.015:
                self.record(t, "fallback", "a test's reason")
            return np.zeros(self.model.n_a)

        def timing(self):
            return {**super().timing(), "deadline_misses": 7}

    inner = Recording(TruckModel(), (), 0.01)
    wrapped = _Disturbed(inner, lambda t: np.array([10.0, -10.0]))
    wrapped.reset()
    for k in range(3):
        np.testing.assert_array_equal(wrapped.update(0.01 * k, np.zeros(0)), [10.0, -10.0])
    assert [e.t for e in wrapped.events] == [0.02] and len(wrapped.solve_times) == 3
    assert wrapped.timing() == inner.timing() and wrapped.timing()["deadline_misses"] == 7


def test_the_phase_is_the_responses_angle_unwrapped_along_the_lines():
    from scenarios.experiments.frequency import FrequencyResponse

    f = np.geomspace(0.5, 20.0, 40)
    delay, lag = 0.12, 1 / (2 * np.pi * 2.0)  # a delay and a lag: the phase runs past -180
    h = np.exp(-2j * np.pi * f * delay) / (1 + 2j * np.pi * f * lag)
    r = FrequencyResponse("x", "linear", "road", f, {"travel_rear": h})
    expected = -360 * f * delay - np.degrees(np.arctan(2 * np.pi * f * lag))
    np.testing.assert_allclose(r.phase("travel_rear"), expected, atol=1e-9)
    assert r.phase("travel_rear")[-1] < -720  # unwrapped, not folded into (-180, 180]
    np.testing.assert_allclose(np.abs(r.magnitude("travel_rear")), np.abs(h))


@pytest.mark.parametrize("n", [2, 5, 10, 20])
def test_default_lines_span_the_band_in_odd_multiples(n):
    lines = default_lines(0.75, 20.0, n=n)
    assert lines.size == n and lines[0] == 0.75 and lines[-1] == 19.75  # the top kept
    k = lines / 0.25
    assert np.all(k % 2 == 1) and np.all(np.diff(lines) > 0)
    # log-spaced: the ratio of neighbours shrinks no faster than the grid allows
    assert np.max(lines[1:] / lines[:-1]) < 3 * (19.75 / 0.75) ** (1 / (n - 1))


def test_a_band_with_no_odd_multiple_is_refused():
    with pytest.raises(
        ValueError, match=r"no line lies between .* odd multiples of base = 0.25 Hz"
    ):
        default_lines(0.3, 0.4)


def test_the_command_notes_a_design_it_cannot_draw_without_measuring(tmp_path, capsys):
    argv = ["frequency", "--controllers", "lqr,mpc", "--out", str(tmp_path / "fr")]
    assert main([*argv, "--f-max", "4", "--lines", "4", "--no-measured", "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert any(n.startswith("mpc: no response drawn") for n in body["notes"]), body["notes"]
