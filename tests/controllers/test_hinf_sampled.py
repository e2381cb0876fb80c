"""H-infinity for the sampled loop (controllers/hinf.py): the latency in the generalised
plant against independent routes, the γ bound on the discrete loop, the washout's zero DC
gain, and the realistic closed loop with a biased accelerometer.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import make_controller
from controllers.design.road_model import RoadDisturbance
from controllers.estimation.kalman import DEFAULT_SENSORS
from controllers.hinf import (
    HINF_WEIGHTS,
    HInfinity,
    HInfShaping,
    delayed_zoh,
    generalized_plant,
    is_accelerometer,
    sampled_plant,
)
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.conditions import IDEAL, REALISTIC
from suspension.hardware.sensors import SENSOR_CATALOGUE, SensorSet
from suspension.roads import ISO8608Road

T, LATENCY, TAU = 0.02, 0.01, REALISTIC.actuation.actuator.time_constant
RATE_LIMIT = REALISTIC.actuation.actuator.rate_limit
#: The realistic conditions with a 0.05 m/s² (rad/s²) bias on every accelerometer.
BIASED = REALISTIC.replace(
    sensors=SensorSet(
        [
            dataclasses.replace(s, bias=0.05) if is_accelerometer(s.signal) else s
            for s in SENSOR_CATALOGUE.values()
        ]
    )
)
NY, NU = len(DEFAULT_SENSORS), 2


@pytest.fixture(scope="module")
def realistic(model):
    """The registry's hinf under the realistic conditions, on class C at 20 m/s."""
    return make_controller("hinf", model, ISO8608Road("C", speed=20.0))


def test_delayed_zoh_is_two_zoh_steps_composed():
    # independent route: python-control's ZOH over the latency (old command), then over
    # the rest of the sample (new command)
    rng = np.random.default_rng(1)
    A = rng.normal(size=(4, 4)) - 2 * np.eye(4)
    B, E = rng.normal(size=(4, 2)), rng.normal(size=(4, 1))
    Phi, GE, G0, G1 = delayed_zoh(A, B, E, T, LATENCY)
    first = control.c2d(control.ss(A, B, np.eye(4), 0), LATENCY, method="zoh")
    rest = control.c2d(control.ss(A, B, np.eye(4), 0), T - LATENCY, method="zoh")
    whole = control.c2d(control.ss(A, E, np.eye(4), 0), T, method="zoh")
    np.testing.assert_allclose(Phi, rest.A @ first.A, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(G1, rest.A @ first.B, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(G0, rest.B, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(GE, whole.B, rtol=1e-10, atol=1e-12)
    # no latency: the plain ZOH, and the old command does nothing
    Phi, _, G0, G1 = delayed_zoh(A, B, E, T, 0.0)
    plain = control.c2d(control.ss(A, B, np.eye(4), 0), T, method="zoh")
    np.testing.assert_allclose(G0, plain.B, rtol=1e-10, atol=1e-12)
    assert np.all(G1 == 0)


def test_sampled_plant_with_latency_is_the_continuous_plant_simulated(model):
    # the continuous generalised plant integrated (scipy, tight tolerances) under held
    # road and noise inputs and a command that switches LATENCY after each sample,
    # sampled at the samples, against the discrete plant driven by the same sequences
    shaping = HInfShaping(washout_hz=0.0, other_washout_hz=0.0)  # the washouts are the
    options = (model, HINF_WEIGHTS, shaping, DEFAULT_SENSORS, None, RoadDisturbance(), TAU)
    Pc = generalized_plant(*options, sample_time=T)
    Pd = sampled_plant(*options, sample_time=T, latency=LATENCY)
    nw, nz = 2 + NY, Pc.noutputs - NY - NU  # the performance rows, without W_u·u
    A, B, C, D = (np.asarray(M) for M in (Pc.A, Pc.B, Pc.C, Pc.D))
    rng = np.random.default_rng(0)
    n_samples = 25
    w, u = rng.normal(size=(n_samples, nw)), rng.normal(size=(n_samples, NU))
    x, u_old = np.zeros(A.shape[0]), np.zeros(NU)
    out_c = []
    for k in range(n_samples):
        # at t_k the force of the previous command still acts
        out_c.append(C @ x + D @ np.r_[w[k], u_old])
        for span, command in ((LATENCY, u_old), (T - LATENCY, u[k])):
            f = np.r_[w[k], command]
            x = solve_ivp(
                lambda t, s, f=f: A @ s + B @ f,
                (0, span),
                x,
                method="Radau",
                rtol=1e-10,
                atol=1e-12,
            ).y[:, -1]
        u_old = u[k]
    out_d = np.asarray(control.forced_response(Pd, U=np.c_[w, u].T).outputs).T
    rows = np.r_[np.arange(nz), np.arange(nz + NU, nz + NU + NY)]  # z and y
    expected = np.asarray(out_c)[:, rows]
    np.testing.assert_allclose(out_d[:, rows], expected, atol=1e-6 * np.abs(expected).max())
    # and the latency matters: without it the sampled plant differs by far more
    Pd0 = sampled_plant(*options, sample_time=T, latency=0.0)
    out_0 = np.asarray(control.forced_response(Pd0, U=np.c_[w, u].T).outputs).T
    assert np.abs(out_0[:, rows] - expected).max() > 1e-3 * np.abs(expected).max()


def test_sampled_design_meets_its_gamma_on_the_discrete_loop(realistic):
    c = realistic
    assert c.sampled and c.latency == LATENCY and c.plant.nstates > 0
    assert c.optimal_gamma < c.gamma == pytest.approx(c.shaping.gamma_margin * c.optimal_gamma)
    # the discrete plant (not the w-plane one the synthesis saw) closed by the Tustin controller
    Pd = sampled_plant(
        c.model,
        c.weights,
        c.shaping,
        DEFAULT_SENSORS,
        dict(zip(DEFAULT_SENSORS, REALISTIC.sensors.design_sigma(DEFAULT_SENSORS))),
        c.road,
        TAU,
        RATE_LIMIT,
        T,
        LATENCY,
    )
    CL = Pd.lft(control.c2d(c.K, T, method="tustin"), nu=NU, ny=NY)
    assert np.max(np.abs(CL.poles())) < 1
    w = np.linspace(1e-3, np.pi / T, 4000)
    sv = np.asarray(control.singular_values_response(CL, w).magnitude)
    assert sv.max() <= c.gamma * (1 + 1e-6)
    assert sv.max() == pytest.approx(c.closed_loop_norm, rel=1e-2)


def test_washout_leaves_no_dc_gain_from_the_accelerometers(model, realistic):
    acc = [i for i, s in enumerate(DEFAULT_SENSORS) if is_accelerometer(s)]
    assert [DEFAULT_SENSORS[i] for i in acc] == ["seat_acc", "chassis_acc", "chassis_pitch_acc"]
    fs = realistic.weights.force_scale
    step = realistic.dc_gain()
    assert np.abs(step).max() < 1e-6 * fs  # default: no DC gain at all (N per SI unit)
    # only the accelerometers washed out: their columns zero, the deflections' not
    c = HInfinity(model, shaping=HInfShaping(other_washout_hz=0.0))
    G = c.dc_gain()
    assert np.abs(G[:, acc]).max() < 1e-6 * fs
    assert np.abs(G[:, [3, 4]]).max() > 1e4  # N/m: the synthesis' static stiffness


def test_a_constant_accelerometer_reading_leaves_no_force_in_the_closed_loop(realistic):
    # the discrete plant without the washout, closed by the law the controller runs
    # (washout and all): a constant on the accelerometers gives no steady force
    c = realistic
    noise = dict(zip(DEFAULT_SENSORS, REALISTIC.sensors.design_sigma(DEFAULT_SENSORS)))
    bare = HInfShaping(washout_hz=0.0, other_washout_hz=0.0)
    Pd = sampled_plant(
        c.model, c.weights, bare, DEFAULT_SENSORS, noise, c.road, TAU, RATE_LIMIT, T, LATENCY
    )
    law = control.ss(c._A, c._B, c._C, c._D, T)
    CL = Pd.lft(law, nu=NU, ny=NY)
    assert np.max(np.abs(CL.poles())) < 1
    acc = [2 + i for i, s in enumerate(DEFAULT_SENSORS) if is_accelerometer(s)]  # noise inputs
    nz = CL.noutputs
    static = np.asarray(control.dcgain(CL)).reshape(nz, CL.ninputs)
    transient = np.asarray(control.singular_values_response(CL[:, acc], [1.0]).magnitude)
    assert np.abs(static[:, acc]).max() < 1e-8 * transient.max()


def test_accelerometer_bias_costs_under_3_points_of_a_w(model):
    road = ISO8608Road("C", speed=20.0, seed=0)
    passive = run_closed_loop(
        model, road, make_controller("passive", model, road), 6.0, engine="fixed-step"
    ).scorecard.a_w
    delta = {}
    for label, conditions in (("clean", REALISTIC), ("biased", BIASED)):
        c = make_controller("hinf", model, road, conditions=conditions)
        run = run_closed_loop(model, road, c, 6.0, conditions=conditions, engine="fixed-step")
        assert run.infeasible is None and run.scorecard.travel_within_limit, label
        delta[label] = run.scorecard.a_w / passive - 1
    assert delta["clean"] < -0.15
    assert abs(delta["biased"] - delta["clean"]) < 0.03, delta


def test_registry_designs_hinf_for_the_loop_it_runs_in(model, realistic):
    # realistic: the 10 ms latency (and the 10 Hz lag and the rate limit) in the plant
    assert realistic.sampled and realistic.latency == LATENCY
    # ideal: the same sampled design at the ideal loop's 100 Hz, no latency
    ideal = make_controller("hinf", model, ISO8608Road("C", speed=20.0), conditions=IDEAL)
    assert ideal.sampled and ideal.latency == 0.0 and ideal.sample_time == 0.01
