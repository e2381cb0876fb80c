"""The baselines (controllers/baselines.py): passive is the open loop, skyhook damps the
chassis, and the settings they refuse.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from refusals import assert_refuses

import controllers
import suspension
from controllers import Passive, Skyhook
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, simulate
from suspension.hardware.conditions import IDEAL
from suspension.roads import CosineBump

INF, NAN = math.inf, math.nan


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


def test_passive_controller_equals_the_open_loop_run(model):
    road = CosineBump(height=0.02, length=1.0, start=3.0, speed=15.0)
    run = run_closed_loop(
        model,
        road,
        Passive(model),
        2.0,
        formulation="state-space",
        rtol=1e-8,
        atol=1e-10,
        conditions=IDEAL,
    )
    open_loop = simulate(model, road, 2.0, "state-space", rtol=1e-8, atol=1e-10, dt_out=0.002)
    # two integration routes (restarted every sample vs one long run) at rtol 1e-8;
    # the long run must not step over the short bump
    assert np.max(np.abs(open_loop.p)) > 1e-3
    assert np.max(np.abs(run.result.p - open_loop.p)) < 1e-5 * np.max(np.abs(open_loop.p))


def test_skyhook_damps_the_chassis(model):
    road = CosineBump(height=0.03, length=2.0, start=2.0, speed=15.0)
    rms = {}
    for c in (Passive(model), Skyhook(model, 30e3)):
        res = run_closed_loop(
            model, road, c, 3.0, formulation="state-space", conditions=IDEAL
        ).result
        rms[c.name] = np.sqrt(np.mean(res.v[:, 2] ** 2))
        # a positive skyhook force pulls the chassis down when it moves up
    assert rms["skyhook"] < 0.8 * rms["passive"]


def test_baseline_inputs_are_validated(model):
    with pytest.raises(ValueError, match="sample_time"):
        Passive(model, sample_time=0.0)
    with pytest.raises(ValueError, match="skyhook needs actuators"):
        Skyhook(TruckModel(actuators=("56",)))


API_CASES = [
    pytest.param(
        lambda: controllers.Passive(_model(), sample_time=0),
        ValueError,
        "sample_time",
        id="passive-sample-time-0",
    ),
    pytest.param(
        lambda: controllers.Passive(_model(), sample_time=NAN),
        ValueError,
        "sample_time",
        id="passive-sample-time-nan",
    ),
    pytest.param(
        lambda: controllers.Passive("truck"), TypeError, "model", id="passive-model-string"
    ),
    pytest.param(
        lambda: controllers.Skyhook(_model(), c_sky=-1.0),
        ValueError,
        "c_sky",
        id="skyhook-c-sky-negative",
    ),
    pytest.param(
        lambda: controllers.Skyhook(suspension.TruckModel(actuators=("34",))),
        ValueError,
        "actuators",
        id="skyhook-on-engine-mount",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    _model()  # built outside the timing
    assert_refuses(call, error, fragments)
