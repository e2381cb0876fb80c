"""The toolkit's own designs (controllers/builtin_designs.py): each beats passive on a
class C road, and LQG and H-infinity are designed for the road given.
"""

import numpy as np
import pytest

from controllers import RoadDisturbance, make_controller
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.conditions import IDEAL
from suspension.roads import ISO8608Road


@pytest.mark.slow
def test_designs_improve_comfort_on_a_class_c_road(model):
    # short version of the README comparison: every design beats passive on a_w
    road = ISO8608Road("C", speed=20.0)
    score = {
        name: run_closed_loop(
            model,
            road,
            make_controller(name, model, conditions=IDEAL),
            6.0,
            formulation="state-space",
            skip=1.0,
            conditions=IDEAL,
        ).scorecard
        for name in ("passive", "lqr", "hinf")
    }
    for name in ("lqr", "hinf"):
        assert score[name].a_w < 0.85 * score["passive"].a_w
        assert score[name].actuator_rms < 15e3
        assert score[name].travel_within_limit


def test_make_controller_designs_lqg_and_hinf_for_the_road_given(model):
    # bug: LQG and H-infinity used to design for class C at 20 m/s whatever the road
    rough_slow = ISO8608Road("D", speed=10.0)
    for name in ("lqg", "hinf"):
        c = make_controller(name, model, rough_slow, conditions=IDEAL)
        assert c.road == RoadDisturbance.for_road(rough_slow)
        assert c.road.gd0 == pytest.approx(4 * RoadDisturbance().gd0)  # class D = 4 × class C
        assert c.road.speed == 10.0
    # and the design really depends on it: the Kalman gain differs from the class C design
    lqg_d = make_controller("lqg", model, rough_slow, conditions=IDEAL)
    lqg_c = make_controller("lqg", model, ISO8608Road("C", speed=20.0), conditions=IDEAL)
    assert np.max(np.abs(lqg_d.estimator.L - lqg_c.estimator.L)) > 0.1 * np.max(
        np.abs(lqg_c.estimator.L)
    )


def test_the_mpc_is_told_the_actuators_rate_limit_as_the_hinf_is(model, monkeypatch):
    """The MPC kept its own 1.5 MN/s whatever the loop's actuator: its hard rate bound
    and its rate weight's normalisation described an actuator the truck did not have.
    (The MPC itself is not built: its settings are caught on the way in.)"""
    import controllers.builtin_designs as builtin
    from scenarios.loop import REALISTIC
    from scenarios.loop.settings import apply_settings

    class Told(Exception):
        pass

    def caught(*args, **kwargs):
        raise Told(args[2])  # MPC(model, road knowledge, settings, ...)

    monkeypatch.setattr(builtin, "MPC", caught)

    def rate_limit(name, conditions):
        road = ISO8608Road("C", speed=20.0, length=100.0)
        with pytest.raises(Told) as told:
            make_controller(name, model, road, conditions=conditions)
        return told.value.args[0].rate_limit

    slow = apply_settings(REALISTIC, {"rate_limit": 2e4})
    for name in ("mpc", "linear-mpc"):
        assert rate_limit(name, slow) == 2e4
        assert rate_limit(name, REALISTIC) == REALISTIC.actuation.actuator.rate_limit == 1.5e6
    assert rate_limit("mpc", IDEAL) == 1.5e6  # an ideal force source: its own default
