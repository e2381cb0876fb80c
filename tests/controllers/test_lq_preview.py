"""The LQ optimal preview controller (controllers/lq_preview.py): its gains, its physics
and its inputs.
"""

import control
import numpy as np
import pytest

from controllers.design.ride_cost import RideWeights
from controllers.lq_preview import (
    ESTIMATED_STATES,
    ROAD_LEAK_HZ,
    LQPreview,
    preview_lq_design,
    sampled_ride_cost,
)
from controllers.lqr import LQR, lqr_design
from controllers.mpc import MPC_WEIGHTS
from controllers.road_knowledge import ExactRoad, RoadKnowledge
from scenarios.loop.runner import run_closed_loop
from suspension.analysis.linearization import state_names
from suspension.hardware.actuator import IDEAL_ACTUATOR, Actuation
from suspension.hardware.conditions import IDEAL
from suspension.hardware.sensors import SensorSet
from suspension.roads import CosineBump, FlatRoad, ISO8608Road

T = 0.01
WEIGHTS = RideWeights()
BUMP = CosineBump(height=0.05, length=3.0, start=1.0, speed=20.0)
#: The realistic actuator's time constant (s): 10 Hz.
TAU = 1 / (2 * np.pi * 10)


@pytest.fixture(scope="module")
def design(model):
    return preview_lq_design(model, WEIGHTS, T, 50)


class SpyRoad(RoadKnowledge):
    """A road knowledge that records what it was asked, with a fixed answer."""

    def __init__(self, value=(0.0, 0.0, 0.0, 0.0)):
        self.value, self.asked = np.asarray(value, dtype=float), []

    def wheel_inputs(self, times):
        self.asked.append(np.asarray(times, dtype=float).copy())
        return np.tile(self.value, (len(times), 1))


def _augmented_gains(d, model):
    """The LQR of the state with a shift register of the road ahead (python-control dlqr)."""
    n, na, np_ = d.Phi.shape[0], model.n_a, d.preview_samples
    nd, fs = 4 * (np_ + 1), d.weights.force_scale
    A = np.zeros((n + nd, n + nd))
    A[:n, :n], A[:n, n : n + 4] = d.Phi, d.Gamma_d
    A[n : n + nd - 4, n + 4 :] = np.eye(nd - 4)  # the register shifts; flat beyond the preview
    B = np.vstack([d.Gamma, np.zeros((nd, na))])
    H, _ = sampled_ride_cost(d.plant, d.weights, d.sample_time)
    Q = np.zeros((n + nd, n + nd))
    Q[:n, :n], Q[:n, n : n + 4], Q[n : n + 4, :n] = d.Q, d.M, d.M.T
    Q[n : n + 4, n : n + 4] = H[n + na :, n + na :]
    N = np.zeros((n + nd, na))
    N[:n], N[n : n + 4] = d.N, d.L.T
    K, _, _ = control.dlqr(A, B * fs, Q, d.R * fs**2, N * fs)
    return np.asarray(K) * fs


def _check_against_the_register(d, model, tol=1e-8):
    K = _augmented_gains(d, model)
    n = d.Phi.shape[0]
    Kd = np.concatenate(list(d.Kd), axis=1)
    assert np.abs(K[:, :n] - d.K).max() <= tol * np.abs(d.K).max()
    assert np.abs(K[:, n:] - Kd).max() <= tol * np.abs(Kd).max()


@pytest.mark.slow
def test_feedforward_gains_match_the_lqr_of_the_state_with_a_road_register(model):
    d = preview_lq_design(model, WEIGHTS, T, 30)
    _check_against_the_register(d, model)
    # the gains are not trivially zero: the road 0.1 s ahead still counts
    assert np.abs(d.Kd[10]).max() > 0.1 * np.abs(d.Kd).max()


def test_lag_aware_gains_match_the_register_lqr_and_know_the_force_comes_late(model):
    # the realistic loop's design: 50 Hz, the forces lagging their commands
    Ts = 0.02
    d = preview_lq_design(model, WEIGHTS, Ts, 12, actuator_tau=TAU)
    assert d.plant.n_actuator == model.n_a and d.K.shape[1] == d.Phi.shape[0]
    _check_against_the_register(d, model)
    # on the lagging truck the lag-aware gains ride a bump at a lower cost than the
    # gains of an instant force (measured: 0.77 of it with 0.5 s of preview)
    aware = preview_lq_design(model, WEIGHTS, Ts, 25, actuator_tau=TAU)
    instant = preview_lq_design(model, WEIGHTS, Ts, 25)
    H, _ = sampled_ride_cost(aware.plant, WEIGHTS, Ts)
    nt, na = aware.plant.n_truck, model.n_a
    road = np.asarray(BUMP.wheel_inputs(Ts * np.arange(330), model.wheelbase))
    cost = {}
    for name, design in (("aware", aware), ("instant", instant)):
        x, J = np.zeros(aware.Phi.shape[0]), 0.0
        for k in range(300):
            # the instant design reads the truck and W_k states, not the forces
            seen = x if name == "aware" else np.r_[x[:nt], x[nt + na :]]
            a = -design.K @ seen - np.einsum("jad,jd->a", design.Kd, road[k : k + 26])
            xi = np.r_[x, a, road[k]]
            J += xi @ H @ xi
            x = aware.Phi @ x + aware.Gamma @ a + aware.Gamma_d @ road[k]
        cost[name] = J
    assert cost["aware"] < 0.9 * cost["instant"], cost


def test_lag_aware_design_tends_to_the_continuous_lqr_with_the_lag(model):
    lq = lqr_design(model, WEIGHTS, actuator_tau=TAU)
    d = preview_lq_design(model, WEIGHTS, 0.0005, 0, actuator_tau=TAU)
    assert np.linalg.norm(d.K - lq.K) < 0.02 * np.linalg.norm(lq.K)


def test_sampled_design_tends_to_the_continuous_lqr(model):
    lq = lqr_design(model, WEIGHTS)
    err = {}
    for Ts in (0.002, 0.0005):
        d = preview_lq_design(model, WEIGHTS, Ts, 0)
        err[Ts] = np.linalg.norm(d.K - lq.K) / np.linalg.norm(lq.K)
        # the sampled cost is the integral of the continuous one: P is the LQR's S
        assert np.linalg.norm(d.P - lq.S) <= 1e-4 * np.linalg.norm(lq.S)
    assert err[0.0005] < 0.02
    assert err[0.0005] < 0.4 * err[0.002]  # first order in the sample time


def _linear_cost(d, road, model, used, steps=800):
    """Sampled ride cost of the linear closed loop using ``used`` samples of road ahead."""
    H, _ = sampled_ride_cost(d.plant, WEIGHTS, T)
    road_in = np.asarray(road.wheel_inputs(T * np.arange(steps + 60), model.wheelbase))
    x, J = np.zeros(d.Phi.shape[0]), 0.0
    for k in range(steps):
        a = -d.K @ x
        for j in range(used + 1):  # used = -1: no road information at all
            a = a - d.Kd[j] @ road_in[k + j]
        xi = np.r_[x, a, road_in[k]]
        J += xi @ H @ xi
        x = d.Phi @ x + d.Gamma @ a + d.Gamma_d @ road_in[k]
    return J


@pytest.mark.slow
def test_preview_lowers_the_ride_cost_of_the_linear_loop(model, design):
    J = {n: _linear_cost(design, BUMP, model, n) for n in (-1, 0, 10, 25, 50)}
    assert J[-1] > J[0] > J[10] > J[25] > J[50]  # more road ahead, lower cost
    assert J[50] < 0.6 * J[-1]
    iso = ISO8608Road("C", speed=20.0, seed=1)
    assert _linear_cost(design, iso, model, 50) < 0.5 * _linear_cost(design, iso, model, -1)


@pytest.mark.slow
def test_preview_beats_the_lqr_on_the_nonlinear_truck(model):
    road = ISO8608Road("C", speed=20.0, seed=0)
    know = ExactRoad(road, model.wheelbase)
    runs = {
        c.name: run_closed_loop(
            model, road, c, 4.0, engine="fixed-step", skip=1.0, conditions=IDEAL
        ).scorecard
        for c in (LQR(model, WEIGHTS), LQPreview(model, WEIGHTS, know))
    }
    assert runs["lq-preview"].a_w < 0.7 * runs["lqr"].a_w


def test_forces_come_from_the_road_knowledge_alone(model, design):
    spy = SpyRoad((0.01, 0.02, 0.1, -0.1))
    c = LQPreview(model, WEIGHTS, spy)
    assert c.name == "lq-preview" and c.estimator_name is None
    assert list(c.measurements) == state_names(model) + ["seat_acc"]
    y = np.zeros(len(c.measurements))
    y[2] = 1e-3
    a = c.update(0.3, y)
    assert np.allclose(spy.asked[0], np.r_[0.3, 0.3 + T * np.arange(51)])  # now, then ahead
    x = np.r_[y[:20], np.zeros(design.K.shape[1] - 20)]
    expected = -design.K @ x - design.feedforward.sum(axis=0) @ spy.value
    assert np.allclose(a, expected, rtol=1e-10, atol=1e-9)
    flat = LQPreview(model, WEIGHTS, SpyRoad())
    assert np.allclose(flat.update(0.3, y), -design.K @ x)
    assert not np.allclose(a, -design.K @ x, rtol=0.01)


@pytest.mark.slow
def test_kalman_mode_reads_only_its_sensors_and_estimates(model):
    road = ISO8608Road("C", speed=20.0, seed=1)
    know = ExactRoad(road, model.wheelbase)
    c = LQPreview(model, WEIGHTS, know, estimator="kalman")
    assert c.estimator_name == "kalman"
    assert "p3" not in c.measurements and "seat_acc" in c.measurements
    ideal = LQPreview(model, WEIGHTS, know)
    runs = {
        k: run_closed_loop(model, road, ctl, 2.5, engine="fixed-step", skip=0.0, conditions=IDEAL)
        for k, ctl in (("kalman", c), ("ideal", ideal))
    }
    assert set(c.estimate()) == set(ESTIMATED_STATES) and ideal.estimate() is None
    # noise-free sensors and the exact road: the estimate follows the truck
    # (measured: errors 1.5 … 20 % of each velocity's RMS)
    errors = runs["kalman"].estimation_error_rms
    assert errors and set(errors) <= set(ESTIMATED_STATES)
    for name, err in errors.items():
        assert err < 0.3 * np.sqrt(np.mean(runs["kalman"].result[name] ** 2)), name
    a_w = {k: r.scorecard.a_w for k, r in runs.items()}
    assert a_w["kalman"] < 1.15 * a_w["ideal"]


@pytest.mark.parametrize("tau", [0.0, TAU])
def test_the_estimator_converges_on_its_own_linear_model(model, tau):
    c = LQPreview(model, WEIGHTS, SpyRoad(), estimator="kalman", actuator_tau=tau)
    est, rng = c.estimator, np.random.default_rng(0)
    assert est.biased == ("seat_acc", "a1", "a2")
    assert est.n_plant == 20 + (model.n_a if tau else 0)
    assert est.Phi.shape[0] == est.n_plant + 3 + model.n_a
    # the truck displaced, the forces at rest, a biased seat accelerometer and force
    # offsets of 300 and −200 N; the estimate at rest
    x = np.r_[rng.normal(0, 0.01, 20), np.zeros(est.n_plant - 20), 0.05, 0, 0, 0.03, -0.02]
    a_prev, errors = np.zeros(model.n_a), []
    for k in range(2000):
        d = np.array([0.01 * np.sin(0.1 * k), 0.0, 0.001 * np.cos(0.1 * k), 0.0])
        a = rng.normal(0, 1e3, model.n_a)
        y = est.C @ x + est.D @ a_prev + est.F @ d
        est.advance(a, y, a_prev, d)
        x = est.Phi @ x + est.Gamma @ a + est.Gamma_d @ d
        a_prev = a
        errors.append(np.abs(est.x - x).max())
    assert errors[-1] < 1e-2 * errors[0]
    assert est.bias()["seat_acc"] == pytest.approx(0.05, abs=1e-3)
    # the slowest estimator poles are the axle accelerometers' biases (a time constant
    # of some 100 s: the preview's error drowns the axles' low frequencies), then the
    # engine's 7.3 Hz mode (damping 0.005)
    slow = np.sort(np.abs(est.poles))[::-1]
    assert slow[0] < 1 and slow[2] < 0.999


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"preview_time": 0.0}, ValueError, "preview_time must be a finite number > 0"),
        ({"preview_time": -0.5}, ValueError, "preview_time must be a finite number > 0"),
        ({"preview_time": float("nan")}, ValueError, "preview_time"),
        ({"preview_time": 0.255}, ValueError, "whole multiple of the sample_time"),
        ({"preview_time": 0.005}, ValueError, "whole multiple of the sample_time"),
        ({"road_knowledge": None}, TypeError, "road_knowledge must be a RoadKnowledge"),
        ({"road_knowledge": FlatRoad()}, TypeError, "road_knowledge must be a RoadKnowledge"),
        ({"estimator": "ekf"}, ValueError, "estimator must be None or 'kalman'"),
        ({"estimator": "kalman", "sensors": ("x13", "x23")}, ValueError, "seat_acc"),
        ({"sample_time": 0.0}, ValueError, "sample_time must be a finite number > 0"),
        ({"weights": "comfort"}, TypeError, "weights must be a RideWeights"),
        ({"estimator": "kalman", "road_error": (0.0, 0.05)}, ValueError, "road_error must be two"),
        ({"estimator": "kalman", "road_error": 0.01}, ValueError, "road_error must be two"),
        ({"latency": -0.001}, ValueError, "latency must be a finite number >= 0 s"),
        ({"latency": "late"}, ValueError, "latency must be a finite number >= 0 s"),
        ({"actuator_tau": -0.01}, ValueError, "actuator_tau must be a finite number >= 0 s"),
        ({"actuator_tau": float("nan")}, ValueError, "actuator_tau must be a finite number >= 0"),
        ({"actuator_tau": "fast"}, ValueError, "actuator_tau must be a finite number >= 0"),
        ({"bias_drift": -1.0}, ValueError, "bias_drift must be a finite number >= 0"),
        ({"force_drift": float("inf")}, ValueError, "force_drift must be a finite number >= 0"),
    ],
)
def test_bad_inputs_are_refused_with_the_parameter_named(model, kwargs, error, match):
    args = {"road_knowledge": SpyRoad(), **kwargs}
    with pytest.raises(error, match=match):
        LQPreview(model, **args)


def test_bad_road_knowledge_answers_and_design_inputs_are_refused(model):
    class Short(SpyRoad):
        def wheel_inputs(self, times):
            return np.zeros((3, 4))

    c = LQPreview(model, WEIGHTS, Short())
    with pytest.raises(RuntimeError, match="expected \\(52, 4\\)"):
        c.update(0.0, np.zeros(len(c.measurements)))
    with pytest.raises(ValueError, match="preview_samples must be an integer >= 0"):
        preview_lq_design(model, WEIGHTS, T, -1)


@pytest.mark.slow
def test_latency_is_predicted_across(model):
    """A force acting one sample late: predicted across, it costs almost nothing."""
    road = ISO8608Road("C", speed=20.0, seed=2)
    know = ExactRoad(road, model.wheelbase)

    def a_w(plant_latency, controller_latency, estimator=None):
        c = LQPreview(model, WEIGHTS, know, latency=controller_latency, estimator=estimator)
        act = Actuation(actuator=IDEAL_ACTUATOR, latency=plant_latency)
        sensors = None if estimator is None else SensorSet(noise_scale=0.0)
        conditions = IDEAL.replace(actuation=act, sensors=sensors)
        run = run_closed_loop(
            model, road, c, 3.0, engine="fixed-step", skip=0.5, conditions=conditions
        )
        return run.scorecard.a_w

    prompt, compensated, naive = a_w(0.0, 0.0), a_w(T, T), a_w(T, 0.0)
    assert compensated < 1.015 * prompt  # measured: +0.4 %
    assert naive > 1.03 * prompt  # measured: +5.6 %
    # three samples and more: the commands in flight predicted across, one by one
    late = 3.6 * T
    assert a_w(late, late) < 1.05 * prompt < a_w(late, 0.0) / 1.1
    # the estimator too knows when each force acted (the sensors see the one before)
    assert a_w(T, T, "kalman") < 1.03 * a_w(0.0, 0.0, "kalman")


@pytest.mark.slow
def test_kalman_mode_holds_under_the_mpc_ride_cost(model):
    """The lighter travel weight moves the truck more: the estimator must stay put."""
    road = ISO8608Road("C", speed=20.0, seed=0)
    know, weights = ExactRoad(road, model.wheelbase), MPC_WEIGHTS.replace(rate=0.0)
    exact = SensorSet(noise_scale=0.0)
    a_w = {
        est: run_closed_loop(
            model,
            road,
            LQPreview(model, weights, know, estimator=est),
            4.0,
            engine="fixed-step",
            skip=1.0,
            conditions=IDEAL.replace(sensors=None if est is None else exact),
        ).scorecard.a_w
        for est in (None, "kalman")
    }
    # with the chassis accelerometers as sensors it ran away: 0.35 against 0.037
    assert a_w["kalman"] < 1.6 * a_w[None]


@pytest.mark.parametrize(("estimator", "gain"), [(None, 0.96), ("kalman", 0.85)])
def test_the_lag_aware_controller_rides_the_lagging_truck_better(model, estimator, gain):
    """The 10 Hz actuator, no latency: modelled, the lag costs less ride comfort.

    Without an estimator the controller runs its own model of the forces from the
    commands it applied; the estimator carries them as states.
    """
    road = ISO8608Road("C", speed=20.0, seed=2)
    know = ExactRoad(road, model.wheelbase)
    sensors = None if estimator is None else SensorSet(noise_scale=0.0)
    conditions = IDEAL.replace(actuation=Actuation(latency=0.0), sensors=sensors)
    a_w = {}
    for tau in (0.0, TAU):
        c = LQPreview(model, WEIGHTS, know, estimator=estimator, actuator_tau=tau)
        run = run_closed_loop(
            model, road, c, 4.0, engine="fixed-step", skip=0.5, conditions=conditions
        )
        a_w[tau] = run.scorecard.a_w
    # measured: 0.0807 against 0.0858 without an estimator, 0.0819 against 0.110 with
    assert a_w[TAU] < gain * a_w[0.0], a_w


@pytest.mark.parametrize("tau", [0.0, TAU])
@pytest.mark.parametrize(("leak", "share"), [(0.0, 1e-6), (ROAD_LEAK_HZ, 0.05)])
def test_a_road_raised_by_a_constant_is_a_steady_state_without_force(model, tau, leak, share):
    """Beyond the preview the road keeps its last heights (K_∞; held flat without a leak):
    the truck raised with a raised road, which the passive truck settles to, asks for no
    force (with the road model's 0.05 Hz leak: a few per cent of it) — where the classical
    gains, taking the road as zero beyond the preview, push against a drifting sensor's
    offset (11 kN for 30 mm)."""
    d = preview_lq_design(model, WEIGHTS, 0.02, 12, actuator_tau=tau, beyond_leak_hz=leak)
    raised = np.array([0.03, 0.03, 0.0, 0.0])  # 30 mm, both wheels, no slope
    n = d.Phi.shape[0]
    x = np.linalg.solve(np.eye(n) - d.Phi, d.Gamma_d @ raised)  # no force: all raised
    assert x[:2] == pytest.approx([0.03, 0.03], rel=1e-6)  # the axles sit 30 mm higher
    force = -d.K @ x - np.einsum("jad,d->a", d.feedforward, raised)
    classical = -d.K @ x - np.einsum("jad,d->a", d.Kd, raised)
    assert np.abs(force).max() < share * np.abs(classical).max()
    assert np.abs(classical).max() > 100.0  # newtons the zero-beyond design would push


def test_an_ill_posed_weight_is_the_toolkits_design_failure_not_scipys():
    """comfort = 1e9 escaped as SciPy's "Reordering of (A, B) failed" ValueError, where
    the same weight on lqr, lqg, hinf and mpc gives DesignFailed."""
    from controllers import DesignFailed, get_design, make_controller
    from scenarios.loop import REALISTIC
    from suspension import ISO8608Road, TruckModel

    weights = get_design("lq-preview").default_weights(REALISTIC).replace(comfort=1e9)
    road = ISO8608Road("C", speed=20.0, length=100.0)
    with pytest.raises(DesignFailed, match=r"lq-preview.*Riccati equation has no solution"):
        make_controller("lq-preview", TruckModel(), road, weights=weights)
