"""Designed controllers out of the toolkit (controllers/export.py): the .mat and the C
code, stepped outside the toolkit on a measurement sequence recorded in the realistic
loop, give the toolkit's own forces; Octave closes the exported controller around the
exported plant and gets the toolkit's closed loop."""

from __future__ import annotations

import json
import shutil
import subprocess
import textwrap

import numpy as np
import pytest
import scipy.io
from scipy.linalg import expm

from controllers import make_controller
from controllers.export import export_controller_c, export_controller_mat, linear_law
from scenarios.loop import run_closed_loop
from suspension import TruckModel, export_mat, linearize
from suspension.roads import ISO8608Road

DESIGNS = ["lqg", "hinf", "skyhook"]
#: How closely an open-loop replay follows the toolkit's forces over the 150 samples:
#: to rounding, but for the H∞ law, unstable and far from normal on its own (spectral
#: radius 1.054, largest singular value 3 000 a sample).  Its anti-windup form, folded
#: into (A, B, C, D) or stepped in C as A_L x + B_L y + E a, differs from the toolkit's
#: plain step by rounding alone (the matrices agree to 1e-14: the test below), and the
#: open loop grows that to 1e-5 (the Octave round-trip closes it around the truck).
REPLAY_RTOL = {"lqg": 1e-9, "hinf": 1e-4, "skyhook": 1e-9}


@pytest.fixture(scope="module")
def recorded():
    """Per design: the controller, and the measurements and forces of a realistic run."""
    model, road = TruckModel(), ISO8608Road("C", speed=20.0)
    out = {}
    for name in DESIGNS:
        controller = make_controller(name, model, road)
        ys, forces = [], []
        update = controller.update

        def recording(t, y, update=update, ys=ys, forces=forces):
            a = update(t, y)
            ys.append(np.array(y, dtype=float))
            forces.append(np.array(a, dtype=float))
            return a

        controller.update = recording
        run = run_closed_loop(model, road, controller, 3.0, engine="fixed-step")
        assert run.saturated_fraction == 0  # the applied forces are the commands
        del controller.update
        out[name] = (controller, np.array(ys), np.array(forces))
    return out


@pytest.mark.parametrize("name", DESIGNS)
def test_the_mat_file_steps_to_the_toolkits_forces(recorded, tmp_path, name):
    controller, ys, forces = recorded[name]
    path = export_controller_mat(controller, tmp_path / f"{name}.mat")
    m = scipy.io.loadmat(path, squeeze_me=True)
    assert m["Ts"] == controller.sample_time == 0.02
    assert list(np.atleast_1d(m["input_names"])) == list(controller.measurements)
    assert list(np.atleast_1d(m["output_names"])) == ["actuator13", "actuator23"]
    A, B, C, D = (np.atleast_2d(m[k]) for k in "ABCD")
    x = np.zeros(A.shape[0]) if A.size else np.zeros(0)
    got = []
    for y in ys:
        a = (C @ x if x.size else 0) + D @ y
        got.append(a)
        if x.size:
            x = A @ x + B @ y
    scale = np.abs(forces).max()
    assert scale > 100.0  # the run asked for real forces
    rel = REPLAY_RTOL[name]
    np.testing.assert_allclose(np.array(got), forces, rtol=rel, atol=rel * scale)
    assert m["conditions"]["mode"] == "realistic" and m["latency"] == pytest.approx(0.01)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("name", DESIGNS)
def test_the_c_code_compiled_steps_to_the_toolkits_forces(recorded, tmp_path, name):
    controller, ys, forces = recorded[name]
    header = export_controller_c(controller, tmp_path / "c")
    prefix = header.stem
    big = prefix.upper()
    (tmp_path / "c" / "main.c").write_text(
        textwrap.dedent(
            f"""
            #include <stdio.h>
            #include "{prefix}.h"
            int main(void) {{
                double x[{big}_NX > 0 ? {big}_NX : 1], y[{big}_NY], a[{big}_NA];
                double prev[{big}_NA] = {{0}};
                {prefix}_reset(x);
                while (1) {{
                    for (int i = 0; i < {big}_NY; ++i)
                        if (scanf("%lf", &y[i]) != 1) return 0;
                    {prefix}_output(x, y, a);
                    {prefix}_update(x, y, a, prev);
                    for (int i = 0; i < {big}_NA; ++i) {{ printf("%.17g ", a[i]); prev[i] = a[i]; }}
                    printf("\\n");
                }}
            }}
            """
        )
    )
    exe = tmp_path / "step"
    subprocess.run(
        [
            "cc",
            "-O2",
            "-std=c99",
            "-o",
            str(exe),
            str(tmp_path / "c" / "main.c"),
            str(tmp_path / "c" / f"{prefix}.c"),
        ],
        check=True,
    )
    text = "\n".join(" ".join(f"{v:.17g}" for v in y) for y in ys)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    got = np.array([[float(v) for v in line.split()] for line in out.stdout.splitlines()])
    scale, rel = np.abs(forces).max(), REPLAY_RTOL[name]
    np.testing.assert_allclose(got, forces, rtol=rel, atol=rel * scale)


def test_the_h_infinity_laws_exported_matrices_are_its_own(recorded):
    # the anti-windup form folded back (no saturation) is the law the toolkit steps
    from controllers.export import closed_form

    c = recorded["hinf"][0]
    assert c._L is not None
    A, B, C, D = closed_form(linear_law(c))
    fs, s = c.weights.force_scale, c._sigma
    for got, want in ((A, c._A), (B, c._B / s), (C, c._C * fs), (D, c._D / s * fs)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-14 * np.abs(want).max())


def test_a_law_with_no_state_space_form_is_refused(recorded):
    model = TruckModel()
    preview = make_controller("lq-preview", model, ISO8608Road("C", speed=20.0))
    with pytest.raises(ValueError, match="no state-space form to export"):
        linear_law(preview)
    with pytest.raises(TypeError, match="must be a Controller"):
        linear_law("lqg")


def _closed_loop_in_python(controller, plant, x0: np.ndarray, steps: int, latency: float):
    """The toolkit's own controller (its update) closed around the linearised truck:
    the plant's measurements at each sample, the command after the latency."""
    A, B, C, D = (np.asarray(m) for m in (plant.A, plant.B, plant.C, plant.D))
    n_a, ts = 2, controller.sample_time
    Phi, G_new, G_old = _latency_hold(A, B[:, :n_a], ts, latency)
    rows = [list(plant.output_labels).index(m) for m in controller.measurements]
    controller.reset()
    x, a_prev, out = x0.copy(), np.zeros(n_a), []
    for k in range(steps):
        y = C @ x + D[:, :n_a] @ a_prev
        a = np.asarray(controller.update(k * ts, y[rows]))
        controller.applied(a)
        out.append(y[list(plant.output_labels).index("seat_acc")])
        x = Phi @ x + G_new @ a + G_old @ a_prev
        a_prev = a
    return np.array(out)


def _latency_hold(A, B, ts, latency):
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B

    def hold(t):
        X = expm(M * t)
        return X[:n, :n], X[:n, n:]

    Phi, G = hold(ts)
    Phi_rest, G_rest = hold(ts - latency)
    return Phi, G_rest, Phi_rest @ hold(latency)[1] if latency else G - G


@pytest.mark.skipif(shutil.which("octave") is None, reason="Octave is not installed")
@pytest.mark.parametrize("name", ["lqg", "hinf"])
def test_octave_closes_the_exported_controller_around_the_exported_plant(recorded, tmp_path, name):
    controller = recorded[name][0]
    model = TruckModel()
    outputs = list(dict.fromkeys([*controller.measurements, "seat_acc"]))
    plant = linearize(model, outputs=outputs, road_inputs=False)
    export_mat(tmp_path / "plant.mat", plant, model)
    export_controller_mat(controller, tmp_path / "controller.mat")
    x0 = np.zeros(plant.nstates)
    x0[list(plant.state_labels).index("p3")] = 0.01  # the chassis 1 cm up, let go
    steps, latency = 150, 0.01
    expected = _closed_loop_in_python(controller, plant, x0, steps, latency)
    script = textwrap.dedent(
        f"""
        P = load('{tmp_path / "plant.mat"}'); K = load('{tmp_path / "controller.mat"}');
        n = rows(P.A); m = 2; ts = K.Ts; L = K.latency;
        H = @(t) expm([P.A, P.B(:, 1:m); zeros(m, n + m)] * t);
        X = H(ts); Phi = X(1:n, 1:n);
        Xr = H(ts - L); Xl = H(L);
        Gnew = Xr(1:n, n+1:end); Gold = Xr(1:n, 1:n) * Xl(1:n, n+1:end);
        names = cellstr(P.output_names); inputs = cellstr(K.input_names);
        rows_ = cellfun(@(s) find(strcmp(names, s)), inputs);
        seat = find(strcmp(names, 'seat_acc'));
        x = zeros(n, 1); x(find(strcmp(cellstr(P.state_names), 'p3'))) = 0.01;
        xc = zeros(rows(K.A), 1); a_prev = zeros(m, 1); out = zeros({steps}, 1);
        for k = 1:{steps}
          y = P.C * x + P.D(:, 1:m) * a_prev;
          a = K.C * xc + K.D * y(rows_);
          xc = K.A * xc + K.B * y(rows_);
          out(k) = y(seat);
          x = Phi * x + Gnew * a + Gold * a_prev;
          a_prev = a;
        end
        printf('%.17g\\n', out);
        """
    )
    run = subprocess.run(
        ["octave", "--no-gui", "--quiet", "--eval", script],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    got = np.array([float(v) for v in run.stdout.split()])
    assert np.abs(expected).max() > 0.1  # the loop moves
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_the_command_writes_what_python_writes(recorded, tmp_path, capsys):
    from scenarios.cli import main

    code = main(
        [
            "export-controller",
            "hinf",
            "--mat",
            str(tmp_path / "k.mat"),
            "--c",
            str(tmp_path / "c"),
            "--json",
        ]
    )
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["measurements"] == list(recorded["hinf"][0].measurements)
    assert (tmp_path / "c" / "hinf.h").exists() and (tmp_path / "c" / "hinf.c").exists()
    ours = scipy.io.loadmat(export_controller_mat(recorded["hinf"][0], tmp_path / "py.mat"))
    theirs = scipy.io.loadmat(tmp_path / "k.mat")
    for key in "ABCD":
        np.testing.assert_array_equal(theirs[key], ours[key])


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["mpc", "--mat", "k.mat"], "--mat: controller 'mpc' is no linear law"),
        (["lq-preview", "--mat", "k.mat"], "'lq-preview' has no state-space form"),
        (["lqg"], "give --mat FILE.mat, --c DIR or both"),
        (["nope", "--mat", "k.mat"], "controller: 'nope' is not a design"),
        (["lqg", "--mat", "k.txt"], "--mat"),
    ],
)
def test_the_command_refuses_in_one_line(tmp_path, capsys, monkeypatch, argv, fragment):
    from scenarios.cli import main

    monkeypatch.chdir(tmp_path)
    try:
        code = main(["export-controller", *argv])
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and fragment in err, err
