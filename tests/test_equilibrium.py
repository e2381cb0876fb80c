import numpy as np
import pytest

from suspension import TruckModel, TruckParameters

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


def eq_residual(model):
    p = np.zeros(11)
    f = np.array(model.applied_forces(p, p, np.zeros(4), np.zeros(model.n_a))).ravel()
    G = np.array(model.constraint_jacobian(p)).ravel()
    return f - G * model.equilibrium.lam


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
