"""The honest closed loop: tyres that lift off, actuators, latency, sensors, preview.

Each test checks behaviour that could be wrong: a count of lift-off on a
road that makes the wheel leave, a lag that reaches 63 % at its time
constant, a latency that shifts the force by exactly its length, noise that
is the seed's own, and controllers that know the road only from the
preview sensor.
"""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import numpy as np
import pytest

from controllers import LQG, LQR, ExactRoad, MeasuredRoad, make_controller
from scenarios.experiments.compare import compare
from scenarios.experiments.decomposition import decomposition_steps
from scenarios.experiments.road_names import make_road
from scenarios.experiments.scenario_file import load_scenario
from scenarios.loop import IDEAL, REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension import Simulator, TruckModel
from suspension.hardware.actuator import Actuation, Actuator
from suspension.hardware.preview_sensor import PreviewSensor, PreviewSpec
from suspension.hardware.sensors import Sensor, SensorSet
from suspension.metrics import scorecard
from suspension.roads import FlatRoad, Pothole
from suspension.simulation.simulator import output_grid
from suspension.truck.model import contact_load

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def lift_off_model():
    return TruckModel(tyre_contact="lift-off")


# ---------------------------------------------------------------------- tyres
def test_contact_law_is_c1_and_never_negative():
    load = np.linspace(-500.0, 500.0, 20001)
    c = contact_load(load)
    assert np.all(c >= 0)
    assert np.all(c[load <= -100] == 0) and np.allclose(c[load >= 100], load[load >= 100])
    assert np.max(np.abs(c - np.maximum(load, 0))) == pytest.approx(25.0, rel=1e-3)
    slope = np.diff(c) / np.diff(load)
    assert np.max(np.abs(np.diff(slope))) < 1e-2  # no jump in the slope


def test_equilibrium_is_that_of_the_paper_with_lift_off(lift_off_model):
    paper = TruckModel()
    assert np.max(np.abs(lift_off_model.equilibrium.residual)) < 1e-6
    assert lift_off_model.equilibrium.lam == pytest.approx(paper.equilibrium.lam, rel=1e-12)


@pytest.mark.parametrize("formulation", ["ggl", "state-space", "index1"])
def test_deep_pothole_lifts_the_wheel_off_and_the_tyre_never_pulls(lift_off_model, formulation):
    road = Pothole(speed=20.0, depth=0.25, length=3.0, start=5.0)
    res = Simulator(lift_off_model, road, formulation, rtol=1e-7, atol=1e-9).run(1.2, dt_out=0.002)
    sc = scorecard(res, skip=0.0)
    loads = res.signals(["tyre_load_rear", "tyre_load_front"])
    assert loads.min() >= 0.0
    assert sc.lift_off and sc.lift_off_count >= 2  # both wheels leave the road
    assert 0 < sc.lift_off_fraction < 0.5
    # the linear tyre on the same road pulls the wheel down: a negative load
    linear = Simulator(TruckModel(), road, formulation, rtol=1e-7, atol=1e-9).run(1.2, dt_out=0.002)
    assert linear.signals(["tyre_load_front"]).min() < -1e3


def test_lift_off_formulations_agree(lift_off_model):
    road = Pothole(speed=20.0, depth=0.25, length=3.0, start=5.0)
    runs = [
        Simulator(lift_off_model, road, f, rtol=1e-8, atol=1e-10).run(1.0, dt_out=0.002)
        for f in ("ggl", "state-space")
    ]
    assert np.max(np.abs(runs[0].p[:, 8] - runs[1].p[:, 8])) < 1e-5


# ------------------------------------------------------------------ actuators
def _step_feedback(t_step: float):
    def feedback(t, p, v, u, a):
        return np.array([1000.0, 0.0]) if t >= t_step - 1e-12 else np.zeros(2)

    return feedback


@pytest.mark.parametrize(
    ("engine", "formulation"), [("adaptive", "ggl"), ("fixed-step", "state-space")]
)
def test_actuator_step_reaches_63_percent_at_its_time_constant(engine, formulation):
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), formulation, engine=engine, rtol=1e-9, atol=1e-11)
    grid = output_grid(0.0, 0.2, 0.002)
    actuator = Actuator(bandwidth_hz=5.0, rate_limit=None)
    res = sim.engine.run(grid, 5, _step_feedback(0.05), actuation=Actuation(actuator, 0.0))
    tau = actuator.time_constant
    i = int(np.argmin(np.abs(res.t - (0.05 + tau))))
    expected = 1 - np.exp(-(res.t[i] - 0.05) / tau)
    assert res.actuator_forces[i, 0] / 1000.0 == pytest.approx(expected, abs=2e-5)
    assert res.actuator_forces[i, 0] / 1000.0 == pytest.approx(0.632, abs=0.02)


def test_rate_limit_holds():
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), "state-space", engine="fixed-step")
    grid = output_grid(0.0, 0.2, 0.002)
    actuator = Actuator(bandwidth_hz=20.0, rate_limit=2e4)
    res = sim.engine.run(grid, 5, _step_feedback(0.05), actuation=Actuation(actuator, 0.0))
    rate = np.diff(res.actuator_forces[:, 0]) / 0.002
    assert rate.max() == pytest.approx(2e4, rel=1e-3)


@pytest.mark.parametrize(
    ("engine", "formulation"), [("adaptive", "ggl"), ("fixed-step", "state-space")]
)
def test_latency_shifts_the_force_by_exactly_its_length(engine, formulation):
    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), formulation, engine=engine)
    grid = output_grid(0.0, 0.2, 0.002)
    ideal = Actuator(bandwidth_hz=None, rate_limit=None)
    forces = [
        sim.engine.run(
            grid, 5, _step_feedback(0.05), actuation=Actuation(ideal, lat)
        ).actuator_forces[:, 0]
        for lat in (0.0, 0.006)
    ]
    assert np.array_equal(forces[1][3:], forces[0][:-3])
    assert forces[0][np.searchsorted(grid, 0.05) + 1] == 1000.0


def test_latency_off_the_output_grid_is_refused():
    with pytest.raises(ValueError, match=r"latency = 0\.003 s must be a whole multiple"):
        Actuation(latency=0.003).delay_intervals(0.002)
    with pytest.raises(ValueError, match=r"bandwidth_hz must be a finite number > 0 Hz"):
        Actuator(bandwidth_hz=-1.0)


# -------------------------------------------------------------------- sensors
def test_sensor_noise_is_reproducible_by_seed_and_differs_between_seeds():
    sensors = SensorSet([Sensor("seat_acc", 0.1, bias=0.02), Sensor("x13", 1e-3)])
    draws = [sensors.reader(["seat_acc", "x13"], s)(np.zeros(2)) for s in (3, 3, 4)]
    assert np.array_equal(draws[0], draws[1]) and not np.allclose(draws[0], draws[2])
    many = sensors.reader(["seat_acc"], 0)
    values = np.array([many(np.zeros(1))[0] for _ in range(4000)])
    assert values.mean() == pytest.approx(0.02, abs=0.01)
    assert values.std() == pytest.approx(0.1, rel=0.05)


def test_closed_loop_noise_by_seed():
    model, road = TruckModel(), make_road("iso:C", speed=20.0, seed=1, length=200)
    lqg = LQG(model, sample_time=0.02)  # made by hand: runs under the conditions given
    sensed = IDEAL.replace(sensors=SensorSet())
    runs = [
        run_closed_loop(model, road, lqg, 2.0, engine="fixed-step", conditions=sensed, seed=s)
        for s in (5, 5, 6)
    ]
    forces = [r.result.actuator_forces for r in runs]
    assert np.array_equal(forces[0], forces[1]) and not np.allclose(forces[0], forces[2])


def test_a_controller_reading_what_no_sensor_measures_is_refused():
    model, road = TruckModel(), make_road("iso:C", speed=20.0, seed=1, length=200)
    # reads the exact state; made by hand, so the sensors, not the stamp, refuse it
    lqr = LQR(model)
    sensed = IDEAL.replace(sensors=SensorSet())
    with pytest.raises(ValueError, match="which no sensor measures"):
        run_closed_loop(model, road, lqr, 1.0, engine="fixed-step", conditions=sensed)


# -------------------------------------------------------------------- preview
class SpyRoad(Pothole):
    """A road that notes which modules read it."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.readers: set[str] = set()

    def _note(self):
        for frame in inspect.stack()[2:6]:
            self.readers.add(frame.frame.f_globals.get("__name__", "?"))

    def height(self, x):
        self._note()
        return super().height(x)

    def wheel_inputs(self, t, wheelbase):
        self._note()
        return super().wheel_inputs(t, wheelbase)


@pytest.mark.parametrize("name", ["mpc", "lq-preview", "mpc-no-preview"])
def test_controllers_get_the_road_only_from_the_preview_sensor(name):
    model = TruckModel()
    road = SpyRoad(speed=15.0, depth=0.04, length=0.8, start=10.0)
    controller = make_controller(name, model, road, conditions=REALISTIC)
    assert isinstance(controller.road_knowledge, MeasuredRoad)
    assert not any(isinstance(v, type(road).__mro__[1]) for v in vars(controller).values())
    run_closed_loop(model, road, controller, 1.2, engine="fixed-step", conditions=REALISTIC)
    assert not any(n.startswith("controllers") for n in road.readers), road.readers
    assert "suspension.hardware.preview_sensor" in road.readers


def test_the_spy_sees_a_controller_that_reads_the_road():
    model = TruckModel()
    road = SpyRoad(speed=15.0, depth=0.04, length=0.8, start=10.0)
    # the spy does see a controller that reads the road: the ideal MPC
    ideal = make_controller("mpc", model, road, conditions=IDEAL)
    assert isinstance(ideal.road_knowledge, ExactRoad)
    road.readers.clear()
    run_closed_loop(model, road, ideal, 0.2, engine="fixed-step", conditions=IDEAL)
    assert "controllers.road_knowledge" in road.readers


def test_preview_sensor_reports_heights_ahead_with_latency_and_speed_error():
    road = Pothole(speed=20.0, depth=0.05, length=1.0, start=12.0)
    spec = PreviewSpec(look_ahead=10.0, height_noise=0.0, latency=0.05, speed_error=0.02)
    sensor = PreviewSensor(road, spec)
    first = sensor.read(0.02)
    assert first.positions.size == 0  # the first reading is still under way
    reading = sensor.read(0.2)
    true_x = reading.positions / 1.02
    assert true_x.max() == pytest.approx(20.0 * 0.15 + 10.0, abs=0.1)
    assert np.allclose(reading.heights, road.height(true_x)[0])
    assert reading.speed == pytest.approx(20.4)


def test_measured_road_gives_the_rear_wheel_what_the_front_met():
    road = Pothole(speed=20.0, depth=0.05, length=2.0, start=2.0)
    model = TruckModel()
    sensor = PreviewSensor(road, PreviewSpec(look_ahead=0.0, height_noise=0.0))
    knowledge = MeasuredRoad(model.wheelbase, look_ahead=0.0, smoothing=0.1)
    for t in np.arange(0.0, 0.2, 0.01):
        knowledge.observe(sensor.read(t))
    ahead = 0.2 + np.array([0.0, 0.05, 0.1])
    exact = np.asarray(road.wheel_inputs(ahead, model.wheelbase))
    got = knowledge.wheel_inputs(ahead)
    assert np.allclose(got[:, 0], exact[:, 0], atol=2e-3)  # rear: known from the front
    assert np.allclose(got[:, 1], got[0, 1])  # front: nothing ahead is known, held


# ---------------------------------------------------------------- the modes
def _reference_a_w(mode: str, name: str) -> float:
    """a_w of ``name`` on iso-c-20 as measured before the restructuring (tests/data)."""
    data = json.loads((Path(__file__).parent / "data" / "iso_c_20_a_w.json").read_text())
    return data[mode][name]


@pytest.mark.slow
def test_ideal_mode_reproduces_the_reference_ideal_numbers():
    plan = load_scenario("iso-c-20").plan()
    names = ["passive", "lqr", "hinf"]
    runs = compare(
        plan.road, names, plan.duration, conditions=IDEAL, progress=False, **plan.run_options()
    )
    for name in names:
        assert runs[name].scorecard.a_w == pytest.approx(_reference_a_w("ideal", name), rel=1e-9)
        assert runs[name].conditions["mode"] == "ideal"


def test_realistic_mpc_is_stable_and_reports_what_it_knew():
    model = TruckModel()
    road = make_road("iso:D", speed=20.0, seed=2, length=200)
    mpc = make_controller("mpc", model, road, conditions=REALISTIC)
    run = run_closed_loop(model, road, mpc, 4.0, engine="fixed-step", conditions=REALISTIC)
    c = run.conditions
    assert c["mode"] == "realistic" and c["estimator"] == "ekf"
    assert c["preview_m"] == 15.0 and c["latency_s"] == 0.01 and c["actuator_bandwidth_hz"] == 10.0
    assert run.scorecard.travel_peak_rear < 0.1 and run.scorecard.travel_peak_front < 0.1
    assert run.estimation_error_rms["v3"] < 0.05
    passive = run_closed_loop(
        model,
        road,
        make_controller("passive", model, road, conditions=REALISTIC),
        4.0,
        engine="fixed-step",
        conditions=REALISTIC,
    )
    assert run.scorecard.a_w < 0.7 * passive.scorecard.a_w


def test_decomposition_adds_one_realism_at_a_time():
    steps = decomposition_steps()
    assert steps[0] == ("ideal", IDEAL.replace(sample_time=REALISTIC.sample_time))
    last = steps[-1][1]
    assert last.sensors is REALISTIC.sensors and last.preview == REALISTIC.preview
    assert last.actuation == REALISTIC.actuation and last.tyre_contact == REALISTIC.tyre_contact


def test_measured_latency_is_the_controllers_own_compute_time():
    import time as _time

    model = TruckModel()
    sim = Simulator(model, FlatRoad(20.0), "state-space", engine="fixed-step")
    grid = output_grid(0.0, 0.1, 0.002)
    step = _step_feedback(0.05)

    def slow(t, p, v, u, a):
        _time.sleep(0.0045)  # more than two output intervals of compute
        return step(t, p, v, u, a)

    ideal = Actuator(bandwidth_hz=None, rate_limit=None)
    res = sim.engine.run(grid, 5, slow, actuation=Actuation(ideal, measured_latency=True))
    k = int(np.searchsorted(grid, 0.05))
    force = res.actuator_forces[:, 0]
    assert np.all(force[k + 1 : k + 3] == 0.0)  # not before 4.5 ms have passed
    assert force[k + 10] == 1000.0


def test_equal_effort_tuning_reaches_the_target_force():
    from scenarios.experiments.equal_effort import tune_effort

    road = make_road("iso:C", speed=20.0, seed=3, length=100)
    tuned = tune_effort("lqr", 2500.0, road, 3.0, engine="fixed-step")
    assert tuned.reached and tuned.evaluations <= 8
    assert tuned.run.scorecard.actuator_rms == pytest.approx(2500.0, rel=0.02)
    assert tuned.scale > 1  # less force than the default design: a larger effort weight
    with pytest.raises(ValueError, match="has no effort weight"):
        tune_effort("passive", 2500.0, road, 3.0)


def test_compare_json_says_what_each_controller_knew(capsys):
    import json

    from scenarios.cli import main

    args = ["compare", "--controllers", "passive,lqg,mpc", "--t-end", "0.6", "--out", ""]
    args += ["--engine", "fixed-step", "--json"]
    assert main(args) == 0
    runs = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    lqg, mpc = runs["lqg"], runs["mpc"]
    assert lqg["mode"] == mpc["mode"] == "realistic"
    assert lqg["latency_s"] == 0.01 and lqg["actuator_bandwidth_hz"] == 10.0
    assert lqg["estimator"] == "kalman" and mpc["estimator"] == "ekf"
    assert "seat_acc" in lqg["sensors"] and mpc["preview_m"] == 15.0 and lqg["preview_m"] == 0.0
    assert set(mpc["estimation_error_rms"]) >= {"v3", "v9"}
    assert 0.0 <= runs["passive"]["lift_off_fraction"] <= 1.0
    assert main([*args, "--ideal"]) == 0
    ideal = {r["controller"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    assert ideal["mpc"]["mode"] == "ideal" and ideal["mpc"]["sensors"] is None
    assert ideal["mpc"]["preview_m"] is None and ideal["mpc"]["estimation_error_rms"] is None


def test_command_schedule_is_the_rule_a_command_acts_from_its_delay_on():
    # against the plain rule: commands[k + d:] = command, every sample, on random runs
    from suspension.hardware.actuator import IDEAL_ACTUATOR
    from suspension.simulation.engine import CommandSchedule

    rng = np.random.default_rng(2)
    for trial in range(200):
        n, hold = int(rng.integers(5, 60)), int(rng.integers(1, 6))
        measured = trial % 2 == 0
        latency = 0.0 if measured else 0.002 * int(rng.integers(0, 8))
        act = Actuation(IDEAL_ACTUATOR, latency=latency, measured_latency=measured)
        schedule, plain = CommandSchedule(n, 2, act, 0.002), np.zeros((n, 2))
        for k in range(0, n, hold):
            command = rng.integers(0, 2, 2).astype(float)  # repeats: runs must merge
            compute = float(rng.uniform(0, 0.02))
            assert np.array_equal(schedule.in_effect(k), plain[k - 1] if k else np.zeros(2))
            plain[k + act.delay_intervals(0.002, compute) :] = command
            schedule.take(k, command, compute)
            kb = min(k + hold, n)
            block = plain[k:kb]
            change = [0, *(np.flatnonzero(np.any(block[1:] != block[:-1], axis=1)) + 1), kb - k]
            runs = schedule.pieces(k, kb)
            assert [(i, j) for i, j, _ in runs] == [
                (k + a, k + b) for a, b in zip(change[:-1], change[1:])
            ]
            assert all(np.array_equal(c, plain[i]) for i, _, c in runs)
        assert np.array_equal(schedule.commands, plain)
