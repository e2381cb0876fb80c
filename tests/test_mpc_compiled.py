"""The MPC's deadline, its mixed and compiled SQP steps (built once into a tmp cache)."""

import shutil
import time

import numpy as np
import pytest

from controllers import MPC, ExactRoad, MPCSettings, make_controller
from controllers.mpc import c_library, compiled_step
from controllers.mpc.c_library import with_hpipm_defaults
from scenarios.loop import IDEAL, REALISTIC
from scenarios.loop.runner import run_closed_loop
from suspension.codegen.compiler import CompilationFailed
from suspension.roads import CosineBump

BUMP = CosineBump(height=0.08, length=3.0, start=0.3, speed=20.0)
HAS_CC = any(shutil.which(c) for c in ("cc", "gcc", "clang"))
# the whole step in C, HPIPM included (what make_controller uses)
COMPILED = MPCSettings(backend="compiled", time_budget=None)
# compiled QP assembly, the interpreted HPIPM of the default path
MIXED = MPCSettings(backend="mixed", time_budget=None)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("mpc-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(c_library.CACHE_ENV, str(path))
        yield path


def test_default_deadline_is_the_sample_time_less_the_margin(model):
    # enforced by default; None counts misses against the same deadline without enforcing
    c = MPC(model, ExactRoad(BUMP, model.wheelbase))
    assert c.deadline == pytest.approx(0.8 * c.sample_time) == c.nominal_deadline
    off = MPC(model, None, MPCSettings(time_budget=None))
    assert off.deadline is None and off.nominal_deadline == pytest.approx(0.8 * off.sample_time)


def test_realistic_mpc_enforces_the_deadline_and_ideal_only_counts(model):
    # ideal mode assumes an ideal computer: its scores must not depend on the load
    realistic = make_controller("mpc", model, BUMP, conditions=REALISTIC)
    ideal = make_controller("mpc", model, BUMP, conditions=IDEAL)
    assert realistic.deadline == pytest.approx(0.8 * realistic.sample_time)
    assert ideal.deadline is None and ideal.nominal_deadline == realistic.deadline


def test_misses_are_counted_without_enforcing(model):
    c = MPC(model, ExactRoad(BUMP, model.wheelbase), MPCSettings(time_budget=None))
    real, calls = c.sqp.solve, [0]

    def slow(it, R):
        calls[0] += 1
        if 5 < calls[0] <= 7:
            time.sleep(c.nominal_deadline * 1.5)
        return real(it, R)

    c.sqp.solve = slow
    run_closed_loop(model, BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL)
    assert c.timing()["deadline_misses"] >= 2 and not c.events


def test_an_injected_slow_solve_trips_the_deadline_and_the_fallback(model):
    c = MPC(model, ExactRoad(BUMP, model.wheelbase))  # the default: 16 ms enforced
    real, calls = c.sqp.solve, [0]

    def slow(it, R):
        calls[0] += 1
        if 5 < calls[0] <= 8:
            time.sleep(0.03)
        return real(it, R)

    c.sqp.solve = slow
    run_closed_loop(model, BUMP, c, 0.4, formulation="state-space", skip=0.0, conditions=IDEAL)
    timing = c.timing()
    assert timing["deadline_misses"] == 3 == timing["fallbacks"]
    assert [e.action for e in c.events] == ["shifted plan"] * 3
    assert all(e.reason.startswith("deadline: update took") for e in c.events)
    assert timing["max"] > 0.03 and timing["p99"] <= timing["max"]
    assert set(timing) >= {"median", "p95", "p99", "max", "solves", "fallbacks"}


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


def test_hpipm_defaults_are_set_before_casadis_options():
    block = "  p.hpipm_options.mu0 = 100.;\n  p.hpipm_options.mode = 3;\n"
    source = f"void f() {{\n{block}}}\nd_ocp_qp_ipm_solve(&qp, &sol, &arg, &ws);\n"
    fixed = with_hpipm_defaults(source)
    call = "d_ocp_qp_ipm_arg_set_default((enum hpipm_mode) 3, &p.hpipm_options);\n"
    # the defaults of the block's own mode, then CasADi's assignments unchanged
    assert fixed.index(call) < fixed.index(block) and fixed.count("set_default") == 1
    assert (
        "".join(
            line
            for line in fixed.splitlines(True)
            if "set_default" not in line and "defaults first" not in line
        )
        == source
    )
    assert with_hpipm_defaults("no solver here") == "no solver here"
    with pytest.raises(CompilationFailed, match="HPIPM"):
        with_hpipm_defaults("d_ocp_qp_ipm_solve(&qp); /* options elsewhere */")


def test_no_compiler_falls_back_with_one_line(model, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.setenv(c_library.CACHE_ENV, str(tmp_path / "cache"))
    with pytest.warns(UserWarning) as record:
        c = MPC(model, ExactRoad(BUMP, model.wheelbase), COMPILED)
    assert c.backend == "python" and c.build_info is None
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and "no C compiler found" in message
    assert message.endswith("using the Python path")
    with pytest.warns(UserWarning, match="no C compiler found"):
        assert MPC(model, None, MIXED).backend == "python"


def test_a_budget_beyond_the_sample_time_is_refused(model):
    with pytest.raises(ValueError, match=r"time_budget must be at most the sample time"):
        MPC(model, None, MPCSettings(time_budget=0.05))  # 20 ms samples


def test_bad_backend_settings_name_the_parameter():
    with pytest.raises(ValueError, match="backend"):
        MPCSettings(backend="fortran")
    with pytest.raises(ValueError, match="time_budget"):
        MPCSettings(time_budget="soon")


def test_an_unwritable_cache_falls_back_with_one_line_naming_it(model, tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(c_library.CACHE_ENV, str(blocker / "mpc"))
    with pytest.warns(UserWarning) as record:
        c = MPC(model, None, COMPILED.replace(horizon=3))
    assert c.backend == "python"
    (message,) = [str(w.message) for w in record]
    assert "\n" not in message and c_library.CACHE_ENV in message and str(blocker) in message


@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_a_damaged_cached_library_is_built_again(model, cache):
    settings = COMPILED.replace(horizon=3, degree=1)  # small: a quick build
    sqp = MPC(model, None, settings.replace(backend="python")).sqp
    # built, not loaded (a loaded library must not be truncated under the process)
    flags = c_library.link_flags(settings.qp_solver, compiled_step.COMPILED_FLAG)
    info = c_library.build_library([compiled_step.step_function(sqp)], "mpc_step", flags)
    info.path.write_bytes(b"")  # truncated, as an interrupted copy leaves it
    builds = c_library.BUILDS["count"]
    again = MPC(model, None, settings)
    assert again.backend == "compiled" and c_library.BUILDS["count"] == builds + 1
    assert again.build_info.path == info.path and info.path.stat().st_size > 0
