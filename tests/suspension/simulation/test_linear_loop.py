"""The compiled linear loop (suspension/simulation/linear_loop.py): one compiled run of
plant, sensors, law, latency and actuator, held to the loop sampled from Python.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controllers import make_controller
from controllers.interface import Controller
from scenarios.loop import REALISTIC, run_closed_loop
from suspension import ISO8608Road, Simulator, TruckModel
from suspension.codegen import library_cache
from suspension.hardware.actuator import IDEAL_ACTUATOR, Actuation, Actuator
from suspension.hardware.sensors import SensorSet
from suspension.simulation import linear_loop, loop_library
from suspension.simulation.engine import LinearFeedback
from suspension.simulation.simulator import output_grid

ROAD = ISO8608Road("C", speed=20.0, seed=5)
SCORES = ("a_w", "vdv", "tyre_load_rms_rear", "tyre_load_rms_front", "travel_peak_rear")
SCORES += ("travel_peak_front", "actuator_rms")


class LawInPython(Controller):
    """A LinearFeedback stepped by hand, sample by sample: the sampled route's reference."""

    name = "law"

    def __init__(self, model: TruckModel, law: LinearFeedback, sample_time: float = 0.02):
        super().__init__(model, law.measurements, sample_time)
        self.law = law
        self.reset()

    def reset_state(self) -> None:
        self.x = np.zeros(self.law.A.shape[0])
        self.a_prev = np.zeros(self.model.n_a)

    def update(self, t, y):
        self.y = np.asarray(y, dtype=float)
        return self.law.C @ self.x + self.law.D @ self.y

    def applied(self, forces):
        law = self.law
        self.x = law.A @ self.x + law.B @ self.y + law.E @ forces + law.F @ self.a_prev
        self.a_prev = np.asarray(forces, dtype=float)

    def linear_form(self) -> LinearFeedback:
        return self.law


def a_law(model: TruckModel, gain: float = 1.0) -> LinearFeedback:
    """A dynamic law on velocities and deflections that acts hard enough to saturate."""
    rng = np.random.default_rng(7)
    measurements = ("chassis_vel_rear", "chassis_vel_front", "x13", "x23")
    n_c = 3
    return LinearFeedback.build(
        measurements,
        model.n_a,
        A=np.diag([0.9, 0.5, -0.3]),
        B=rng.normal(size=(n_c, 4)),
        C=gain * 2e3 * rng.normal(size=(model.n_a, n_c)),
        D=gain * np.array([[-3e4, 0, 1e4, 0], [0, -3e4, 0, 1e4]]),
        E=1e-5 * rng.normal(size=(n_c, model.n_a)),
        F=1e-5 * rng.normal(size=(n_c, model.n_a)),
    )


def both_routes(model, controller, conditions, t_end=3.0, **options):
    """(compiled, sampled) runs of ``controller`` under ``conditions``."""

    def run():
        return run_closed_loop(
            model, ROAD, controller, t_end, conditions=conditions, engine="fixed-step", **options
        )

    compiled = run()
    form = controller.linear_form
    controller.linear_form = lambda: None  # the Python-sampled route
    try:
        sampled = run()
    finally:
        controller.linear_form = form
    return compiled, sampled


def assert_same_run(compiled, sampled, rel=1e-9):
    a1, a0 = compiled.result.actuator_forces, sampled.result.actuator_forces
    assert np.max(np.abs(a0)) > 100.0  # it does act
    np.testing.assert_allclose(a1, a0, rtol=0, atol=rel * np.max(np.abs(a0)))
    np.testing.assert_allclose(compiled.result.p, sampled.result.p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.result.lam, sampled.result.lam, rtol=rel)
    for key in SCORES:
        want, got = getattr(sampled.scorecard, key), getattr(compiled.scorecard, key)
        assert got == pytest.approx(want, rel=rel, abs=1e-15), key
    assert compiled.saturated_fraction == sampled.saturated_fraction


@pytest.mark.parametrize("latency", [0.0, 0.006, 0.02, 0.03])
@pytest.mark.parametrize("actuator", [Actuator(), IDEAL_ACTUATOR], ids=["lag", "ideal"])
def test_any_latency_and_actuator_compiled_is_the_loop_sampled(model, latency, actuator):
    # latency within a sample, of one sample exactly, and beyond one; the actuator's lag
    # and rate limit as plant states or the command acting as it is
    conditions = REALISTIC.replace(actuation=Actuation(actuator, latency=latency))
    c = LawInPython(model, a_law(model))
    compiled, sampled = both_routes(model, c, conditions, force_limit=4e3)
    assert_same_run(compiled, sampled)
    assert 0.05 < compiled.saturated_fraction < 0.95  # the force limit is part of the test


def test_substeps_and_another_output_interval(model):
    # 4 ms output intervals: two Runge–Kutta steps each, a latency of 3 intervals
    conditions = REALISTIC.replace(actuation=Actuation(latency=0.012))
    c = LawInPython(model, a_law(model, gain=0.3))
    compiled, sampled = both_routes(model, c, conditions, dt_out=0.004)
    assert_same_run(compiled, sampled)


@pytest.mark.parametrize("name", ["passive", "skyhook", "lqr", "lqg", "hinf"])
def test_built_in_linear_designs_compiled_are_the_loop_sampled(model, name):
    c = make_controller(name, model, ROAD)  # the realistic loop, with its sensors' noise
    compiled, sampled = both_routes(model, c, c.conditions, t_end=4.0)
    if name != "passive":
        assert_same_run(compiled, sampled)
    else:
        np.testing.assert_array_equal(compiled.result.p, sampled.result.p)
    assert compiled.conditions == sampled.conditions
    if sampled.estimation_error_rms is None:
        assert compiled.estimation_error_rms is None
    else:  # the estimate read out of the compiled law's state, as estimate() reads it
        for state, rms in sampled.estimation_error_rms.items():
            assert compiled.estimation_error_rms[state] == pytest.approx(rms, rel=1e-9), state


def test_an_h_infinity_law_cut_by_the_limit_compiled_is_the_loop_sampled():
    # the empty truck's H∞ law is unstable on its own: its anti-windup term (E) acts
    from suspension import TruckParameters
    from suspension.truck.payload import with_payload

    empty = TruckModel(with_payload(TruckParameters(), 2500.0))
    c = make_controller("hinf", empty, ROAD)
    compiled, sampled = both_routes(empty, c, c.conditions, t_end=4.0, force_limit=4e3)
    assert_same_run(compiled, sampled)
    assert compiled.saturated_fraction > 0.05


@pytest.mark.parametrize("name", ["lqg", "passive"])
def test_casadi_route_is_the_compiled_route(model, monkeypatch, name):
    # without a C compiler the same sample function runs in CasADi's virtual machine
    # (passive's command is structurally zero: a sparse output read through a buffer)
    c = make_controller(name, model, ROAD)
    compiled = run_closed_loop(model, ROAD, c, 2.0, engine="fixed-step")
    monkeypatch.setattr(linear_loop, "USE_C", False)
    in_casadi = run_closed_loop(model, ROAD, c, 2.0, engine="fixed-step")
    a1, a0 = compiled.result.actuator_forces, in_casadi.result.actuator_forces
    np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-12 * max(np.max(np.abs(a0)), 1.0))
    assert compiled.scorecard.a_w == pytest.approx(in_casadi.scorecard.a_w, rel=1e-12)


def test_no_compiler_warns_once_and_runs_in_casadi(model, monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(loop_library, "_LIBRARIES", {})
    monkeypatch.setattr(loop_library.library_cache, "_SAID", set())
    c = make_controller("skyhook", model, ROAD)
    with pytest.warns(RuntimeWarning, match="virtual machine.*no C compiler found"):
        run = run_closed_loop(model, ROAD, c, 1.0, engine="fixed-step")
    assert np.max(np.abs(run.result.actuator_forces)) > 100.0
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        run_closed_loop(model, ROAD, c, 1.0, engine="fixed-step")


def test_the_library_is_built_once_and_found_on_disk(model, monkeypatch):
    c = LawInPython(model, a_law(model, gain=0.5))
    run_closed_loop(model, ROAD, c, 1.0, engine="fixed-step")  # built, or found
    builds = library_cache.BUILDS["count"]
    monkeypatch.setattr(loop_library, "_LIBRARIES", {})  # a new process: only the disk
    run_closed_loop(model, ROAD, c, 1.0, engine="fixed-step")
    assert library_cache.BUILDS["count"] == builds
    # another structure (one more law state) is another library
    law = a_law(model)
    bigger = dataclasses.replace(
        law,
        A=np.pad(law.A, ((0, 1), (0, 1))),
        B=np.pad(law.B, ((0, 1), (0, 0))),
        C=np.pad(law.C, ((0, 0), (0, 1))),
        E=np.pad(law.E, ((0, 1), (0, 0))),
        F=np.pad(law.F, ((0, 1), (0, 0))),
    )
    keys = {key for key in loop_library._LIBRARIES}
    run_closed_loop(model, ROAD, LawInPython(model, bigger), 1.0, engine="fixed-step")
    assert len(set(loop_library._LIBRARIES) - keys) == 1


def test_the_noise_drawn_up_front_is_the_noise_drawn_per_sample():
    sensors = SensorSet()
    names = ["seat_acc", "x13", "chassis_vel_front"]
    one, other = sensors.reader(names, 11), sensors.reader(names, 11)
    exact = np.array([0.5, -0.01, 0.2])
    per_sample = np.array([one(exact) for _ in range(40)])
    block = exact + other.bias + other.sigma * other.draws(40)
    np.testing.assert_array_equal(per_sample, block)
    assert not np.array_equal(block, exact + other.bias + other.sigma * other.draws(40))


def test_a_law_that_diverges_fails_at_the_same_sample_both_ways(model):
    # an unstable law state (×1000 a sample) driving both actuators, no force limit to
    # speak of: the command overflows after about 100 samples
    law = LinearFeedback.build(
        ("chassis_vel_rear",), model.n_a, A=[[1e3]], B=[[1.0]], C=[[1.0], [1.0]]
    )
    conditions = REALISTIC.replace(sensors=SensorSet(noise_scale=0.0), end_stops=None)
    c = LawInPython(model, law)
    messages = []
    for route in ("compiled", "sampled"):
        if route == "sampled":
            c.linear_form = lambda: None
        with pytest.raises(ValueError, match=r"controller 'law' returned non-finite forces") as e:
            run_closed_loop(
                model, ROAD, c, 6.0, conditions=conditions, engine="fixed-step", force_limit=1e12
            )
        messages.append(str(e.value).split(" at t = ")[1])
    assert messages[0] == messages[1]  # the same time


def test_ctrl_c_stops_a_compiled_run_between_chunks(model, monkeypatch):
    monkeypatch.setattr(linear_loop, "CHUNK", 10)
    sim = Simulator(model, ROAD, "state-space", engine="fixed-step")
    grid = output_grid(0.0, 2.0, 0.002)
    law = a_law(model)
    calls = []
    sim.engine.run_linear(grid, 10, law, 1e4, check=lambda: calls.append(1))
    assert len(calls) == 10  # 100 samples in chunks of 10

    def stop():
        calls.append(1)
        if len(calls) > 13:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.engine.run_linear(grid, 10, law, 1e4, check=stop)


def test_an_overridden_update_is_what_runs(model):
    # a subclass that changes update() but not linear_form() runs sampled, as written
    class Halved(LawInPython):
        def update(self, t, y):
            return 0.5 * super().update(t, y)

    law = a_law(model, gain=0.3)
    full = run_closed_loop(model, ROAD, LawInPython(model, law), 2.0, engine="fixed-step")
    half = run_closed_loop(model, ROAD, Halved(model, law), 2.0, engine="fixed-step")
    assert not np.allclose(full.result.actuator_forces, half.result.actuator_forces)
