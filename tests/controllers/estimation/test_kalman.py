"""The Kalman estimator (controllers/estimation/kalman.py) on its own linear plant."""

import control
import numpy as np

from controllers import LQG, RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS, estimator_plant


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
