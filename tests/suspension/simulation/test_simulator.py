"""Open-loop runs (suspension/simulation/simulator.py): physics that must hold, forces
given three ways, consistent starts, failures that say when, and the arguments refused.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np
import pytest
from refusals import assert_refuses
from scipy.optimize import fsolve

import suspension
from suspension import (
    ELEMENTS,
    SimulationError,
    Simulator,
    TruckModel,
    TruckParameters,
    roads,
    simulate,
)
from suspension.roads import CosineBump, FlatRoad
from suspension.truck.model import LINEAR_ELEMENTS

VERTICAL = (0, 1, 2, 4, 6, 8, 9)  # coordinates that are heights (gravity acts on them)


def energy(model, p, v):
    """Kinetic + elastic + gravitational energy, from the force laws' integrals."""
    P = model.parameters
    x = np.array(model.relative_displacement.map(p.shape[0])(p.T, np.zeros((4, p.shape[0])))).T
    V = np.zeros(p.shape[0])
    for i, e in enumerate(ELEMENTS):
        Feq = model.Feq[e]
        if e in LINEAR_ELEMENTS:
            V += 0.5 * getattr(P, "k" + e) * x[:, i] ** 2 - Feq * x[:, i]
        else:
            l, s, k, paA = getattr(P, "l" + e), P.s, P.kappa, P.pa * P.A
            c = (Feq + paA) * (1 + s * l) ** k / (s * (1 - k))
            V += c * ((1 + s * (x[:, i] + l)) ** (1 - k) - (1 + s * l) ** (1 - k)) - paA * x[:, i]
    m = np.array(P.masses)
    V += P.gravity * (p[:, VERTICAL] @ m[list(VERTICAL)])
    return 0.5 * (v**2) @ m + V


@pytest.fixture(scope="module")
def undamped():
    zero = {f"d{e}": 0.0 for e in ELEMENTS}
    return TruckParameters(**zero)


INF, NAN = math.inf, math.nan


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _sim(**kwargs):
    kwargs.setdefault("t_end", 0.1)
    return lambda: suspension.simulate(_model(), kwargs.pop("road", _flat()), **kwargs)


# (the GGL form is left out: IDAS's index-2 Newton iteration does not converge
# at rtol 1e-10 from a displaced start, see Simulator)
@pytest.mark.parametrize("formulation", ["state-space", "index1"])
def test_undamped_truck_conserves_energy_with_the_consistent_arm(undamped, formulation):
    model = TruckModel(undamped, f11_arm="consistent")
    p0 = np.zeros(11)
    p0[[2, 3, 8, 10]] = [0.02, 0.01, 0.03, -0.01]
    res = simulate(
        model, FlatRoad(), 2.0, formulation, p0=p0, rtol=1e-10, atol=1e-12, atol_lambda=1e-10
    )
    E = energy(model, res.p, res.v)
    swing = np.ptp(0.5 * (res.v**2) @ np.array(undamped.masses))  # kinetic energy range
    assert swing > 10.0  # the truck really moves
    assert np.ptp(E) < 1e-6 * swing


def test_published_arm_is_not_conservative(undamped):
    # the paper's f11 keeps only e37 cos p11: energy is then not exactly conserved
    p0 = np.zeros(11)
    p0[[2, 3, 8, 10]] = [0.02, 0.01, 0.03, -0.01]
    drift = {}
    for arm in ("published", "consistent"):
        model = TruckModel(undamped, f11_arm=arm)
        res = simulate(model, FlatRoad(), 2.0, "state-space", p0=p0, rtol=1e-10, atol=1e-12)
        drift[arm] = np.ptp(energy(model, res.p, res.v))
    assert drift["published"] > 100 * drift["consistent"]


def test_truck_stays_at_rest_on_a_flat_road(model):
    for name in ("ggl", "index1", "state-space"):
        res = simulate(model, FlatRoad(), 1.0, name)
        assert np.max(np.abs(res.p)) < 1e-12
        assert np.max(np.abs(res.dynamic_tyre_loads)) < 1e-6
        assert res.lam == pytest.approx(np.full(res.t.size, model.equilibrium.lam))


def test_constant_actuator_force_settles_at_the_static_solution(model):
    # pull axles and chassis together with 5 kN at both springs; the run must
    # settle where the static equations with that force hold (solved separately)
    a = np.array([5e3, 5e3])

    def static_residual(q):
        return np.array(model.state_space_rhs(q, np.zeros(10), np.zeros(4), a)).ravel()[10:]

    q_static = fsolve(static_residual, np.zeros(10), xtol=1e-12)
    assert np.max(np.abs(static_residual(q_static))) < 1e-8
    # 60 s: the engine pitch mode (ζ ≈ 0.005) rings for tens of seconds
    res = simulate(model, FlatRoad(), 60.0, "state-space", forces=a, rtol=1e-8, atol=1e-10)
    q_end = res.p[-1, list(model.state_space_indices)]
    assert np.max(np.abs(q_end - q_static)) < 1e-6
    assert np.max(np.abs(q_static)) > 1e-3  # it did move
    # to first order the element forces take the actuator force over exactly
    rest = model.equilibrium.rest_forces
    assert res.force("13")[-1] - rest["13"] == pytest.approx(-5e3, rel=1e-2)
    assert res.force("23")[-1] - rest["23"] == pytest.approx(-5e3, rel=1e-2)
    assert res.tyre_loads[-1].sum() == pytest.approx(-(rest["10"] + rest["20"]), rel=1e-6)
    assert np.all(res.actuator_forces == a)


def test_three_ways_of_giving_the_same_force_agree(model):
    road = CosineBump(height=0.02, length=1.0, start=2.0, speed=10.0)
    t_end, dt = 1.5, 0.01
    n = int(round(t_end / dt))
    opts = {"rtol": 1e-8, "atol": 1e-10, "atol_lambda": 1e-8, "dt_out": dt}
    const = simulate(model, road, t_end, "index1", forces=[800.0, -400.0], **opts)
    held = simulate(model, road, t_end, "index1", forces=np.tile([800.0, -400.0], (n, 1)), **opts)
    func = simulate(
        model, road, t_end, "index1", forces=lambda t: ca.vertcat(800.0 + 0 * t, -400.0), **opts
    )
    assert np.max(np.abs(const.p - held.p)) < 1e-8
    assert np.max(np.abs(const.p - func.p)) < 1e-8
    assert held.stats.steps > const.stats.steps  # the held form restarts every interval


def test_time_varying_force_is_recorded(model):
    res = simulate(
        model,
        FlatRoad(),
        1.0,
        "state-space",
        forces=lambda t: ca.vertcat(1e3 * ca.sin(2 * ca.pi * t), 0),
    )
    assert np.allclose(res.actuator_forces[:, 0], 1e3 * np.sin(2 * np.pi * res.t))
    assert np.max(np.abs(res.p[:, 2])) > 1e-5  # and it moved the chassis


def test_inconsistent_initial_values_are_projected(model):
    p0 = np.zeros(11)
    p0[3] = 0.01  # chassis pitch, with p10 left at 0: violates g = 0
    res = simulate(model, FlatRoad(), 0.5, "ggl", p0=p0)
    assert abs(res.g[0]) < 1e-14 and res.p[0, 9] != 0.0


def test_index3_failure_says_when_and_why(model, paper_road):
    with pytest.raises(SimulationError) as err:
        simulate(
            model,
            paper_road,
            2.0,
            "index3",
            rtol=1e-3,
            atol=1e-4,
            atol_lambda=1.0,
            lambda_scale=1.0,
        )
    e = err.value
    assert e.t_fail is not None and 0 <= e.t_fail < 0.5
    assert "index3 integration failed at t =" in str(e) and e.reason


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"t_end": -1.0}, "t_end must be"),
        ({"t_end": 1.0, "dt_out": 0.0}, "dt_out must be"),
        ({"t_end": 1.0, "forces": np.zeros((3, 2))}, "forces must be"),
        ({"t_end": 1.0, "forces": lambda t: t}, "must give 2 values"),
        ({"t_end": 1.0, "p0": np.zeros(3)}, "p0 and v0"),
    ],
)
def test_bad_run_arguments_are_refused(model, kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Simulator(model, FlatRoad(), "ggl").run(**kwargs)


def test_bad_simulator_options_are_refused(model):
    with pytest.raises(ValueError, match="rtol"):
        Simulator(model, None, "ggl", rtol=-1.0)
    with pytest.raises(ValueError, match="unknown formulation"):
        Simulator(model, None, "index7")
    with pytest.raises(ValueError, match="CVODES integrates ODEs only"):
        Simulator(model, None, "ggl", solver="cvodes")
    with pytest.raises(ValueError, match="lambda_scale"):
        Simulator(model, None, "ggl", lambda_scale=0.0)


API_CASES = [
    # simulate: times
    pytest.param(_sim(t_end=0), ValueError, "t_end", id="simulate-t-end-0"),
    pytest.param(_sim(t_end=-1.0), ValueError, "t_end", id="simulate-t-end-negative"),
    pytest.param(_sim(t_end=NAN), ValueError, "t_end", id="simulate-t-end-nan"),
    pytest.param(_sim(t_end=INF), ValueError, "t_end", id="simulate-t-end-inf"),
    pytest.param(
        _sim(t_end=1e5), ValueError, ("t_end", "5e+06"), id="simulate-t-end-over-output-limit"
    ),
    pytest.param(_sim(dt_out=0), ValueError, "dt_out", id="simulate-dt-out-0"),
    pytest.param(_sim(dt_out=-0.01), ValueError, "dt_out", id="simulate-dt-out-negative"),
    pytest.param(_sim(dt_out=NAN), ValueError, "dt_out", id="simulate-dt-out-nan"),
    pytest.param(_sim(dt_out=5.0), ValueError, "dt_out", id="simulate-dt-out-longer-than-run"),
    # simulate: tolerances and options
    pytest.param(_sim(rtol=0), ValueError, "rtol", id="simulate-rtol-0"),
    pytest.param(_sim(rtol=-1e-4), ValueError, "rtol", id="simulate-rtol-negative"),
    pytest.param(_sim(rtol=NAN), ValueError, "rtol", id="simulate-rtol-nan"),
    pytest.param(_sim(rtol=1e5), ValueError, "rtol", id="simulate-rtol-1e5"),
    pytest.param(_sim(rtol="1e-4"), ValueError, "rtol", id="simulate-rtol-string"),
    pytest.param(_sim(atol=0), ValueError, "atol", id="simulate-atol-0"),
    pytest.param(_sim(max_num_steps=0), ValueError, "max_num_steps", id="simulate-max-num-steps-0"),
    pytest.param(_sim(solver="euler"), ValueError, "solver", id="simulate-solver-unknown"),
    pytest.param(_sim(rtoll=1e-4), TypeError, "rtoll", id="simulate-misspelt-option"),
    pytest.param(
        _sim(formulation="index7"), ValueError, "formulation", id="simulate-formulation-index7"
    ),
    pytest.param(_sim(engine="rk4"), ValueError, "engine", id="simulate-engine-unknown"),
    # simulate: forces, road, initial state
    pytest.param(_sim(forces=np.zeros(3)), ValueError, "forces", id="forces-three-values"),
    pytest.param(
        _sim(forces=np.zeros((5, 2))), ValueError, "forces", id="forces-wrong-number-of-intervals"
    ),
    pytest.param(
        _sim(forces=np.zeros((10, 3))), ValueError, "forces", id="forces-wrong-number-of-actuators"
    ),
    pytest.param(_sim(forces=[INF, 0.0]), ValueError, "forces", id="forces-inf"),
    pytest.param(_sim(forces=[NAN, 0.0]), ValueError, "forces", id="forces-nan"),
    pytest.param(_sim(road="paper"), TypeError, "road", id="simulate-road-is-a-string"),
    pytest.param(_sim(road=42), TypeError, "road", id="simulate-road-is-a-number"),
    pytest.param(_sim(p0=np.zeros(3)), ValueError, "p0", id="simulate-p0-wrong-shape"),
    pytest.param(_sim(v0=np.full(11, NAN)), ValueError, "v0", id="simulate-v0-nan"),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    _model()  # built outside the timing
    assert_refuses(call, error, fragments)


def test_an_implausible_run_warns_in_python_as_on_the_command_line(model):
    """A 1 m bump: travel past the stops and tyres pulling, each said once with its own
    category and kept in the result; a 5 cm bump says nothing."""
    import warnings

    from suspension import ImplausibleResultWarning, simulate
    from suspension.roads import CosineBump

    def run(height):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            bump = CosineBump(height=height, length=3.0, start=2.0, speed=20.0)
            result = simulate(model, bump, t_end=3.0, formulation="state-space")
        said = [str(w.message) for w in caught if w.category is ImplausibleResultWarning]
        return result, said

    big, said = run(1.0)
    assert said == big.implausible and len(said) >= 3
    assert any("travel" in s and "beyond the 100 mm limit" in s for s in said)
    assert any("tyre load falls to" in s for s in said)
    small, quiet = run(0.05)
    assert small.implausible == [] and quiet == []


def test_a_road_feature_finer_than_the_outputs_is_warned_about():
    """A 1 cm bump at 20 m/s, crossed in 0.5 ms between two 2 ms outputs, scored a_w 0 on
    the fixed-step engine without a word.  An ISO road's shortest waves (0.36 m, 18 ms
    at 20 m/s) at the default 10 ms outputs are no such feature: no warning."""
    import warnings

    from controllers import make_controller
    from scenarios import run_closed_loop
    from suspension.roads import CosineBump, ISO8608Road

    model = TruckModel()
    fine = CosineBump(height=0.02, length=0.01, start=0.5, speed=20.0)
    with pytest.warns(RuntimeWarning, match=r"0\.01 m, is crossed in 0\.0005 s"):
        simulate(model, fine, 1.0, "state-space", dt_out=0.002)
    with pytest.warns(RuntimeWarning, match="steps over it"):
        passive = make_controller("passive", model, fine)
        run_closed_loop(model, fine, passive, 1.0, engine="fixed-step")
    with warnings.catch_warnings():  # resolved by the outputs: no warning
        warnings.simplefilter("error", RuntimeWarning)
        simulate(model, fine, 0.6, "state-space", dt_out=0.0001)
        simulate(model, CosineBump(length=1.0, speed=20.0), 1.0, "state-space", dt_out=0.002)
        simulate(model, ISO8608Road("C", speed=20.0, length=100.0), 1.0, "state-space")


def test_a_start_past_an_air_springs_bottoming_is_refused_by_name():
    """p0 = 0.5 everywhere failed as IDA_REP_RES_ERR at t = 0, not saying why."""
    model = TruckModel()
    P = model.parameters
    with pytest.raises(ValueError, match=r"air spring 23 at x23 = -1\.169 m, past its bottoming"):
        simulate(model, FlatRoad(), 0.1, p0=np.full(11, 0.5))
    # just inside the bottoming (x13 = p3 − p1 here) starts
    edge = -(1 / P.s + P.l13)
    p0 = np.zeros(11)
    p0[0] = -0.9 * edge  # p1 up: x13 = −p1, 90 % of the way to the pole
    with pytest.raises(ValueError, match="air spring 13"):
        simulate(model, FlatRoad(), 0.1, p0=np.r_[-1.01 * edge, np.zeros(10)])
    assert simulate(model, FlatRoad(), 0.05, "state-space", p0=p0).t[-1] == pytest.approx(0.05)


def test_a_road_that_caps_the_steps_is_named_when_the_step_limit_is_met():
    """A 1 µm bump failed as IDA_TOO_MUCH_WORK at t = 0.00025 s, long before the bump,
    without saying that the road had capped the steps at 1.25e-8 s."""
    import warnings

    from suspension import SimulationError
    from suspension.roads import CosineBump

    with (
        warnings.catch_warnings(),
        pytest.raises(SimulationError, match=r"caps steps at 1\.25e-08 s"),
    ):
        warnings.simplefilter("ignore", RuntimeWarning)  # the feature-finer-than-outputs one
        simulate(TruckModel(), CosineBump(length=1e-6, start=1.0), 1.0)
