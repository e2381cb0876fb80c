"""The generated C of the truck, compiled with the system C compiler, against the Python model."""

import json
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from scenarios.cli import main
from suspension import PaperRoad, TruckModel, simulate
from suspension.codegen import (
    CompilerNotFound,
    build_driver,
    compile_c,
    find_compiler,
    generate_c,
    run_driver,
)
from suspension.truck.formulations import StabilizedIndex2
from suspension.truck.signals import signal_function

pytestmark = pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler"
)

RTOL = 1e-12  # the bar for C against Python


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The paper's truck as C, compiled once: a shared library and the driver."""
    folder = tmp_path_factory.mktemp("truck_c")
    made = generate_c(folder, compile_driver=True)
    library = folder / "libtruck.so"
    compile_c([folder / "truck_model.c"], library, shared=True)
    load = lambda name: ca.external(name, str(library))
    return {"made": made, "folder": folder, "model": TruckModel(), "load": load}


def random_points(n, n_a, seed):
    """States, road inputs and forces of the size a road run sees."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.normal(scale=0.01, size=10)  # well short of the springs' bottoming
        qd = rng.normal(scale=0.3, size=10)
        u = np.r_[rng.normal(scale=0.02, size=2), rng.normal(scale=0.3, size=2)]
        yield np.r_[q, qd], u, rng.normal(scale=5e3, size=n_a)


def rel_err(c_value, py_value):
    """Largest difference relative to the largest entry (both finite: a NaN must not pass)."""
    c_value, py_value = np.array(ca.densify(ca.DM(c_value))), np.array(ca.densify(ca.DM(py_value)))
    assert np.all(np.isfinite(c_value)) and np.all(np.isfinite(py_value))
    return float(np.max(np.abs(c_value - py_value)) / np.max(np.abs(py_value)))


def test_rhs_and_its_jacobians_match_the_python_model(built):
    model, load = built["model"], built["load"]
    rhs, jac = load("truck_rhs"), load("truck_rhs_jacobian")
    q, qd, u, a = (ca.SX.sym(n, k) for n, k in (("q", 10), ("qd", 10), ("u", 4), ("a", 2)))
    xdot = model.state_space_rhs(q, qd, u, a)
    # the Jacobians by CasADi on the Python model's own function, in this test
    py_jac = ca.Function(
        "J", [q, qd, u, a], [ca.jacobian(xdot, ca.vertcat(q, qd)), ca.jacobian(xdot, u)]
    )
    py_jac_a = ca.Function("Ja", [q, qd, u, a], [ca.jacobian(xdot, a)])
    worst = 0.0
    for x, uu, aa in random_points(20, 2, seed=1):
        args = (x[:10], x[10:], uu, aa)
        A, Bu, Ba = jac(x, uu, aa)
        pA, pBu = py_jac(*args)
        for c_value, py_value in (
            (rhs(x, uu, aa), model.state_space_rhs(*args)),
            (A, pA),
            (Bu, pBu),
            (Ba, py_jac_a(*args)),
        ):
            worst = max(worst, rel_err(c_value, py_value))
    assert worst < RTOL


def test_c_jacobian_is_the_derivative_of_the_c_rhs(built):
    # an independent route: central differences of the compiled right-hand side
    rhs, jac = built["load"]("truck_rhs"), built["load"]("truck_rhs_jacobian")
    x, u, a = next(random_points(1, 2, seed=2))
    A = np.array(jac(x, u, a)[0])
    fd = np.zeros_like(A)
    for j in range(x.size):
        step = 1e-6 * max(1.0, abs(x[j]))
        e = np.zeros(x.size)
        e[j] = step
        fd[:, j] = (np.array(rhs(x + e, u, a)) - np.array(rhs(x - e, u, a))).ravel() / (2 * step)
    assert rel_err(fd, A) < 1e-7


def test_ggl_residual_and_jacobians_match_the_formulation(built):
    model, load = built["model"], built["load"]
    res, jac = load("truck_ggl_residual"), load("truck_ggl_jacobian")
    ggl = StabilizedIndex2(model)
    worst, at_solution = 0.0, 0.0
    for x, u, a in random_points(10, 2, seed=3):
        p, v = model.full_coordinates(x[:10], x[10:])  # on g = 0 and G v = 0
        xg = np.r_[np.array(p).ravel(), np.array(v).ravel()]
        zg = np.array(ggl.consistent_algebraic(xg, u, a)).ravel()
        ode = np.array(ca.Function("o", [], [ggl.equations(xg, zg, u, a)[0]])()["o0"]).ravel()
        # a consistent point with ẋ = ode solves the DAE: the residual vanishes
        at_solution = max(at_solution, float(np.abs(np.array(res(ode, xg, zg, u, a))).max()))
        # and anywhere, the Jacobian is the formulation's own iteration matrix minus F_ẏ
        rng = np.random.default_rng(4)
        zr = zg + rng.normal(scale=1e-3, size=zg.size)
        dr_dxdot, dr_dx, dr_dz = (np.array(m) for m in jac(ode, xg, zr, u, a))
        newton = ggl.newton_matrix(1.0, xg, zr, u, a)
        fydot = np.diag(np.r_[np.ones(ggl.n_x), np.zeros(ggl.n_z)])
        worst = max(worst, rel_err(np.hstack([dr_dx, dr_dz]), newton - fydot))
        assert np.array_equal(dr_dxdot, fydot[:, : ggl.n_x])
    assert worst < RTOL
    assert at_solution < 1e-8  # N: the residual's force rows are of order 1e5 N


def test_outputs_agree_with_the_signal_catalogue(built):
    model = built["model"]
    outputs = built["load"]("truck_outputs")
    names = [
        "seat_acc",
        "x13",
        "x23",
        "tyre_force_rear",
        "tyre_force_front",
        "tyre_load_rear",
        "tyre_load_front",
        "p9",
        "p10",
    ]
    catalogue = signal_function(model, names)  # accelerations from the index-1 system
    for x, u, a in random_points(5, 2, seed=5):
        p, v = model.full_coordinates(x[:10], x[10:])
        y = np.array(outputs(x, u, a)).ravel()
        expected = np.array(catalogue(p, v, u, a)).ravel()
        scale = np.maximum(np.abs(expected), 1e-3)
        assert np.all(np.abs(y[:-1] - expected) <= 1e-9 * scale)
        lam = float(model.accelerations(p, v, u, a)[1])
        assert y[-1] == pytest.approx(lam, rel=1e-9)


def test_c_road_is_the_paper_road(built):
    road = built["load"]("truck_road")
    model, t = built["model"], np.linspace(-0.5, 20.0, 401)
    expected = model.wheel_inputs(PaperRoad(), t)
    got = np.array([np.array(road(ti)).ravel() for ti in t])
    assert np.max(np.abs(got - expected)) < 1e-15


@pytest.fixture(scope="module")
def reference():
    """p9 every 10 ms for 5 s on the paper road, tight tolerances (error ~1e-13 m)."""
    result = simulate(
        TruckModel(), PaperRoad(), 5.0, "state-space", dt_out=0.01, rtol=1e-12, atol=1e-14
    )
    return result["p9"]


def test_driver_p9_converges_at_fourth_order_to_the_toolkit(built, reference):
    driver = built["made"].driver
    steps = (0.01, 0.005, 0.0025)
    runs = [run_driver(driver, h, 5.0, round(0.01 / h))[1] for h in steps]
    errors = [float(np.max(np.abs(p9 - reference))) for p9 in runs]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 12) & (ratios < 22)), (errors, ratios)  # 2^4 = 16
    # the step-size error estimate (Richardson) accounts for the whole error
    estimate = float(np.max(np.abs(runs[1] - runs[2]))) * 16 / 15
    assert 0.7 < errors[1] / estimate < 1.4
    assert errors[-1] < 1e-10


def test_driver_says_when_a_slope_jump_falls_inside_a_step(built):
    proc = subprocess.run(
        [str(built["made"].driver), "0.007", "0.21"], capture_output=True, text=True, check=True
    )
    assert "slope jumps at t = 0.15 s" in proc.stderr
    bad = subprocess.run([str(built["made"].driver), "-1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "h (step, s) must be a finite number > 0" in bad.stderr


def test_header_documents_the_order_and_units(built):
    header = (built["folder"] / "truck_model.h").read_text()
    model = built["model"]
    assert "#define TRUCK_NX 20" in header and "#define TRUCK_NA 2" in header
    assert f"#define TRUCK_X_P9 {model.state_space_indices.index(8)}" in header
    assert "#define TRUCK_X_P11 9" in header and "#define TRUCK_U_U_REAR_DOT 2" in header
    for line in ("[ 9] p11                rad", "[ 3] u_front_dot        m/s", "m7      = 11515"):
        assert line in header
    assert "#define TRUCK_LAMBDA_SCALE 1e-06" in header


def test_a_missing_compiler_is_one_clear_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(CompilerNotFound, match=r"\$CC=.*no-such-cc is not an executable"):
        find_compiler()
    out = tmp_path / "c"
    assert main(["codegen", str(out), "--compile"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("truck-suspension: error: CompilerNotFound: ")
    assert "cc, gcc, clang" in err[0] and not out.exists()  # nothing written


def test_existing_files_need_force_and_bad_folders_are_named(built, tmp_path, capsys):
    folder = str(built["folder"])
    with pytest.raises(SystemExit) as stop:
        main(["codegen", folder])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "DIR" in err and "already holds truck_model.c" in err and "--force" in err
    blocker = tmp_path / "file"
    blocker.write_text("")
    for target in (blocker, blocker / "sub"):
        with pytest.raises(SystemExit):
            main(["codegen", str(target)])
        assert "DIR" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"directory .* already holds truck_model.c"):
        generate_c(folder)
    with pytest.raises(TypeError, match="model must be a TruckModel"):
        generate_c(tmp_path / "x", model="truck")


def test_cli_writes_the_sources_and_says_how_to_build(tmp_path, capsys):
    assert main(["codegen", str(tmp_path / "c"), "--tyre-contact", "lift-off", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert [f.rsplit("/", 1)[1] for f in record["files"]] == [
        "truck_model.c",
        "truck_model.h",
        "main.c",
    ]
    assert "truck_ggl_jacobian" in record["functions"] and record["driver"] is None
    assert "'lift-off'" in (tmp_path / "c" / "truck_model.h").read_text()
    exe = build_driver(tmp_path / "c")
    t, p9 = run_driver(exe, 0.01, 0.5)
    assert t[-1] == pytest.approx(0.5) and np.all(np.isfinite(p9))
