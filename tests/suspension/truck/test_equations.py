"""The truck's equations (suspension/truck/equations.py): the tyre contact law and the
lift-off it makes on a road that throws the wheels.
"""

from __future__ import annotations

import numpy as np
import pytest

from suspension import Simulator, TruckModel
from suspension.metrics import scorecard
from suspension.roads import Pothole
from suspension.truck.model import contact_load


@pytest.fixture(scope="module")
def lift_off_model():
    return TruckModel(tyre_contact="lift-off")


def test_contact_law_is_c1_and_never_negative():
    load = np.linspace(-500.0, 500.0, 20001)
    c = contact_load(load)
    assert np.all(c >= 0)
    assert np.all(c[load <= -100] == 0) and np.allclose(c[load >= 100], load[load >= 100])
    assert np.max(np.abs(c - np.maximum(load, 0))) == pytest.approx(25.0, rel=1e-3)
    slope = np.diff(c) / np.diff(load)
    assert np.max(np.abs(np.diff(slope))) < 1e-2  # no jump in the slope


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
