"""The LQR (controllers/lqr.py): a stabilising Riccati solution, and one that uses the road."""

import numpy as np
import pytest

from controllers import LQR, RoadDisturbance
from scenarios.loop.runner import run_closed_loop
from suspension.hardware.conditions import IDEAL
from suspension.roads import ISO8608Road


def test_lqr_riccati_solution_stabilises_the_plant(model):
    c = LQR(model)
    dp = c.design
    A_cl = dp.A - dp.B @ c.K
    assert np.all(np.linalg.eigvals(A_cl).real < 0)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(A_cl)), np.sort_complex(c.poles))
    # and it changes the plant: the open-loop poles are not the closed-loop ones
    assert not np.allclose(np.sort(np.linalg.eigvals(dp.A).real), np.sort(c.poles.real))


@pytest.mark.slow
def test_lqr_with_a_road_model_runs_and_uses_the_road(model):
    # bug: LQR(road=...) declared measurements that were not signals
    road = ISO8608Road("C", speed=20.0)
    informed = LQR(model, road=RoadDisturbance.for_road(road))
    assert informed.measurements[-3:] == ("u_rear", "u_front", "seat_acc")
    runs = {
        c.name + str(i): run_closed_loop(
            model, road, c, 4.0, formulation="state-space", skip=1.0, conditions=IDEAL
        ).scorecard
        for i, c in enumerate((LQR(model), informed))
    }
    # knowing the road height under the wheels is worth something
    assert runs["lqr1"].a_w < 0.9 * runs["lqr0"].a_w


def test_a_riccati_failure_is_a_runtime_error_naming_the_weights():
    """Weights at which SLICOT finds its Riccati solution inaccurate (a tuner met them):
    a RuntimeError a tuner counts as an infeasible trial, not SLICOT's warning class."""
    from controllers import RideWeights
    from controllers.lqr import lqr_design
    from suspension import TruckModel

    weights = RideWeights(comfort=76.09, effort=0.5174, travel=0.1036, road_holding=0.01338)
    with pytest.raises(RuntimeError, match="LQR design failed for weights"):
        lqr_design(TruckModel(), weights, RoadDisturbance(), 0.0159)
