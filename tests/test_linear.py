import shutil
import subprocess

import control
import numpy as np
import pytest
from oracle import NumpyStateSpace

from suspension import TruckModel, simulate
from suspension.analysis.frequency_response import nonlinear_frequency_response, plot_bode_check
from suspension.analysis.linearization import linearize
from suspension.analysis.mat_export import export_mat, load_mat
from suspension.analysis.modes import modes, plot_modes
from suspension.roads import CosineBump
from suspension.truck.signals import signal_function


@pytest.fixture(scope="module")
def sys(model):
    return linearize(model)


def test_linear_model_is_the_minimal_state_space_form(sys, model):
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (20, 6, 8)
    assert sys.input_labels == ["a13", "a23", "u_rear", "u_front", "u_rear_dot", "u_front_dot"]
    assert sys.state_labels[:3] == ["p1", "p2", "p3"] and "p10" not in sys.state_labels
    poles = sys.poles()
    # no spurious constraint modes: every pole strictly stable, none at the origin
    assert np.all(poles.real < -0.1)


def test_jacobians_match_finite_differences_of_the_numpy_transcription(sys, model):
    road = np.zeros(4)
    ref = NumpyStateSpace(model.equilibrium.Feq, lambda t: road)
    A_fd = np.empty((20, 20))
    for j in range(20):
        h = 1e-7
        e = np.zeros(20)
        e[j] = h
        A_fd[:, j] = (ref(0.0, e) - ref(0.0, -e)) / (2 * h)
    assert np.allclose(np.asarray(sys.A), A_fd, rtol=1e-5, atol=1e-6 * np.abs(A_fd).max())
    B_fd = np.empty((20, 4))
    for j in range(4):
        h = 1e-7
        up, um = np.zeros(4), np.zeros(4)
        up[j], um[j] = h, -h
        fp = NumpyStateSpace(model.equilibrium.Feq, lambda t, u=up: u)(0.0, np.zeros(20))
        fm = NumpyStateSpace(model.equilibrium.Feq, lambda t, u=um: u)(0.0, np.zeros(20))
        B_fd[:, j] = (fp - fm) / (2 * h)
    B_road = np.asarray(sys.B)[:, 2:]
    assert np.allclose(B_road, B_fd, rtol=1e-5, atol=1e-6 * np.abs(B_fd).max())


def test_output_matrices_match_finite_differences(sys, model):
    fn = signal_function(model, sys.output_labels)
    keep = list(model.state_space_indices)

    def y(x, inputs):
        p, v = model.full_coordinates(x[:10], x[10:])
        return np.array(fn(p, v, inputs[2:], inputs[:2])).ravel()

    C_fd = np.empty((8, 20))
    for j in range(20):
        e = np.zeros(20)
        e[j] = 1e-7
        C_fd[:, j] = (y(e, np.zeros(6)) - y(-e, np.zeros(6))) / 2e-7
    D_fd = np.empty((8, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-3 if j < 2 else 1e-7
        D_fd[:, j] = (y(np.zeros(20), e) - y(np.zeros(20), -e)) / (2 * e[j])
    scale = np.abs(np.asarray(sys.C)).max(axis=1, keepdims=True) + 1e-30
    assert np.allclose(np.asarray(sys.C) / scale, C_fd / scale, atol=1e-6)
    assert np.allclose(np.asarray(sys.D), D_fd, rtol=1e-5, atol=1e-9)
    assert keep == [0, 1, 2, 3, 4, 5, 6, 7, 8, 10]


def test_linear_and_nonlinear_agree_on_a_1mm_bump(model):
    road = CosineBump(height=0.001, length=2.0, start=2.0, speed=20.0)
    res = simulate(model, road, 3.0, "ggl", rtol=1e-9, atol=1e-11, atol_lambda=1e-9, dt_out=0.002)
    lin = linearize(model, outputs=("p9", "seat_acc"))
    inputs = np.vstack([np.zeros((2, res.t.size)), model.wheel_inputs(road, res.t).T])
    y = control.forced_response(lin, res.t, inputs).outputs
    for i, nonlinear in enumerate((res.p[:, 8], res.seat_acceleration)):
        peak = np.max(np.abs(nonlinear))
        assert np.max(np.abs(y[i] - nonlinear)) < 0.01 * peak


def test_bode_matches_nonlinear_sine_runs(model, sys, tmp_path):
    freqs = [0.7, 2.0, 5.0]
    nonlinear = nonlinear_frequency_response(model, freqs, actuator=0, output="seat_acc")
    linear = np.array(
        [complex(np.asarray(sys["seat_acc", "a13"](2j * np.pi * f)).ravel()[0]) for f in freqs]
    )
    assert np.all(np.abs(nonlinear - linear) < 0.02 * np.abs(linear))
    path = tmp_path / "bode.png"
    plot_bode_check(sys, freqs, nonlinear, "a13", "seat_acc", str(path))
    assert path.stat().st_size > 10_000


def test_modes_are_derived_and_named(model, tmp_path):
    found = modes(model)
    assert sum(2 if m.oscillatory else 1 for m in found) == 20
    engine = [m for m in found if m.body == "engine" and m.damping < 0.02]
    assert len(engine) == 1 and 7.0 < engine[0].frequency_hz < 7.6  # lightly damped pitch
    seat = min(found, key=lambda m: m.frequency_hz)
    assert seat.body == "seat" and 0.4 < seat.frequency_hz < 0.6 and 0.6 < seat.damping < 0.8
    hop = [m for m in found if m.oscillatory and 9.0 < m.frequency_hz < 11.5]
    assert len(hop) == 2  # the two axle hop modes
    for m in found:  # eigenvalue and (frequency, damping) describe the same pole
        w = 2 * np.pi * m.frequency_hz
        assert m.eigenvalue.real == pytest.approx(-m.damping * w, rel=1e-9, abs=1e-9)
    plot_modes(found, str(tmp_path / "modes.png"))
    assert (tmp_path / "modes.png").exists()


def test_mat_export_round_trip(model, sys, tmp_path):
    path = export_mat(tmp_path / "truck_linear.mat", sys, model)
    data = load_mat(path)
    for key in ("A", "B", "C", "D"):
        assert np.array_equal(data[key], np.asarray(getattr(sys, key)))
    assert data["state_names"] == sys.state_labels
    assert data["input_names"] == sys.input_labels
    assert data["output_names"] == sys.output_labels
    assert data["actuators"] == ["F13", "F23"]
    assert data["equilibrium"]["lambda"] == model.equilibrium.lam
    assert data["equilibrium"]["Feq"]["F37"] == model.equilibrium.Feq["37"]
    assert data["parameters"]["m7"] == model.parameters.m7
    assert data["parameter_units"]["m7"] == "kg" and data["output_units"][0] == "m/s^2"
    with pytest.raises(ValueError, match=r"\.mat"):
        export_mat(tmp_path / "truck.txt", sys, model)


@pytest.mark.skipif(shutil.which("octave") is None, reason="Octave is not installed")
def test_octave_loads_the_export(model, sys, tmp_path):
    path = export_mat(tmp_path / "truck_linear.mat", sys, model)
    script = (
        f"load('{path}'); printf('%d %d %s %s %.4f\\n', size(A, 1), size(B, 2), "
        "state_names{1}, output_names{1}, equilibrium.lambda);"
    )
    out = subprocess.run(
        ["octave", "--no-gui", "--quiet", "--eval", script],
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout.split()
    assert out[:4] == ["20", "6", "p1", "seat_acc"]
    assert float(out[4]) == pytest.approx(model.equilibrium.lam)


def test_unknown_output_is_refused(model):
    with pytest.raises(ValueError, match="unknown signal"):
        linearize(model, outputs=("seat_jerk",))


def test_other_actuators_change_the_inputs():
    m = TruckModel(actuators=("56",))
    s = linearize(m, outputs=("seat_acc",))
    assert s.input_labels[0] == "a56" and s.ninputs == 5
    # a force in the seat spring pulls seat and cabin together: on the seat it is −a/m6
    assert np.asarray(s.D)[0, 0] == pytest.approx(-1 / m.parameters.m6, rel=1e-9)
