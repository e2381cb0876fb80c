"""The MPC and its EKF with the actuator lag and accelerometer biases they model
(controllers/mpc/ocp.py, controllers/estimation/ekf.py), and what that buys in the
realistic loop: a latency it was not told of.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import MPCSettings, make_controller
from controllers.builtin_designs import EKF_SENSORS
from controllers.estimation.ekf import ExtendedKalmanFilter
from controllers.mpc import OptimalControlProblem
from controllers.mpc.ocp import LINEARISATION_OUTPUTS
from scenarios.experiments.scenario_file import load_scenario
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.actuator import Actuator
from suspension.hardware.conditions import REALISTIC
from suspension.hardware.sensors import ACCELEROMETERS, SENSOR_CATALOGUE

H = 0.02
TAU = Actuator().time_constant  # the realistic actuator's lag, 15.9 ms


def _collocated(problem: OptimalControlProblem, xt, u, r) -> np.ndarray:
    """x_next of one stage with its collocation equations solved by Newton's method."""
    dm = problem.dims
    K = np.tile(xt[: dm.nx], dm.d)
    i_c, i_cK, i_x = (LINEARISATION_OUTPUTS.index(n) for n in ("colloc", "colloc_K", "x_next"))
    for _ in range(20):
        out = problem.linearisation(xt, u, K, r)
        c, cK = np.asarray(out[i_c]).ravel(), np.asarray(out[i_cK])
        K = K - np.linalg.solve(cK, c)
        if np.max(np.abs(c)) < 1e-12:
            break
    return np.asarray(problem.linearisation(xt, u, K, r)[i_x]).ravel()


def test_a_lagged_stage_follows_the_integrated_lag(model):
    """One stage from rest with a force already acting and a new command: the OCP's next
    state against the truck integrated by SciPy with the lag's force, f(t) solved by
    the ODE ḟ = (c − f)/τ too.  A 5 ms stage of degree 3: the collocation's own error
    is then far below what modelling the lag changes."""
    h = 0.005
    st = MPCSettings(actuator_tau=TAU, degree=3)
    p = OptimalControlProblem(model, st, h)
    dm, fs = p.dims, st.weights.force_scale
    assert dm.nf == model.n_a and dm.nxt == dm.nx + 2 * model.n_a
    f0, command = np.array([3e3, -2e3]), np.array([-4e3, 5e3])
    xt = p.stage_state(np.zeros(2 * dm.nq), np.zeros(dm.nw), np.zeros(2), f0)
    u = np.r_[command / fs, 0.0, 0.0]
    predicted = _collocated(p, xt, u, np.zeros((4, dm.d + 1)))

    nq = dm.nq
    x, a = ca.SX.sym("x", 2 * nq), ca.SX.sym("a", model.n_a)
    rhs = ca.Function("rhs", [x, a], [model.state_space_rhs(x[:nq], x[nq:], np.zeros(4), a)])

    def ode(t, z):
        f = z[2 * nq :]
        return np.r_[np.asarray(rhs(z[: 2 * nq], f)).ravel(), (command - f) / TAU]

    sol = solve_ivp(ode, (0, h), np.r_[np.zeros(2 * nq), f0], rtol=1e-11, atol=1e-13)
    exact = sol.y[:, -1]
    np.testing.assert_allclose(predicted[dm.nx + dm.na :] * fs, exact[2 * nq :], rtol=1e-8)
    np.testing.assert_allclose(predicted[dm.nx : dm.nx + dm.na] * fs, command, rtol=1e-12)
    err = np.max(np.abs(predicted[: 2 * nq] - exact[: 2 * nq]))
    # the unlagged problem (the command acting at once) is what the lag corrects
    p0 = OptimalControlProblem(model, MPCSettings(degree=3), h)
    xt0 = p0.stage_state(np.zeros(2 * dm.nq), np.zeros(dm.nw), np.zeros(2))
    unlagged = _collocated(p0, xt0, u, np.zeros((4, dm.d + 1)))
    err0 = np.max(np.abs(unlagged[: 2 * nq] - exact[: 2 * nq]))
    assert err < 1e-3 * np.max(np.abs(exact[: 2 * nq])) and err < err0 / 50


def test_the_terminal_cost_prices_the_forces_as_the_lqr_does(model):
    """x̃ᵀ P x̃ = xᵀ S x / h with x the same state in the LQR's order (truck, forces, W_k)."""
    p = OptimalControlProblem(model, MPCSettings(actuator_tau=TAU), H)
    dm, S = p.dims, p.design.S
    rng = np.random.default_rng(1)
    truck, forces, wk = (rng.standard_normal(n) for n in (2 * dm.nq, dm.nf, dm.nw))
    xt = p.stage_state(truck, wk, np.zeros(dm.na), forces * p.settings.weights.force_scale)
    x = np.r_[truck, forces, wk]
    assert xt @ p.terminal_cost @ xt == pytest.approx(x @ S @ x / H, rel=1e-10)
    unlagged = OptimalControlProblem(model, MPCSettings(), H).design
    with pytest.raises(ValueError, match="actuator forces"):
        OptimalControlProblem(model, MPCSettings(actuator_tau=TAU), H, design=unlagged)


def test_mpc_settings_refuse_a_negative_lag():
    with pytest.raises(ValueError, match="actuator_tau"):
        MPCSettings(actuator_tau=-0.01)


def _ekf(model, **options) -> ExtendedKalmanFilter:
    sigma = np.array([SENSOR_CATALOGUE[s].noise for s in EKF_SENSORS])
    return ExtendedKalmanFilter(model, EKF_SENSORS, sigma, H, **options)


def test_the_ekf_forces_follow_the_lag_of_the_commands(model):
    """Predicted alone (no measurement), the force states relax to a held command as
    c (1 − e^{−t/τ}); the truck states without a lag carry no force states."""
    ekf = _ekf(model, actuator_tau=TAU)
    command = np.array([2e3, -1e3])
    for _ in range(5):
        ekf.predict_split(command, command, 0.0, np.zeros(4))
    np.testing.assert_allclose(ekf.forces, command * (1 - np.exp(-5 * H / TAU)), rtol=1e-4)
    assert _ekf(model, actuator_tau=0.0).forces.size == 0


def test_the_ekf_learns_a_constant_accelerometer_bias(model):
    """At rest with every accelerometer offset, the bias states take the body's offsets in
    a few seconds and the body stays where it is; without them the offsets are read as
    the body displaced (the springs' force balancing a steady acceleration)."""
    rng = np.random.default_rng(0)
    bias = {s: 0.05 for s in EKF_SENSORS if s in ACCELEROMETERS}
    sigma = np.array([SENSOR_CATALOGUE[s].noise for s in EKF_SENSORS])
    offset = np.array([bias.get(s, 0.0) for s in EKF_SENSORS])
    displaced = {}
    for with_bias in (True, False):
        ekf = _ekf(model, bias=with_bias)
        body = [i for i, n in enumerate(ekf.names) if n.startswith("p") and n not in ("p1", "p2")]
        zero = np.zeros(model.n_a)
        y_rest = np.asarray(ekf._measurement()(ekf.x, zero, np.zeros(4))[0]).ravel()
        offsets = []
        for k in range(400):  # 8 s
            y = y_rest + offset + sigma * rng.standard_normal(sigma.size)
            ekf.correct(y, zero, np.zeros(4))
            ekf.predict_split(zero, zero, 0.0, np.zeros(4))
            if k >= 300:
                offsets.append(np.abs(ekf.x[body]).sum())
        displaced[with_bias] = np.mean(offsets)
        if with_bias:
            assert set(ekf.biases) == set(bias)
            # the body's: the axles' offsets are partly taken as the axle motion their
            # process noise allows (the road under them is uncertain)
            learnt = [v for s, v in ekf.biases.items() if s not in ("a1", "a2")]
            np.testing.assert_allclose(learnt, 0.05, atol=0.01)
    assert displaced[True] < displaced[False] / 2, displaced


@pytest.mark.slow
def test_the_mpc_models_a_latency_of_two_samples(model):
    """40 ms of latency at 50 Hz: told of it, the MPC predicts across the two commands in
    flight and keeps most of its lead; designed for 10 ms it loses it."""
    scenario = load_scenario("iso-c-20")
    road, t_end = scenario.road, 8.0
    slow = REALISTIC.replace(actuation=dataclasses.replace(REALISTIC.actuation, latency=0.04))

    def a_w(name, told=None):
        c = make_controller(name, model, road, conditions=slow, design_conditions=told)
        return run_closed_loop(model, road, c, t_end, conditions=slow, skip=2.0).scorecard.a_w

    passive = a_w("passive", told=REALISTIC)
    told, untold = a_w("mpc"), a_w("mpc", told=REALISTIC)
    assert told / passive - 1 <= -0.6 and untold / passive - 1 > told / passive - 1 + 0.1, (
        passive,
        told,
        untold,
    )
