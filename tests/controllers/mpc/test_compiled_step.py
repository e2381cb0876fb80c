"""The compiled and mixed SQP steps (controllers/mpc/compiled_step.py,
compiled_assembly.py): the Python path's forces, built once into a tmp cache.
"""

import numpy as np
import pytest
from mpc_cases import BUMP, COMPILED, HAS_CC, MIXED

from controllers import MPC, ExactRoad
from controllers.mpc import c_library, compiled_step
from scenarios.loop import IDEAL
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, TruckParameters
from suspension.truck.payload import with_payload


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
@pytest.mark.parametrize("settings", [COMPILED, MIXED], ids=["compiled", "mixed"])
def test_compiled_backends_give_the_python_paths_forces_and_are_cached(model, cache, settings):
    road = ExactRoad(BUMP, model.wheelbase)
    builds = c_library.BUILDS["count"]
    fast = MPC(model, road, settings)
    assert fast.backend == settings.backend and c_library.BUILDS["count"] == builds + 1
    assert fast.build_info.path.parent == cache and not fast.build_info.cached
    again = MPC(model, road, settings)  # same model and settings: no compilation
    assert again.build_info.cached and c_library.BUILDS["count"] == builds + 1
    assert again.build_info.path == fast.build_info.path
    slow = MPC(model, road, settings.replace(backend="python"))
    runs = [
        run_closed_loop(model, BUMP, c, 0.6, formulation="state-space", skip=0.0, conditions=IDEAL)
        for c in (again, slow)
    ]
    a, b = (r.result.actuator_forces for r in runs)
    assert np.max(np.abs(a)) > 1e3  # the bump is in the horizon
    # the same Newton step and the same HPIPM (interpreted or its generated C): equal
    # to rounding, not just to tolerance
    assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(b))
    assert not again.events and again.iterations == slow.iterations


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_a_failed_compiled_solve_falls_back(model, cache):
    c = MPC(model, ExactRoad(BUMP, model.wheelbase), COMPILED)
    real = c.problem.road_parameters

    def broken(knowledge, t, preview):  # a road the QP cannot be solved for
        R = real(knowledge, t, preview)
        return R * np.nan if 0.1 <= t < 0.16 else R

    c.problem.road_parameters = broken
    run = run_closed_loop(
        model, BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    assert [e.action for e in c.events] == ["shifted plan"] * 3
    assert all("compiled" in e.reason for e in c.events)
    assert np.all(np.isfinite(run.result.actuator_forces))


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_an_mpc_of_a_truck_built_again_reuses_the_loaded_step(model, cache, monkeypatch):
    first = MPC(model, None, COMPILED)

    def generated_again(sqp):
        raise AssertionError("the step was generated again")

    monkeypatch.setattr(compiled_step, "step_function", generated_again)
    again = MPC(TruckModel(model.parameters), ExactRoad(BUMP, model.wheelbase), COMPILED)
    assert again.backend == "compiled" and again.build_info.cached
    assert again.build_info.codegen_s == 0.0 and again.build_info.path == first.build_info.path
    assert again.sqp.function is first.sqp.function and again.sqp._v is not first.sqp._v
    # whatever the problem is made from differs: generated, not reused
    for other in (
        lambda: MPC(TruckModel(with_payload(TruckParameters(), 7000.0)), None, COMPILED),
        lambda: MPC(TruckModel(end_stops=None, tyre_contact="lift-off"), None, COMPILED),
        lambda: MPC(model, None, COMPILED.replace(horizon=20)),
        lambda: MPC(model, None, COMPILED.replace(travel_limit=0.08)),
        lambda: MPC(model, None, COMPILED, sample_time=0.025),
    ):
        with pytest.raises(AssertionError, match="generated again"):
            other()
