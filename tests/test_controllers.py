import control
import numpy as np
import pytest

from controllers import (
    LQG,
    LQR,
    HInfinity,
    Passive,
    RideWeights,
    RoadDisturbance,
    Skyhook,
    make_controller,
)
from controllers.estimation.kalman import DEFAULT_SENSORS, estimator_plant
from controllers.hinf import generalized_plant
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, simulate
from suspension.analysis.linearization import linearize
from suspension.hardware.conditions import IDEAL
from suspension.roads import CosineBump, ISO8608Road


def test_lqr_riccati_solution_stabilises_the_plant(model):
    c = LQR(model)
    dp = c.design
    A_cl = dp.A - dp.B @ c.K
    assert np.all(np.linalg.eigvals(A_cl).real < 0)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(A_cl)), np.sort_complex(c.poles))
    # and it changes the plant: the open-loop poles are not the closed-loop ones
    assert not np.allclose(np.sort(np.linalg.eigvals(dp.A).real), np.sort(c.poles.real))


def test_hinf_gamma_bound_holds_on_the_closed_loop(model):
    c = HInfinity(model)
    CL = c.plant.lft(c.K, nu=model.n_a, ny=len(DEFAULT_SENSORS))
    assert np.all(CL.poles().real < 0)
    w = 2 * np.pi * np.geomspace(0.05, 200, 600)
    sv = np.asarray(control.singular_values_response(CL, w).magnitude)
    assert sv.max() <= c.gamma * (1 + 1e-6)
    assert 0 < c.gamma < 10


def test_hinf_order_reduction_keeps_a_stabilising_controller(model):
    full = HInfinity(model)
    reduced = HInfinity(model, order=16)
    assert reduced.K.nstates <= 16 < full.K.nstates
    CL = reduced.plant.lft(reduced.K, nu=2, ny=len(DEFAULT_SENSORS))
    assert np.all(CL.poles().real < 0)


def test_kalman_estimator_tracks_the_linear_plant(model):
    c = LQG(model)
    est = c.estimator
    assert np.all(np.abs(est.poles) < 1)
    A, B, G, C, _ = estimator_plant(model, DEFAULT_SENSORS, RoadDisturbance())
    d = control.c2d(control.ss(A, np.hstack([B, G]), C, 0), c.sample_time)
    Ad, Bd = np.asarray(d.A), np.asarray(d.B)
    rng = np.random.default_rng(0)
    x = np.zeros(A.shape[0])
    est.reset()
    err, amp = [], []
    for k in range(3000):
        w = rng.normal(size=2) * np.sqrt(RoadDisturbance().intensity / c.sample_time)
        est.advance(np.zeros(2), C @ x, np.zeros(2))
        x = Ad @ x + Bd @ np.r_[0.0, 0.0, w]
        if k > 500:
            keep = [2, 3, 12, 13]  # chassis heave, pitch and their rates
            err.append(est.x[keep] - x[keep])
            amp.append(x[keep])
    assert np.sqrt(np.mean(np.square(err))) < 0.3 * np.sqrt(np.mean(np.square(amp)))


def test_passive_controller_equals_the_open_loop_run(model):
    road = CosineBump(height=0.02, length=1.0, start=3.0, speed=15.0)
    run = run_closed_loop(
        model,
        road,
        Passive(model),
        2.0,
        formulation="state-space",
        rtol=1e-8,
        atol=1e-10,
        conditions=IDEAL,
    )
    open_loop = simulate(model, road, 2.0, "state-space", rtol=1e-8, atol=1e-10, dt_out=0.002)
    # two integration routes (restarted every sample vs one long run) at rtol 1e-8;
    # the long run must not step over the short bump
    assert np.max(np.abs(open_loop.p)) > 1e-3
    assert np.max(np.abs(run.result.p - open_loop.p)) < 1e-5 * np.max(np.abs(open_loop.p))


def test_skyhook_damps_the_chassis(model):
    road = CosineBump(height=0.03, length=2.0, start=2.0, speed=15.0)
    rms = {}
    for c in (Passive(model), Skyhook(model, 30e3)):
        res = run_closed_loop(
            model, road, c, 3.0, formulation="state-space", conditions=IDEAL
        ).result
        rms[c.name] = np.sqrt(np.mean(res.v[:, 2] ** 2))
        # a positive skyhook force pulls the chassis down when it moves up
    assert rms["skyhook"] < 0.8 * rms["passive"]


def test_saturation_is_enforced_and_counted(model):
    road = CosineBump(height=0.05, length=1.0, start=2.0, speed=15.0)
    run = run_closed_loop(
        model, road, LQR(model), 2.0, formulation="state-space", force_limit=500.0, conditions=IDEAL
    )
    assert np.max(np.abs(run.result.actuator_forces)) <= 500.0
    assert run.saturated_fraction > 0


def test_ggl_and_state_space_plants_give_the_same_closed_loop(model):
    road = CosineBump(height=0.02, length=1.0, start=2.0, speed=15.0)
    runs = [
        run_closed_loop(
            model, road, LQR(model), 1.5, formulation=f, rtol=1e-8, atol=1e-10, conditions=IDEAL
        )
        for f in ("ggl", "state-space")
    ]
    assert np.max(np.abs(runs[0].result.p[:, 8] - runs[1].result.p[:, 8])) < 1e-6
    assert np.max(np.abs(runs[0].result.actuator_forces - runs[1].result.actuator_forces)) < 1.0


def test_designs_improve_comfort_on_a_class_c_road(model):
    # short version of the README comparison: every design beats passive on a_w
    road = ISO8608Road("C", speed=20.0)
    score = {
        name: run_closed_loop(
            model,
            road,
            make_controller(name, model, conditions=IDEAL),
            6.0,
            formulation="state-space",
            skip=1.0,
            conditions=IDEAL,
        ).scorecard
        for name in ("passive", "lqr", "hinf")
    }
    for name in ("lqr", "hinf"):
        assert score[name].a_w < 0.85 * score["passive"].a_w
        assert score[name].actuator_rms < 15e3
        assert score[name].travel_within_limit


def test_controller_inputs_are_validated(model):
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid", model, conditions=IDEAL)
    with pytest.raises(ValueError, match="sample_time"):
        Passive(model, sample_time=0.0)
    with pytest.raises(ValueError, match="skyhook needs actuators"):
        Skyhook(TruckModel(actuators=("56",)))
    with pytest.raises(ValueError, match="effort"):
        RideWeights(effort=0.0)
    with pytest.raises(ValueError, match="drives actuators"):
        run_closed_loop(
            model, CosineBump(), Passive(TruckModel(actuators=("13",))), 1.0, conditions=IDEAL
        )
    with pytest.raises(ValueError, match="whole multiple"):
        run_closed_loop(
            model, CosineBump(), Passive(model, 0.01), 1.0, dt_out=0.003, conditions=IDEAL
        )


def test_generalized_plant_has_the_expected_channels(model):
    P = generalized_plant(model)
    n_w = 2 + len(DEFAULT_SENSORS)
    n_z = 5 + model.n_a
    assert P.ninputs == n_w + model.n_a and P.noutputs == n_z + len(DEFAULT_SENSORS)
    # D12 full column rank and D21 full row rank (the synthesis assumptions)
    D = np.asarray(P.D)
    assert np.linalg.matrix_rank(D[:n_z, n_w:]) == model.n_a
    assert np.linalg.matrix_rank(D[n_z:, :n_w]) == len(DEFAULT_SENSORS)
    assert linearize(model).nstates == 20


def test_make_controller_designs_lqg_and_hinf_for_the_road_given(model):
    # bug: LQG and H-infinity used to design for class C at 20 m/s whatever the road
    rough_slow = ISO8608Road("D", speed=10.0)
    for name in ("lqg", "hinf"):
        c = make_controller(name, model, rough_slow, conditions=IDEAL)
        assert c.road == RoadDisturbance.for_road(rough_slow)
        assert c.road.gd0 == pytest.approx(4 * RoadDisturbance().gd0)  # class D = 4 × class C
        assert c.road.speed == 10.0
    # and the design really depends on it: the Kalman gain differs from the class C design
    lqg_d = make_controller("lqg", model, rough_slow, conditions=IDEAL)
    lqg_c = make_controller("lqg", model, ISO8608Road("C", speed=20.0), conditions=IDEAL)
    assert np.max(np.abs(lqg_d.estimator.L - lqg_c.estimator.L)) > 0.1 * np.max(
        np.abs(lqg_c.estimator.L)
    )


def test_lqr_with_a_road_model_runs_and_uses_the_road(model):
    # bug: LQR(road=...) declared measurements that were not signals
    road = ISO8608Road("C", speed=20.0)
    informed = LQR(model, road=RoadDisturbance.for_road(road))
    assert informed.measurements[-3:] == ("u_rear", "u_front", "seat_acc")
    runs = {
        c.name + str(i): run_closed_loop(
            model, road, c, 4.0, formulation="state-space", skip=1.0, conditions=IDEAL
        ).scorecard
        for i, c in enumerate((LQR(model), informed))
    }
    # knowing the road height under the wheels is worth something
    assert runs["lqr1"].a_w < 0.9 * runs["lqr0"].a_w
