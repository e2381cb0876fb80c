"""The generated C of the truck (suspension/codegen/c_model.py), compiled with the system
C compiler, against the Python model.
"""

import shutil

import casadi as ca
import numpy as np
import pytest

from scenarios.cli import main
from suspension import PaperRoad
from suspension.codegen import generate_c
from suspension.codegen.c_model import OUTPUT_SIGNALS
from suspension.truck.formulations import StabilizedIndex2
from suspension.truck.signals import signal_function

RTOL = 1e-12  # the bar for C against Python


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


pytestmark = pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler"
)


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_outputs_agree_with_the_signal_catalogue(built):
    model = built["model"]
    outputs = built["load"]("truck_outputs")
    names = list(OUTPUT_SIGNALS)
    catalogue = signal_function(model, names)  # accelerations from the index-1 system
    for x, u, a in random_points(5, 2, seed=5):
        p, v = model.full_coordinates(x[:10], x[10:])
        y = np.array(outputs(x, u, a)).ravel()
        expected = np.array(catalogue(p, v, u, a)).ravel()
        scale = np.maximum(np.abs(expected), 1e-3)
        assert np.all(np.abs(y[:-1] - expected) <= 1e-9 * scale)
        lam = float(model.accelerations(p, v, u, a)[1])
        assert y[-1] == pytest.approx(lam, rel=1e-9)


@pytest.mark.slow
def test_c_road_is_the_paper_road(built):
    road = built["load"]("truck_road")
    model, t = built["model"], np.linspace(-0.5, 20.0, 401)
    expected = model.wheel_inputs(PaperRoad(), t)
    got = np.array([np.array(road(ti)).ravel() for ti in t])
    assert np.max(np.abs(got - expected)) < 1e-15


@pytest.mark.slow
def test_header_documents_the_order_and_units(built):
    header = (built["folder"] / "truck_model.h").read_text()
    model = built["model"]
    assert "#define TRUCK_NX 20" in header and "#define TRUCK_NA 2" in header
    assert f"#define TRUCK_X_P9 {model.state_space_indices.index(8)}" in header
    assert "#define TRUCK_X_P11 9" in header and "#define TRUCK_U_U_REAR_DOT 2" in header
    for line in ("[ 9] p11                rad", "[ 3] u_front_dot        m/s", "m7      = 11515"):
        assert line in header
    assert "#define TRUCK_LAMBDA_SCALE 1e-06" in header


@pytest.mark.slow
def test_the_command_replaces_its_own_files_and_bad_folders_are_named(built, tmp_path, capsys):
    # the command line replaces what it wrote (as every command does); Python's
    # generate_c asks for overwrite=True
    folder = tmp_path / "again"
    shutil.copytree(built["folder"], folder)
    (folder / "truck_model.c").write_text("/* an older file */")
    (folder / "mine.txt").write_text("not the toolkit's")
    assert main(["codegen", str(folder)]) == 0
    capsys.readouterr()
    assert (folder / "truck_model.c").read_text() == (built["folder"] / "truck_model.c").read_text()
    assert (folder / "mine.txt").read_text() == "not the toolkit's"
    folder = str(folder)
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
