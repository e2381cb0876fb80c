"""The shipped designs against what they were not told (the issue of fair designs):
an accelerometer bias, and for the preview controllers a longer latency."""

from __future__ import annotations

import dataclasses

import pytest

from controllers import make_controller
from scenarios.experiments.scenario_file import load_scenario
from scenarios.loop import REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel
from suspension.hardware.conditions import ABSOLUTE_PREVIEW
from suspension.hardware.sensors import ACCELEROMETERS, SENSOR_CATALOGUE, SensorSet

T_END, SKIP = 8.0, 2.0
BIASED = REALISTIC.replace(
    sensors=SensorSet(
        [
            dataclasses.replace(s, bias=0.05) if s.signal in ACCELEROMETERS else s
            for s in SENSOR_CATALOGUE.values()
        ]
    )
)
LATER = REALISTIC.replace(actuation=dataclasses.replace(REALISTIC.actuation, latency=0.02))


@pytest.fixture(scope="module")
def setting():
    model, road = TruckModel(), load_scenario("iso-c-20").road
    passive = {}
    for label, conditions in (("plain", REALISTIC), ("biased", BIASED), ("later", LATER)):
        c = make_controller("passive", model, road, conditions=conditions)
        passive[label] = run_closed_loop(
            model, road, c, T_END, conditions=conditions, skip=SKIP
        ).scorecard.a_w
    return model, road, passive


def _cut(setting, name, conditions, label, told=None):
    model, road, passive = setting
    c = make_controller(name, model, road, conditions=conditions, design_conditions=told)
    run = run_closed_loop(model, road, c, T_END, conditions=conditions, skip=SKIP)
    assert run.infeasible is None, run.infeasible
    return run.scorecard.a_w / passive[label] - 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["skyhook", "lqr", "hinf", "lq-preview", "mpc"])
def test_an_accelerometer_bias_moves_no_design_by_three_points(setting, name):
    """0.05 m/s² (rad/s² for the pitch) on every accelerometer, which no design is told
    of: each keeps its cut against passive within 3 points."""
    plain = _cut(setting, name, REALISTIC, "plain")
    biased = _cut(setting, name, BIASED, "biased", told=REALISTIC)
    assert plain < 0 and abs(biased - plain) < 0.03, (plain, biased)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lq-preview", "mpc"])
def test_ten_ms_of_latency_the_preview_designs_were_not_told_of(setting, name):
    """Designed for the realistic 10 ms, run with 20 ms: both keep a cut of 50 % or more
    (before they modelled the actuator lag: −15 % for the MPC)."""
    assert _cut(setting, name, LATER, "later", told=REALISTIC) <= -0.50


ABSOLUTE = REALISTIC.replace(preview=ABSOLUTE_PREVIEW)


def test_the_body_mounted_preview_sensor_keeps_the_cut_within_five_points(setting):
    """The realistic sensor on the chassis, compensated by its IMU, against the idealised
    one of absolute heights (passive reads no preview: one passive run for both).  The
    LQ preview here; the MPC was measured (README: −74.3 against −74.8 % on iso-c-20)."""
    name = "lq-preview"
    body = _cut(setting, name, REALISTIC, "plain")
    absolute = _cut(setting, name, ABSOLUTE, "plain")
    assert absolute < -0.5 and abs(body - absolute) < 0.05, (body, absolute)
