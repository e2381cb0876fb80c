"""What a controller knows of the road (controllers/road_knowledge.py): only what the
preview sensor saw, held flat beyond its reach, and the values refused.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from refusals import assert_refuses

from controllers import ExactRoad, MeasuredRoad, make_controller
from scenarios.loop import IDEAL, REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, roads
from suspension.hardware.preview_sensor import (
    BODY_MOUNTED_PREVIEW,
    PreviewReading,
    PreviewSensor,
    PreviewSpec,
)
from suspension.roads import Pothole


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


INF, NAN = math.inf, math.nan


def _flat() -> roads.Road:
    return roads.FlatRoad(20.0)


def _knowledge(road, spec, look_ahead, t_end, wheelbase=4.0, smoothing=0.5) -> MeasuredRoad:
    sensor, knowledge = PreviewSensor(road, spec), MeasuredRoad(wheelbase, look_ahead, smoothing)
    for t in np.arange(0.0, t_end + 1e-9, 0.02):
        knowledge.observe(sensor.read(t))
    return knowledge


@pytest.mark.slow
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


@pytest.mark.slow
def test_the_spy_sees_a_controller_that_reads_the_road():
    model = TruckModel()
    road = SpyRoad(speed=15.0, depth=0.04, length=0.8, start=10.0)
    # the spy does see a controller that reads the road: the ideal MPC
    ideal = make_controller("mpc", model, road, conditions=IDEAL)
    assert isinstance(ideal.road_knowledge, ExactRoad)
    road.readers.clear()
    run_closed_loop(model, road, ideal, 0.2, engine="fixed-step", conditions=IDEAL)
    assert "controllers.road_knowledge" in road.readers


def test_a_body_mounted_sensor_in_the_loop_reads_the_plant(monkeypatch):
    """The runner hands a body-mounted sensor the plant's coordinates and the plant."""
    model = TruckModel()
    road = roads.ISO8608Road("C", speed=20.0, seed=0, length=200.0)
    conditions = REALISTIC.replace(preview=BODY_MOUNTED_PREVIEW)
    seen = []
    read = PreviewSensor.read

    def spy(self, t, p=None, *, model=None):
        seen.append((t, None if p is None else np.array(p), model))
        return read(self, t, p, model=model)

    monkeypatch.setattr(PreviewSensor, "read", spy)
    controller = make_controller("lq-preview", model, road, conditions=conditions)
    run_closed_loop(model, road, controller, 0.5, engine="fixed-step", conditions=conditions)
    assert len(seen) == 25  # every sample
    for _, p, plant in seen:
        assert p.shape == (model.n_p,)
        assert plant.tyre_contact == conditions.tyre_contact  # the plant, not the design
        assert plant.parameters == model.parameters
    assert np.any([np.any(p != 0) for _, p, _ in seen])  # the truck moved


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


def test_measured_road_is_held_flat_beyond_its_reach():
    """A ramp road: beyond what it may use, the last height, with zero slope."""
    road = roads.FourierRoad(np.linspace(0.0, 2.0, 2001), 0.1, speed=10.0)  # 1 % grade
    spec = PreviewSpec(look_ahead=10.0, height_noise=0.0, resolution=0.1)
    k = _knowledge(road, spec, look_ahead=6.0, t_end=1.0)
    front_now, reach = 10.0 * 1.0, 10.0 * 1.0 + 6.0
    held = road.height(np.array([reach]))[0][0]
    far = k.wheel_inputs(np.array([2.0, 3.0, 10.0]))  # front wheel at 20, 30, 100 m
    assert np.allclose(far[:, 1], held, atol=1e-9) and np.all(far[:, 3] == 0.0)
    # just beyond the reach, within the smoothing window: no slope made up from the hold
    edge = k.wheel_inputs(np.array([(reach + 0.1) / 10.0]))[0]
    assert edge[3] == 0.0 and edge[1] == pytest.approx(held, abs=0.01 * 0.25)
    # within the reach: the road itself, and its slope (times the speed)
    near = k.wheel_inputs(np.array([1.0, 1.2]))
    x_front = 10.0 * np.array([1.0, 1.2])
    assert np.allclose(near[:, 1], road.height(x_front)[0], atol=1e-6)
    assert np.allclose(near[:, 3], 10.0 * 0.01, rtol=1e-3)
    # the rear wheel meets the front wheel's road one wheelbase later
    assert np.allclose(near[:, 0], road.height(x_front - 4.0)[0], atol=1e-6)
    assert front_now < reach


def test_measured_road_before_the_start_is_flat_zero():
    road = roads.CosineBump(height=0.05, length=2.0, start=1.0, speed=10.0)
    k = _knowledge(road, PreviewSpec(look_ahead=5.0, height_noise=0.0), 5.0, t_end=0.0)
    rear = k.wheel_inputs(np.array([0.0, 0.1]))[:, [0, 2]]
    assert np.all(rear == 0.0)  # the rear wheel is still 4 m before the start of the road


@pytest.mark.parametrize("sensor_range", [15.0, 40.0, 100.0])
def test_wheelbase_knowledge_keeps_the_road_under_the_wheels(sensor_range):
    """A long-range sensor must not make a wheelbase-preview knowledge forget the road
    under the wheels (it kept points by the newest reading, not by the front wheel)."""
    road = roads.CosineBump(height=0.05, length=2.0, start=5.0, speed=10.0)
    spec = PreviewSpec(look_ahead=sensor_range, height_noise=0.0)
    reference = _knowledge(road, PreviewSpec(look_ahead=0.0, height_noise=0.0), 0.0, t_end=1.0)
    k = _knowledge(road, spec, 0.0, t_end=1.0)  # front wheel at 10 m, rear at 6 m: on the bump
    t = np.array([1.0])
    assert k.wheel_inputs(t)[0, 0] == pytest.approx(reference.wheel_inputs(t)[0, 0], abs=1e-9)
    assert k.wheel_inputs(t)[0, 0] > 0.04


def test_measured_road_forgets_its_readings_on_reset():
    road = roads.CosineBump(height=0.05, length=2.0, start=1.0, speed=10.0)
    k = _knowledge(road, PreviewSpec(look_ahead=5.0, height_noise=0.0), 5.0, t_end=0.5)
    k.reset()
    with pytest.raises(RuntimeError, match="no preview reading"):
        k.wheel_inputs([0.0])
    k.observe(PreviewReading(0.0, np.zeros(0), np.zeros(0), 10.0))
    assert np.all(k.wheel_inputs(np.array([0.2, 0.5])) == 0.0)


REALISM_CASES = [
    # road knowledge
    pytest.param(lambda: MeasuredRoad(0.0, 10.0), ValueError, ("wheelbase", "> 0"), id="wb-0"),
    pytest.param(lambda: MeasuredRoad(-4.0, 10.0), ValueError, "wheelbase", id="wb-negative"),
    pytest.param(lambda: MeasuredRoad(NAN, 10.0), ValueError, "wheelbase", id="wb-nan"),
    pytest.param(lambda: MeasuredRoad(True, 10.0), ValueError, "wheelbase", id="wb-bool"),
    pytest.param(lambda: MeasuredRoad("4", 10.0), ValueError, "wheelbase", id="wb-string"),
    pytest.param(
        lambda: MeasuredRoad(4.0, -1.0), ValueError, ("look_ahead", ">= 0"), id="reach-negative"
    ),
    pytest.param(lambda: MeasuredRoad(4.0, NAN), ValueError, "look_ahead", id="reach-nan"),
    pytest.param(lambda: MeasuredRoad(4.0, INF), ValueError, "look_ahead", id="reach-inf"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, 0.0), ValueError, "smoothing", id="smooth-0"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, True), ValueError, "smoothing", id="smooth-bool"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, "0.5"), ValueError, "smoothing", id="smooth-str"),
    pytest.param(lambda: MeasuredRoad(4.0, 10.0, None), ValueError, "smoothing", id="smooth-none"),
    pytest.param(
        lambda: MeasuredRoad(4.0, 10.0).observe(None), TypeError, "PreviewReading", id="observe"
    ),
    pytest.param(
        lambda: MeasuredRoad(4.0, 10.0).wheel_inputs([0.0]),
        RuntimeError,
        "no preview reading",
        id="wheel-inputs-before-any-reading",
    ),
    pytest.param(lambda: ExactRoad("iso-c", 4.0), TypeError, "road", id="exact-road-string"),
    pytest.param(lambda: ExactRoad(_flat(), 0.0), ValueError, "wheelbase", id="exact-wb-0"),
    pytest.param(lambda: ExactRoad(_flat(), NAN), ValueError, "wheelbase", id="exact-wb-nan"),
]


@pytest.mark.parametrize("call, error, fragments", REALISM_CASES)
def test_api_refuses_bad_realism_input(call, error, fragments):
    assert_refuses(call, error, fragments)
