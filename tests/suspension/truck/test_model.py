"""The truck model (suspension/truck/model.py): its Jacobians and state-space form, the
actuators and springs, the static equilibrium, and the options it refuses.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pytest
from oracle import NumpyStateSpace
from refusals import assert_refuses

import suspension
from suspension import ELEMENTS, TruckModel, TruckParameters

rng = np.random.default_rng(20261214)


def random_state(scale=0.03):
    return rng.normal(size=11) * scale, rng.normal(size=11) * scale * 10


def numeric(fn, *args):
    return np.array(fn(*args)).squeeze()


# the reference page's table (N)
REFERENCE_FEQ = {
    "10": 122654.2774,
    "20": 53925.7226,
    "13": -108429.7774,
    "23": -48039.7226,
    "34": 10265.1039,
    "43": 3027.4461,
    "35": 5597.4706,
    "53": 5193.5294,
    "56": 981.0,
    "37": -630038.5509,
}


REFERENCE_LAMBDA = -68000.7009


REFERENCE_F37_REST = -44961.4491


def eq_residual(model):
    p = np.zeros(11)
    f = np.array(model.applied_forces(p, p, np.zeros(4), np.zeros(model.n_a))).ravel()
    G = np.array(model.constraint_jacobian(p)).ravel()
    return f - G * model.equilibrium.lam


@pytest.fixture(scope="module")
def lift_off_model():
    return TruckModel(tyre_contact="lift-off")


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


def test_exact_jacobians_match_finite_differences(model):
    p, v = random_state()
    u = rng.normal(size=4) * 0.01
    a = rng.normal(size=2) * 1e3
    ps, vs, us, as_ = model.symbols
    f = model.applied_forces(ps, vs, us, as_)
    J = ca.Function("J", [ps, vs, us, as_], [ca.jacobian(f, ca.vertcat(ps, vs, us))])
    exact = numeric(J, p, v, u, a)
    y0 = np.concatenate([p, v, u])
    fd = np.empty_like(exact)
    for j in range(y0.size):
        h = 1e-6 * max(1.0, abs(y0[j]))
        yp, ym = y0.copy(), y0.copy()
        yp[j] += h
        ym[j] -= h
        fp = numeric(model.applied_forces, yp[:11], yp[11:22], yp[22:], a)
        fm = numeric(model.applied_forces, ym[:11], ym[11:22], ym[22:], a)
        fd[:, j] = (fp - fm) / (2 * h)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(exact - fd)) < 1e-6 * scale


def test_symbolic_state_space_matches_independent_numpy_transcription(model):
    road = rng.normal(size=4) * 0.01
    ref = NumpyStateSpace(model.equilibrium.Feq, lambda t: road)
    for _ in range(5):
        x = np.r_[rng.normal(size=10) * 0.02, rng.normal(size=10) * 0.3]
        casadi_rhs = numeric(model.state_space_rhs, x[:10], x[10:], road, np.zeros(2))
        numpy_rhs = ref(0.0, x)
        assert np.allclose(casadi_rhs, numpy_rhs, rtol=1e-10, atol=1e-9)


def test_state_space_multiplier_equals_index1_multiplier(model):
    # two routes to λ: elimination through the p10 equation and the KKT system
    q, qd = rng.normal(size=10) * 0.03, rng.normal(size=10) * 0.2
    u = rng.normal(size=4) * 0.01
    lam_ss = float(model.state_space_multiplier(q, qd, u, np.zeros(2)))
    p, v = model.full_coordinates(q, qd)
    _, lam_kkt = model.accelerations(p, v, u, np.zeros(2))
    assert lam_ss == pytest.approx(float(lam_kkt), rel=1e-10)
    # and full coordinates satisfy both constraints
    assert abs(float(model.constraint(p))) < 1e-14
    assert abs(float(model.constraint_jacobian(p) @ v)) < 1e-14


def test_reduced_mass_matrix_is_symmetric_positive_definite(model):
    M = numeric(model.state_space_mass_matrix, rng.normal(size=10) * 0.1)
    assert np.allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("arm", ["published", "consistent"])
def test_actuator_acts_through_its_elements_kinematics(arm):
    # virtual work: a force a_j in element j contributes −(∂x_j/∂p)ᵀ a_j to f
    m = TruckModel(actuators=ELEMENTS, f11_arm=arm)
    p, v = random_state()
    ps, vs, us, as_ = m.symbols
    B = numeric(
        ca.Function("B", [ps, vs, us, as_], [ca.jacobian(m.applied_forces(ps, vs, us, as_), as_)]),
        p,
        v,
        np.zeros(4),
        np.zeros(10),
    )
    X = numeric(
        ca.Function("X", [ps, us], [ca.jacobian(m.relative_displacement(ps, us), ps)]),
        p,
        np.zeros(4),
    )
    expected = -X.T
    if arm == "published":
        # the paper keeps only e37 cos p11 as the arm of F37 on the load pitch
        j37 = ELEMENTS.index("37")
        assert B[10, j37] == pytest.approx(m.parameters.e37 * np.cos(p[10]))
        expected[10, j37] = B[10, j37]
    assert np.allclose(B, expected, atol=1e-12)


def test_actuator_choice_is_validated():
    with pytest.raises(ValueError, match="actuators must be distinct force elements"):
        TruckModel(actuators=("13", "99"))
    with pytest.raises(ValueError, match="distinct"):
        TruckModel(actuators=("13", "13"))
    with pytest.raises(ValueError, match="f11_arm"):
        TruckModel(f11_arm="other")
    assert TruckModel(actuators="56").actuators == ("56",)


def test_pneumatic_spring_carries_static_load_and_stiffens(model):
    for e in ("13", "23"):
        assert model.pneumatic_force(0.0, e) == pytest.approx(model.equilibrium.Feq[e])
        # compression (x < 0) increases the compressive (negative) force, more and more
        f1, f2, f3 = (model.pneumatic_force(x, e) for x in (-0.05, -0.10, -0.15))
        assert f1 < model.equilibrium.Feq[e] and f3 - f2 < f2 - f1 < 0


def test_equilibrium_reproduces_the_reference_table(model):
    eq = model.equilibrium
    assert eq.lam == pytest.approx(REFERENCE_LAMBDA, rel=1e-6)
    for element, value in REFERENCE_FEQ.items():
        assert eq.Feq[element] == pytest.approx(value, rel=1e-6), element
    assert eq.rest_forces["37"] == pytest.approx(REFERENCE_F37_REST, rel=1e-6)


def test_equilibrium_residual_below_micro_newton_in_every_equation(model):
    # residual of the full nonlinear equations at p = v = 0 with the solved Feq
    assert eq_residual(model).shape == (11,)
    assert np.max(np.abs(eq_residual(model))) < 1e-6


def test_tyres_carry_the_whole_weight(model):
    P = model.parameters
    eq = model.equilibrium
    # vertical balance of the whole truck: only the tyres push on it
    assert -(eq.rest_forces["10"] + eq.rest_forces["20"]) == pytest.approx(
        P.total_mass * P.gravity, rel=1e-12
    )
    # the seat spring carries the seat
    assert eq.rest_forces["56"] == pytest.approx(-P.m6 * P.gravity)


def test_equilibrium_is_solved_not_stored():
    heavy = TruckModel(TruckParameters(m7=2 * 11515.0))
    base = TruckModel()
    assert heavy.equilibrium.lam != pytest.approx(base.equilibrium.lam, rel=1e-3)
    assert np.max(np.abs(eq_residual(heavy))) < 1e-6
    # the extra load goes through the tyres
    extra = -(heavy.equilibrium.rest_forces["10"] + heavy.equilibrium.rest_forces["20"]) + (
        base.equilibrium.rest_forces["10"] + base.equilibrium.rest_forces["20"]
    )
    assert extra == pytest.approx(11515.0 * 9.81, rel=1e-12)


def test_model_is_at_rest_at_equilibrium(model):
    w, lam = model.accelerations(np.zeros(11), np.zeros(11), np.zeros(4), np.zeros(2))
    assert np.max(np.abs(np.array(w))) < 1e-12
    assert float(lam) == pytest.approx(model.equilibrium.lam, rel=1e-12)


def test_equilibrium_is_that_of_the_paper_with_lift_off(lift_off_model):
    paper = TruckModel()
    assert np.max(np.abs(lift_off_model.equilibrium.residual)) < 1e-6
    assert lift_off_model.equilibrium.lam == pytest.approx(paper.equilibrium.lam, rel=1e-12)


API_CASES = [
    pytest.param(
        lambda: suspension.TruckModel(actuators=("99",)),
        ValueError,
        "actuators",
        id="model-actuator-99",
    ),
    pytest.param(
        lambda: suspension.TruckModel(actuators=("13", "13")),
        ValueError,
        "actuators",
        id="model-actuators-duplicated",
    ),
    pytest.param(
        lambda: suspension.TruckModel(parameters={"m1": 1.0}),
        TypeError,
        "parameters",
        id="model-parameters-dict",
    ),
    pytest.param(
        lambda: suspension.TruckModel(f11_arm="middle"),
        ValueError,
        "f11_arm",
        id="model-f11-arm-unknown",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    _model()  # built outside the timing
    assert_refuses(call, error, fragments)


def test_a_trucks_definition_names_everything_its_equations_are_made_from():
    from suspension.truck.end_stops import EndStops

    base = TruckModel()
    assert TruckModel().definition == base.definition and hash(base.definition)
    changed = [
        TruckModel(TruckParameters().replace(m7=7000.0)),
        TruckModel(actuators=("13",)),
        TruckModel(f11_arm="consistent"),
        TruckModel(tyre_contact="lift-off"),
        TruckModel(end_stops=EndStops()),
        TruckModel(end_stops=EndStops(clearance=0.09)),
    ]
    definitions = [base.definition] + [m.definition for m in changed]
    assert len(set(definitions)) == len(definitions)
    assert TruckModel(TruckParameters().replace(m7=7000.0)).definition == changed[0].definition

    class Subclass(TruckModel):  # may change the equations: no definition to share
        pass

    assert Subclass().definition is None
