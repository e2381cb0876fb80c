"""H-infinity robust to the payload (controllers/payload_hinf.py): the cover, robust
stability and the worst case, computed.
"""

import control
import numpy as np
import pytest

from controllers import design_names, get_design, make_controller
from controllers.design.payload_cover import (
    GRID_POINTS,
    fit_grid,
    fit_weight,
    loop_response,
    model_error,
)
from controllers.payload_hinf import (
    COVER_PAYLOADS,
    ROBUST_HINF_CONTROLLERS,
    RobustHInfinity,
    check_payloads,
    robust_hinf_controller,
    robust_synthesis,
)
from controllers.payload_lqg import PAYLOAD_GRID
from scenarios.loop import REALISTIC
from suspension import TruckModel
from suspension.hardware.conditions import IDEAL
from suspension.roads import ISO8608Road
from suspension.truck.payload import PAYLOAD_RANGE, with_payload

ROAD = ISO8608Road("C", speed=20.0)
NY, NU = 5, 2
MODES = ("realistic", "ideal")


def _make(name: str, payload: float, mode: str):
    """Controller ``name`` for the truck with ``payload``, as a realistic or ideal run builds it."""
    model = TruckModel(with_payload(None, payload))
    conditions = IDEAL if mode == "ideal" else REALISTIC
    return make_controller(name, model, ROAD, conditions=conditions)


@pytest.fixture(scope="module", params=MODES)
def designs(request):
    """(mode, robust, nominal, {payload: the payload's own hinf}) — built once per mode."""
    mode = request.param
    own = {m: _make("hinf", m, mode) for m in PAYLOAD_GRID}
    return mode, _make("hinf-robust", 2500.0, mode), _make("hinf-nominal", 2500.0, mode), own


def _closed_loop(controller_K, own_design):
    return own_design.plant.lft(controller_K, nu=NU, ny=NY)


@pytest.mark.slow
def test_robust_design_stabilises_every_payload_of_the_grid(designs):
    mode, robust, _, own = designs
    assert robust.name == "hinf-robust" and robust.sampled  # the sampled loop in either mode
    for m, design in own.items():
        abscissa = np.max(_closed_loop(robust.K, design).poles().real)
        assert abscissa < 0, f"{mode}: hinf-robust unstable on {m:g} kg ({abscissa:.3g})"
    # and the small-gain certificate holds on the nominal plant, recomputed by a sweep
    assert robust.design.rs_norm < 1
    G0 = loop_response(robust.plant, NY, NU, robust.cover.omega[1:-1])
    w = robust.cover.omega[1:-1]
    Kf = np.moveaxis(np.asarray(robust.K.frequency_response(w).frdata), -1, 0)
    Wf = np.abs(np.asarray(robust.cover.weight.frequency_response(w).frdata)).ravel()
    KS = Kf @ np.linalg.inv(np.eye(NY) - G0 @ Kf)
    assert np.max(Wf * np.linalg.norm(KS, ord=2, axis=(1, 2))) <= robust.design.rs_norm * 1.001


def _worst_ratio(K, own) -> tuple[float, dict]:
    """max over payloads of ‖F_l(P_m, K)‖∞ / ‖F_l(P_m, K_m)‖∞ (∞ if unstable)."""
    ratios = {}
    for m, design in own.items():
        CL = _closed_loop(K, design)
        unstable = np.max(CL.poles().real) >= 0
        norm = np.inf if unstable else control.system_norm(CL, p="inf")
        ratios[m] = norm / design.closed_loop_norm
    return max(ratios.values()), ratios


@pytest.mark.slow
def test_robust_design_has_the_better_worst_case_over_the_grid(designs):
    mode, robust, nominal, own = designs
    worst_robust, robust_ratios = _worst_ratio(robust.K, own)
    worst_nominal, nominal_ratios = _worst_ratio(nominal.K, own)
    # the full truck's design is its own on the full truck, and unstable on the empty one
    assert nominal_ratios[PAYLOAD_RANGE[1]] == pytest.approx(1.0, rel=1e-9)
    assert nominal_ratios[PAYLOAD_RANGE[0]] == np.inf
    assert np.isfinite(worst_robust) and worst_robust < worst_nominal, (mode, robust_ratios)
    # what robustness costs (measured: 1.25 realistic, 1.96 ideal, both on the full truck;
    # the plain hinf designed at the cover's centre has 1.31 and 1.42 and no certificate)
    assert worst_robust < 2.5, (mode, robust_ratios)


@pytest.mark.slow
def test_weight_bounds_the_model_error_on_a_denser_grid(designs):
    _, robust, _, _ = designs
    cover, plants = robust.cover, robust.cover_plants
    assert cover.payloads == COVER_PAYLOADS and set(PAYLOAD_GRID) <= set(cover.payloads)
    dense = fit_grid(plants, 10 * GRID_POINTS)
    # and 41 points across each light pole, finer than the cover's 5
    for P in plants:
        p = P.poles()
        zeta = -p.real / np.abs(p)
        for wn, z in zip(np.abs(p)[zeta < 0.1], zeta[zeta < 0.1]):
            dense = np.r_[dense, wn * (1 + max(z, 1e-4) * np.linspace(-3, 3, 41))]
    dense = np.unique(dense)  # sorted: python-control's responses come sorted by frequency
    assert dense.size > 8 * cover.omega.size
    i0 = cover.payloads.index(cover.nominal)
    bound = model_error([loop_response(P, NY, NU, dense) for P in plants], i0)
    finite = np.isfinite(dense)
    W = np.abs(np.asarray(cover.weight.frequency_response(dense[finite]).frdata)).ravel()
    w_inf = abs(cover.weight.num[0][0][0] / cover.weight.den[0][0][0])
    assert np.all(W >= bound[finite]) and w_inf >= bound[~finite].max()
    # stable and minimum-phase, so Δ = E / w is a stable perturbation
    assert np.all(cover.weight.poles().real < 0) and np.all(cover.weight.zeros().real < 0)
    # a fit, not a constant above everything: its mean log-gap over l is under half the constant's
    gap = np.mean(np.log(W) - np.log(bound[finite]))
    assert gap < 0.5 * np.mean(np.log(bound.max()) - np.log(bound[finite]))


@pytest.mark.slow
def test_nominal_is_the_centre_of_the_cover(designs):
    _, robust, _, _ = designs
    plants, omega = robust.cover_plants, robust.cover.omega
    responses = [loop_response(P, NY, NU, omega) for P in plants]
    peaks = [model_error(responses, i).max() for i in range(len(plants))]
    assert robust.nominal_payload == COVER_PAYLOADS[int(np.argmin(peaks))]
    assert min(peaks) < 0.8 * peaks[-1]  # the full truck is a worse centre


def test_hinf_nominal_is_the_full_trucks_design_on_any_truck():
    nominal = _make("hinf-nominal", 4750.0, "realistic")
    full = _make("hinf", PAYLOAD_RANGE[1], "realistic")
    assert nominal.name == "hinf-nominal"
    np.testing.assert_allclose(nominal._A, full._A)
    np.testing.assert_allclose(nominal._D, full._D)
    own = _make("hinf", 4750.0, "realistic")
    assert not np.allclose(own._D, full._D)  # plain hinf designs on the truck it is given


def test_names_are_registered():
    for name in ROBUST_HINF_CONTROLLERS:
        assert name in design_names() and get_design(name).weights == get_design("hinf").weights


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda m: RobustHInfinity(m, payloads=[]), r"payloads must be two or more .*2500, 11515"),
        (lambda m: RobustHInfinity(m, payloads=[2000.0, 5000.0]), r"payloads .*\[2500, 11515\]"),
        (lambda m: RobustHInfinity(m, payloads=[3000.0, 3000.0]), "two or more distinct"),
        (lambda m: RobustHInfinity(m, payloads="heavy"), "payloads must be"),
        (lambda m: RobustHInfinity(m, nominal=3000.0), "nominal must be None or one of"),
        (
            lambda m: RobustHInfinity(m, weight_order=7),
            r"weight_order must be an integer in \(0, 1, 2, 3\)",
        ),
        (lambda m: RobustHInfinity(m, weight_order=True), "weight_order must be an integer"),
        (lambda m: RobustHInfinity(m, weight_order=2.0), "weight_order must be an integer"),
        (lambda m: RobustHInfinity(m, sensors="seat_acc"), "sensors must be a sequence"),
        (lambda m: RobustHInfinity(m, sensors=[]), "sensors must be a sequence"),
        (lambda m: RobustHInfinity(m, actuator_tau=-0.1), "actuator_tau must be .* >= 0 s"),
        (lambda m: robust_hinf_controller("hinf-best", m), "unknown robust H-infinity"),
        (lambda m: check_payloads([2500.0, float("nan")]), "payloads must be"),
        (lambda m: fit_weight(np.ones(3), np.ones(3), order=5), "order must be one of"),
        (lambda m: fit_weight(np.ones(3), np.ones(3), margin=-1), r"margin .*\[0, 1\]"),
        (lambda m: fit_weight(np.ones(3), np.ones(2)), "bound must be"),
        (lambda m: robust_synthesis(None, None, NY, NU, d_scales=[0.0]), "d_scales must be"),
    ],
)
def test_bad_input_raises_naming_the_parameter(make, match):
    with pytest.raises(ValueError, match=match):
        make(TruckModel())


def test_payloads_may_be_any_iterable_of_masses():
    assert check_payloads(range(2500, 11516, 4500)) == (2500.0, 7000.0, 11500.0)
    assert check_payloads(m for m in (4000.0, 3000.0)) == (3000.0, 4000.0)


@pytest.mark.slow
def test_the_robust_controller_is_stable_on_its_own_and_never_winds_up():
    # at 15 m/s the synthesis once took a controller with unstable poles: whenever the
    # force limit opened the loop it wound up, and the command sat at the limit 94 % of
    # the time (infeasible); a design for a limited actuator takes stable ones only
    from scenarios.loop import design_and_run

    model, road = TruckModel(), ISO8608Road("C", speed=15.0, length=300.0)
    robust = make_controller("hinf-robust", model, road, conditions=REALISTIC)
    assert np.all(np.real(robust.design.K.poles()) < 0)
    run = design_and_run("hinf-robust", model, road, 8.0, REALISTIC, engine="fixed-step")
    assert run.infeasible is None and run.saturated_fraction < 0.01
