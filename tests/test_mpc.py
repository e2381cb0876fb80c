import numpy as np
import pytest

from controllers import MPC, MPCSettings
from controllers.mpc import _Buffered
from scenarios.closed_loop import run_closed_loop
from scenarios.roads import CosineBump, PaperRoad

BUMP = CosineBump(height=0.08, length=3.0, start=5.0, speed=20.0)


@pytest.fixture(scope="module")
def bump_runs(model):
    runs = {}
    for preview in (True, False):
        c = MPC(model, BUMP, preview=preview)
        runs[preview] = (c, run_closed_loop(model, BUMP, c, 2.5, formulation="state-space"))
    return runs


def test_constraints_hold_in_closed_loop(bump_runs):
    c, run = bump_runs[True]
    st = c.settings
    a = run.result.actuator_forces
    assert np.max(np.abs(a)) <= st.force_limit + 1e-6
    # the bump makes the force limit bind
    assert np.max(np.abs(a)) > 0.99 * st.force_limit
    # force changes between samples within the rate limit (forces are held per sample)
    held = a[::int(round(c.sample_time / (run.result.t[1] - run.result.t[0])))]
    assert np.max(np.abs(np.diff(held, axis=0))) <= st.rate_limit * c.sample_time * (1 + 1e-6)
    assert run.scorecard.travel_peak_rear <= st.travel_limit
    assert run.scorecard.travel_peak_front <= st.travel_limit
    assert not run.events  # every solve succeeded


def test_preview_improves_comfort_on_a_bump(bump_runs):
    with_preview = bump_runs[True][1].scorecard.a_w
    without = bump_runs[False][1].scorecard.a_w
    assert with_preview < 0.8 * without


def test_solve_times_are_reported(bump_runs):
    c, run = bump_runs[True]
    timing = c.timing()
    assert timing["solves"] == len(c.solve_times) > 100
    assert 0 < timing["median"] <= timing["p95"] <= timing["max"]
    assert run.solve_times["median"] == timing["median"]


def test_fallback_engages_on_an_injected_failure_and_the_run_completes(model):
    c = MPC(model, BUMP)
    real = c._solve_qp

    def failing(R, calls=[0]):
        calls[0] += 1
        if 10 < calls[0] <= 45:  # samples 10..44 fail: 0.7 s, longer than the 0.5 s plan
            raise RuntimeError("injected failure")
        return real(R)

    c._solve_qp = failing
    run = run_closed_loop(model, BUMP, c, 1.5, formulation="state-space")
    actions = [e["action"] for e in run.events]
    assert run.result.t[-1] == pytest.approx(1.5)
    assert actions[0] == "shifted plan" and "LQR fallback" in actions
    assert all(e["reason"] == "injected failure" for e in run.events)
    assert len(run.events) == 35  # 0.7 s at 50 Hz, and only those
    assert np.all(np.isfinite(run.result.actuator_forces))


def test_rti_and_converged_modes_agree_on_a_smooth_road(model):
    road = PaperRoad()
    runs = {mode: run_closed_loop(model, road, MPC(model, road, MPCSettings(mode=mode)), 3.0,
                                  formulation="state-space") for mode in ("rti", "converged")}
    a_rti, a_conv = (runs[k].result.actuator_forces for k in ("rti", "converged"))
    scale = np.sqrt(np.mean(a_conv ** 2))
    assert scale > 100.0  # the controller works
    assert np.sqrt(np.mean((a_rti - a_conv) ** 2)) < 0.05 * scale
    assert runs["rti"].scorecard.a_w == pytest.approx(runs["converged"].scorecard.a_w, rel=0.03)


def test_buffered_evaluation_follows_its_inputs(model):
    c = MPC(model, BUMP)
    dm = c._dims
    rng = np.random.default_rng(0)
    for _ in range(2):
        args = (rng.normal(size=(dm["nxt"], dm["N"])) * 1e-3,
                rng.normal(size=(dm["nu"], dm["N"])) * 1e-2,
                rng.normal(size=(dm["d"] * dm["nx"], dm["N"])) * 1e-3,
                rng.normal(size=(4, dm["N"] * (dm["d"] + 1))) * 1e-3)
        direct = [np.array(o) for o in c._stage_map.fn(*args)]
        buffered = c._stage_map(*args)
        for d, b in zip(direct, buffered):
            assert np.allclose(d, b)
    assert isinstance(c._stage_map, _Buffered)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"horizon": 1}, "horizon"), ({"degree": 7}, "degree"), ({"effort": -1.0}, "effort"),
    ({"force_limit": 0.0}, "force_limit"), ({"mode": "fast"}, "mode"),
    ({"qp_solver": "cplex"}, "qp_solver"),
])
def test_bad_settings_are_refused(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        MPCSettings(**kwargs)
