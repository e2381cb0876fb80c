"""Suspension end stops (suspension/truck/end_stops.py) in the one symbolic model: the law,
the bodies it acts on, an unchanged equilibrium and linearisation, the stops on a class E
road, and the scorecard's impacts."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pytest
from refusals import assert_refuses

from suspension import TruckModel, linearize
from suspension.codegen.c_model import c_functions
from suspension.codegen.fmu import fmu_functions
from suspension.metrics import implausible, scorecard
from suspension.roads import ISO8608Road, PaperRoad
from suspension.simulation.simulator import Simulator
from suspension.truck.end_stops import EndStops
from suspension.truck.signals import signal_names

STOPS = EndStops()
C = STOPS.clearance


@functools.cache
def truck(stops: bool, actuators=("13", "23"), tyre_contact="linear") -> TruckModel:
    return TruckModel(
        actuators=actuators, tyre_contact=tyre_contact, end_stops=STOPS if stops else None
    )


def law(x, xdot=0.0, element="13", stops=STOPS):
    return stops.force(np.asarray(x, dtype=float), np.asarray(xdot, dtype=float), element)


# --------------------------------------------------------------------------- #
# the law
# --------------------------------------------------------------------------- #
def test_no_force_inside_the_clearance_and_c1_at_engagement():
    inside = np.linspace(-C, C, 401)
    assert np.all(law(inside, 0.7) == 0.0) and np.all(law(inside, -0.7) == 0.0)
    # zero slope at engagement, from both sides and in both directions (finite differences)
    for edge in (C, -C):
        for h in (1e-4, 1e-5):
            slope_out = (law(edge + np.sign(edge) * h) - law(edge)) / h
            # C¹: the slope just past the edge vanishes with the distance (here as h²)
            assert abs(slope_out) < STOPS.reference_force_rear * h / STOPS.reference_penetration**2
    # the slope is continuous: the exact (symbolic) derivative goes to zero at the edge
    x = ca.SX.sym("x")
    dF = ca.Function("dF", [x], [ca.jacobian(STOPS.force(x, 0.0, "13"), x)])
    near = [float(dF(C + d)) for d in (1e-3, 1e-4, 1e-5, 0.0, -1e-5)]
    assert near[0] > near[1] > near[2] > 0.0 and near[3] == near[4] == 0.0


def test_the_force_is_progressive_and_opposes_penetration_both_ways():
    d = np.array([0.005, 0.01, 0.02, 0.03, 0.04])
    for element, ref in (("13", STOPS.reference_force_rear), ("23", STOPS.reference_force_front)):
        rebound, bump = law(C + d, element=element), law(-C - d, element=element)
        assert np.all(rebound > 0)  # tensile-positive: pulls axle and chassis together
        assert np.all(bump < 0)  # pushes them apart
        assert np.allclose(rebound, -bump)
        assert law(C + STOPS.reference_penetration, element=element) == pytest.approx(ref)
        stiffness = np.diff(rebound) / np.diff(d)
        assert np.all(np.diff(stiffness) > 0)  # stiffening
        assert law(C + 0.04, element=element) == pytest.approx(8 * ref)  # (40/20)^3


def test_the_damping_dissipates_and_never_pulls_into_the_stop():
    x = np.linspace(-C - 0.05, C + 0.05, 81)[:, None]
    xdot = np.linspace(-5.0, 5.0, 41)[None, :]
    F, F0 = law(x, xdot), law(x, 0.0)
    # the damping part takes power from the bodies (−F·ẋ is what the element gives them)
    assert np.all((F - F0) * xdot >= 0)
    # no sticking: the force keeps the sign of the penetration, whatever the rate
    assert np.all(F * np.sign(x) >= 0)
    # around a closed cycle into the rebound stop and out: the elastic part returns its
    # energy, the damping keeps some
    t = np.linspace(0.0, 0.2, 20001)
    w = 2 * np.pi / 0.2
    xc = C + 0.015 * (1 - np.cos(w * t))
    vc = 0.015 * w * np.sin(w * t)
    work = lambda stops: np.trapezoid(law(xc, vc, stops=stops) * vc, t)
    assert abs(work(EndStops(damping=0.0))) < 1e-6 * work(STOPS)
    assert work(STOPS) > 0


# --------------------------------------------------------------------------- #
# in the model
# --------------------------------------------------------------------------- #
def test_the_equilibrium_and_the_linearisation_are_the_papers():
    paper, stopped = truck(False), truck(True)
    assert stopped.end_stops is STOPS and paper.end_stops is None
    assert stopped.equilibrium.lam == paper.equilibrium.lam
    assert stopped.equilibrium.Feq == paper.equilibrium.Feq
    assert stopped.equilibrium.rest_forces == paper.equilibrium.rest_forces
    assert np.array_equal(stopped.equilibrium.residual, paper.equilibrium.residual)
    outputs = ("seat_acc", "x13", "x23", "tyre_force_rear", "stop13", "stop23")
    a, b = linearize(paper, outputs), linearize(stopped, outputs)
    for m in "ABCD":  # the same to rounding (the derivative graphs differ by the zero terms)
        A, B = getattr(a, m), getattr(b, m)
        assert np.max(np.abs(A - B)) <= 1e-15 * np.max(np.abs(A)), m
    assert not np.any(b.C[-2:]) and not np.any(b.D[-2:])  # the stops: no linear part


def test_inside_the_clearance_the_dynamics_are_the_papers():
    rng = np.random.default_rng(5)
    paper, stopped = truck(False), truck(True)
    for _ in range(5):
        q, qd = rng.normal(size=10) * 0.01, rng.normal(size=10) * 0.1
        u, a = rng.normal(size=4) * 0.01, rng.normal(size=2) * 1e3
        assert np.array_equal(
            np.array(paper.state_space_rhs(q, qd, u, a)),
            np.array(stopped.state_space_rhs(q, qd, u, a)),
        )


@pytest.mark.parametrize("element, axle", [("13", 0), ("23", 1)])
def test_the_stop_force_acts_on_the_axle_and_the_chassis(element, axle):
    paper, stopped = truck(False), truck(True)
    P = paper.parameters
    p, v = np.zeros(11), np.zeros(11)
    p[3] = 0.01  # a pitched chassis: the moment arm carries cos p4
    for drop, sign in ((0.13, 1.0), (-0.12, -1.0)):  # axle below: rebound; above: bump
        p[axle] = -drop + (P.a13 if axle == 0 else -P.a23) * np.sin(p[3])
        x = float(np.array(stopped.relative_displacement(p, np.zeros(4)))[2 + axle, 0])
        assert x == pytest.approx(drop) and abs(x) > C
        stop = np.array(stopped.stop_forces(p, v, np.zeros(4))).ravel()
        assert np.sign(stop[axle]) == sign and stop[1 - axle] == 0.0
        assert stop[axle] == pytest.approx(law(x, element=element))
        df = np.array(stopped.applied_forces(p, v, np.zeros(4), np.zeros(2))).ravel()
        df -= np.array(paper.applied_forces(p, v, np.zeros(4), np.zeros(2))).ravel()
        arm = -P.a13 if axle == 0 else P.a23
        expected = np.zeros(11)
        expected[axle], expected[2], expected[3] = 1.0, -1.0, arm * np.cos(p[3])
        assert np.allclose(df, stop[axle] * expected, rtol=1e-12, atol=1e-6)


def static_state(model: TruckModel, a13: float, steps: int = 20) -> np.ndarray:
    """Full coordinates p of the truck at rest with a constant actuator force a13 (N).

    Newton from rest on the accelerations, the force raised in ``steps`` (the
    pneumatic spring bottoms out: a full first step would overshoot past it).
    """
    nq = len(model.state_space_indices)
    q, a = ca.SX.sym("q", nq), ca.SX.sym("a", 1)
    qdd = model.state_space_rhs(q, ca.DM.zeros(nq), ca.DM.zeros(4), a)[nq:]
    solve = ca.rootfinder("static", "newton", ca.Function("r", [q, a], [qdd]))
    qs = ca.DM.zeros(nq)
    for force in np.linspace(0.0, a13, steps + 1)[1:]:
        qs = solve(qs, force)
    return np.array(model.full_coordinates(qs, ca.DM.zeros(nq))[0]).ravel()


def test_a_stop_takes_load_off_the_spring_in_a_static_push():
    # 400 kN pulling the rear axle and the chassis together: 18 mm into the bump stop
    push, zero, u = 400e3, np.zeros(11), np.zeros(4)
    out = []
    for m in (truck(False, actuators=("13",)), truck(True, actuators=("13",))):
        p = static_state(m, push)
        x13 = float(np.array(m.relative_displacement(p, u))[2, 0])
        F13 = float(np.array(m.element_forces(p, zero, u, [push]))[2, 0])
        out.append((x13, F13, float(np.array(m.stop_forces(p, zero, u))[0, 0])))
    (x_free, spring_free, none), (x_stop, spring_stop, stop) = out
    assert none == 0.0 and x_free < x_stop < -C  # the stop holds the axle back
    assert stop < -50e3  # pushing apart: a fifth of the push
    # the pair carries what the spring alone did (to the small change of the geometry)
    assert spring_stop + stop == pytest.approx(spring_free, rel=2e-3)
    assert stop == pytest.approx(law(x_stop))


def test_the_catalogue_and_the_generated_code_know_the_stops():
    stopped = truck(True)
    assert {"stop13", "stop23"} <= set(signal_names(truck(False)))
    q, qd = np.zeros(10), np.zeros(10)
    q[0] = -(C + 0.02)  # the rear axle hanging 20 mm into its rebound stop
    u, a = np.zeros(4), np.zeros(2)
    expected = np.array(stopped.state_space_rhs(q, qd, u, a)).ravel()
    paper = np.array(truck(False).state_space_rhs(q, qd, u, a)).ravel()
    assert not np.allclose(expected, paper)
    rhs = c_functions(stopped, PaperRoad(), 1e-6)[0]
    assert np.array_equal(np.array(rhs(np.r_[q, qd], u, a)).ravel(), expected)
    _, _, fmu_eval, _ = fmu_functions(("13", "23"), "linear", "published", STOPS)
    xdot = np.array(fmu_eval(np.r_[q, qd], u, a, stopped.parameters.as_vector())[0]).ravel()
    assert np.allclose(xdot, expected, rtol=1e-10, atol=1e-9)


# --------------------------------------------------------------------------- #
# on a rough road, and in the scorecard
# --------------------------------------------------------------------------- #
@functools.cache
def class_e_run(stops: bool):
    model = truck(stops, actuators=(), tyre_contact="lift-off")
    return Simulator(model, ISO8608Road("E", 20.0, seed=0)).run(20.0)


def test_the_stops_hold_the_travel_on_a_class_e_road():
    free, held = scorecard(class_e_run(False), skip=2.0), scorecard(class_e_run(True), skip=2.0)
    # without stops the hanging rear axle falls a third of a metre (the issue measured 347 mm)
    assert free.travel_peak_rear > 0.3
    assert free.stop_impacts == 0 and free.stop_force_peak == 0.0
    # with them the travel stays within the stops' stroke, and the impacts are counted
    for peak in (held.travel_peak_rear, held.travel_peak_front):
        assert C < peak < STOPS.reach
    assert held.stop_impacts > 0
    run = class_e_run(True)
    forces = np.abs(run.signals(["stop13", "stop23"]))
    assert held.stop_force_peak == pytest.approx(forces[run.t >= 2.0].max())
    # travel past the clearance is the stop at work: only a travel past its reach is flagged
    assert any("stops" in line for line in implausible((0.35, 0.1), (1.0, 1.0), C))
    assert implausible((held.travel_peak_rear, 0.1), (1.0, 1.0), C, STOPS) == []
    beyond = implausible((STOPS.reach + 0.01, 0.1), (1.0, 1.0), C, STOPS)
    assert len(beyond) == 1 and "reach" in beyond[0] and "rear" in beyond[0]
    assert "stop13" in run.columns() and "stop13" not in class_e_run(False).columns()


def test_impacts_are_entries_into_contact():
    run = class_e_run(True)
    keep = run.t >= 2.0
    contact = np.abs(run.signals(["stop13", "stop23"])[keep]) > 100.0
    entries = int(np.sum(contact[1:] & ~contact[:-1]) + np.sum(contact[0]))
    assert scorecard(run, skip=2.0).stop_impacts == entries
    assert 0 < entries < np.sum(contact)  # each contact lasts more than a sample


def test_the_fixed_step_engine_integrates_the_stops_too():
    model = truck(True, tyre_contact="lift-off")
    road = ISO8608Road("E", 20.0, seed=0)
    t_end, dt = 4.0, 0.002
    held = np.zeros((int(round(t_end / dt)), 2))
    fixed = Simulator(model, road, "state-space", engine="fixed-step").run(
        t_end, dt_out=dt, forces=held
    )
    adaptive = Simulator(model, road).run(t_end, dt_out=dt)
    f, a = fixed.signals(["x13", "stop13"]), adaptive.signals(["x13", "stop13"])
    assert np.max(np.abs(a[:, 1])) > 10e3  # the rear stop is hit in this stretch
    assert np.max(np.abs(f[:, 0] - a[:, 0])) < 1e-3
    assert abs(np.max(np.abs(f[:, 1])) - np.max(np.abs(a[:, 1]))) < 0.05 * np.max(np.abs(a[:, 1]))


# --------------------------------------------------------------------------- #
# refusals
# --------------------------------------------------------------------------- #
REFUSALS = [
    pytest.param(lambda: EndStops(clearance=-0.1), ValueError, ("clearance", "> 0"), id="clear"),
    pytest.param(lambda: EndStops(clearance=float("nan")), ValueError, "clearance", id="nan"),
    pytest.param(
        lambda: EndStops(reference_penetration=0), ValueError, "reference_penetration", id="pen"
    ),
    pytest.param(
        lambda: EndStops(reference_force_rear=-1.0), ValueError, "reference_force_rear", id="F"
    ),
    pytest.param(lambda: EndStops(exponent=1.5), ValueError, ("exponent", ">= 2"), id="n"),
    pytest.param(lambda: EndStops(damping=-0.1), ValueError, ("damping", ">= 0"), id="alpha"),
    pytest.param(lambda: EndStops(damping=True), ValueError, "damping", id="alpha-bool"),
    pytest.param(lambda: EndStops(max_penetration=0.0), ValueError, "max_penetration", id="max"),
    pytest.param(
        lambda: TruckModel(end_stops=EndStops(clearance=0.2)),
        ValueError,
        ("clearance", "bottoming"),
        id="past-bottoming",
    ),
    pytest.param(lambda: TruckModel(end_stops=0.1), TypeError, "end_stops", id="not-stops"),
]


@pytest.mark.parametrize("call, error, fragments", REFUSALS)
def test_bad_end_stops_are_refused(call, error, fragments):
    assert_refuses(call, error, fragments)
