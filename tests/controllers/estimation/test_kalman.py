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
