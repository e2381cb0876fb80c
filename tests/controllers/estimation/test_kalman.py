"""The Kalman estimator (controllers/estimation/kalman.py) on its own linear plant."""

import control
import numpy as np
import pytest

from controllers import LQG, RoadDisturbance
from controllers.estimation.kalman import (
    DEFAULT_NOISE,
    DEFAULT_SENSORS,
    DiscreteEstimator,
    estimator_plant,
    is_accelerometer,
)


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


def test_the_filtered_estimate_takes_in_this_samples_measurement(model):
    # current (filter) form: the same predictions as the predictor form (L = A M), and an
    # estimate at the sample that uses its measurement, with a smaller error than the
    # prediction's on the same noisy plant
    c = LQG(model)
    est = c.estimator
    np.testing.assert_allclose(est.Ad @ est.M, est.L, rtol=1e-9, atol=1e-12)
    A, B, G, C, _ = estimator_plant(model, DEFAULT_SENSORS, RoadDisturbance())
    d = control.c2d(control.ss(A, np.hstack([B, G]), C, 0), c.sample_time)
    Ad, Bd = np.asarray(d.A), np.asarray(d.B)
    sigma = np.array([0.05, 0.05, 0.02, 1e-3, 1e-3])  # the design's DEFAULT_NOISE
    rng = np.random.default_rng(1)
    x = np.zeros(A.shape[0])
    est.reset()
    predicted, filtered = [], []
    keep = [2, 3, 12, 13]  # chassis heave, pitch and their rates
    for k in range(3000):
        y = C @ x + sigma * rng.normal(size=sigma.size)
        x_filtered = est.filtered(y, np.zeros(2))
        if k > 500:
            predicted.append(est.x[keep] - x[keep])
            filtered.append(x_filtered[keep] - x[keep])
        est.advance(np.zeros(2), y, np.zeros(2))
        w = rng.normal(size=2) * np.sqrt(RoadDisturbance().intensity / c.sample_time)
        x = Ad @ x + Bd @ np.r_[0.0, 0.0, w]
    rms = lambda e: np.sqrt(np.mean(np.square(e), axis=0))
    assert np.all(rms(filtered) < rms(predicted))


def test_an_lqg_command_answers_its_own_samples_measurement(model):
    # the command at a sample reads that sample's measurement (predictor form ignored it)
    forces = []
    for bump in (0.0, 0.5):
        c = LQG(model)
        c.reset()
        y = np.zeros(len(c.measurements))
        y[c.measurements.index("chassis_acc")] = bump
        forces.append(c.update(0.0, y))
    assert np.max(np.abs(forces[1] - forces[0])) > 1.0


# --- the accelerometer biases and force offsets -------------------------------------------

REALISTIC_TAU = 1 / (2 * np.pi * 10)  # the realistic actuator: 10 Hz


def _estimator(model, **options) -> DiscreteEstimator:
    """The realistic loop's estimator: 50 Hz, 10 ms latency, the 10 Hz actuator."""
    return DiscreteEstimator(
        model, DEFAULT_SENSORS, None, RoadDisturbance(), 0.02, 0.01, REALISTIC_TAU, **options
    )


def _biased_linear_run(model, est, bias, seconds, seed=0):
    """Run ``est`` on its own linear truck (at rest forces) whose accelerometers read
    ``bias`` (by sensor) too.

    The truck is driven by the road the estimator expects and the sensors have
    the design's noise; returns the truth and the predictions, one row a sample.
    """
    T = 0.02
    A, B, G, C, _ = estimator_plant(model, DEFAULT_SENSORS, RoadDisturbance(), REALISTIC_TAU)
    d = control.c2d(control.ss(A, np.hstack([B, G]), C, 0), T)
    Ad, Gd, Cd = np.asarray(d.A), np.asarray(d.B)[:, B.shape[1] :], np.asarray(d.C)
    offset = np.array([bias.get(s, 0.0) for s in DEFAULT_SENSORS])
    sigma = np.array([DEFAULT_NOISE[s] for s in DEFAULT_SENSORS])
    rng = np.random.default_rng(seed)
    x, truth, estimate = np.zeros(A.shape[0]), [], []
    est.reset()
    for _ in range(int(round(seconds / T))):
        y = Cd @ x + offset + sigma * rng.normal(size=sigma.size)
        est.advance(np.zeros(2), y, np.zeros(2))
        w = rng.normal(size=2) * np.sqrt(RoadDisturbance().intensity / T)
        x = Ad @ x + Gd @ w
        truth.append(x.copy())
        estimate.append(est.x.copy())
    return np.array(truth), np.array(estimate)


def test_every_accelerometer_gets_a_bias_and_every_actuator_a_force_offset(model):
    est = _estimator(model)
    assert est.biased == ("seat_acc", "chassis_acc", "chassis_pitch_acc")
    assert est.offsets.n_force == model.n_a
    assert est.Ad.shape[0] == est.n_plant + 3 + model.n_a
    assert [is_accelerometer(s) for s in ("a1", "a12", "cabin_acc", "x13", "u_rear", "p3")] == [
        True,
        True,
        True,
        False,
        False,
        False,
    ]
    bare = _estimator(model, bias_drift=0.0, force_drift=0.0)
    assert bare.biased == () and bare.offsets.n_force == 0 and bare.Ad.shape[0] == bare.n_plant
    assert bare.bias() == {} and bare.force_offsets().size == 0


def test_a_constant_accelerometer_bias_is_learnt_within_seconds(model):
    bias = {"seat_acc": 0.05, "chassis_acc": -0.05, "chassis_pitch_acc": 0.03}
    est = _estimator(model)
    _, estimate = _biased_linear_run(model, est, bias, 12.0)
    learnt = estimate[:, est.n_plant : est.n_plant + 3]
    want = np.array([bias[s] for s in est.biased])
    # measured: 0.042, −0.041, 0.025 after 2 s; from 6 s on a mean within 8 % of each
    # bias and an RMS error of 0.005
    late = learnt[int(6 / 0.02) :]
    assert np.all(np.abs(late.mean(axis=0) - want) < 0.2 * np.abs(want))
    assert np.sqrt(np.mean((late - want) ** 2)) < 0.01


def test_without_bias_states_a_bias_spoils_the_estimate(model):
    # the same biased truck: the chassis heave rate drifts off without the bias states
    bias = {"seat_acc": 0.05, "chassis_acc": 0.05, "chassis_pitch_acc": 0.05}
    keep = [12, 13]  # chassis heave and pitch rates
    err = {}
    for drift in (0.0, 0.15):
        est = _estimator(model, bias_drift=drift)
        truth, estimate = _biased_linear_run(model, est, bias, 12.0)
        late = slice(int(6 / 0.02), None)
        e = estimate[late][:, keep] - truth[late][:, keep]  # the same states: the plant's first
        err[drift] = np.sqrt(np.mean(e**2))
    # measured: 0.011 m/s and rad/s with them, 0.13 without (the rates are 0.075 RMS)
    assert err[0.15] < 0.2 * err[0.0]
    assert err[0.15] < 0.2 * np.sqrt(np.mean(truth[late][:, keep] ** 2))


def test_the_gain_acts_on_the_plant_states_only(model):
    c = LQG(model, sample_time=0.02, latency=0.01, actuator_tau=REALISTIC_TAU)
    est = c.estimator
    assert c.lqr.K.shape[1] == est.n_plant + c.state_feedback.filter_state.size
    c.reset()
    rng = np.random.default_rng(3)
    est.x = rng.normal(0, 0.01, est.x.size)
    y = rng.normal(0, 0.1, len(c.measurements))
    a = c.update(0.0, y)
    x = est.ahead(np.zeros(2), est.filtered(y, np.zeros(2)))
    np.testing.assert_allclose(a, c.state_feedback.design.K[:, : est.n_plant] @ -x[: est.n_plant])


@pytest.mark.parametrize("latency", [0.0, 0.01], ids=["no-latency", "10-ms"])
def test_the_linear_form_is_the_update(model, latency):
    # the compiled and exported form (offsets, W_k filter on the seat acceleration less
    # its bias, the prediction across the latency) and update() give the same forces
    c = LQG(model, sample_time=0.02, actuator_tau=REALISTIC_TAU, latency=latency)
    law = c.linear_form()
    assert law is not None and law.A.shape[0] > c.estimator.n_plant + 3
    c.reset()
    rng = np.random.default_rng(4)
    x, a_prev = np.zeros(law.A.shape[0]), np.zeros(2)
    for k in range(300):
        y = rng.normal(0, 1.0, len(c.measurements)) * np.array([0.5, 1.0, 0.3, 0.01, 0.01])
        y[:3] += 0.05  # biased accelerometers: the bias states take part
        a = c.update(k * 0.02, y)
        c.applied(a)
        a_law = law.C @ x + law.D @ y
        x = law.A @ x + law.B @ y + law.E @ a_law + law.F @ a_prev
        a_prev = a_law
        np.testing.assert_allclose(a_law, a, rtol=1e-8, atol=1e-6 * max(1.0, np.abs(a).max()))
    assert np.abs(a).max() > 10.0 and abs(c.estimator.bias()["seat_acc"]) > 1e-3


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"bias_drift": -0.1}, "bias_drift must be a finite number >= 0"),
        ({"bias_drift": float("nan")}, "bias_drift must be a finite number >= 0"),
        ({"bias_drift": True}, "bias_drift must be a finite number >= 0"),
        ({"force_drift": -1.0}, "force_drift must be a finite number >= 0 N per √s"),
        ({"force_drift": "30"}, "force_drift must be a finite number >= 0"),
    ],
)
def test_bad_drifts_are_refused_with_the_parameter_named(model, options, match):
    with pytest.raises(ValueError, match=match):
        LQG(model, **options)
