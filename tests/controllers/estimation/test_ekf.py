"""The MPC's extended Kalman filter (controllers/estimation/ekf.py): its prediction's
Jacobian against finite differences, and the compiled filter against CasADi's
virtual machine.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from controllers.estimation import ekf as ekf_module
from controllers.estimation.ekf import ExtendedKalmanFilter
from suspension import TruckModel
from suspension.codegen.compiler import CompilerNotFound
from suspension.lru import LeastRecentlyUsed

#: The realistic MPC's sensors and their noise σ (SI units).
SENSORS = ("seat_acc", "chassis_acc", "chassis_pitch_acc", "x13", "x23", "cabin_acc", "a1", "a2")
SIGMA = (0.05, 0.05, 0.02, 0.001, 0.001, 0.05, 0.1, 0.1)
H, TAU, LATENCY = 0.02, 0.016, 0.01


def _filter() -> ExtendedKalmanFilter:
    return ExtendedKalmanFilter(TruckModel(), SENSORS, SIGMA, H, actuator_tau=TAU)


def _road(offsets: np.ndarray) -> np.ndarray:
    """A smooth road (rows: rear, front heights and their rates) at times after a sample."""
    t = np.asarray(offsets, dtype=float)
    return 0.01 * np.column_stack(
        [np.sin(7 * t), np.cos(5 * t), 0.07 * np.cos(7 * t), -0.05 * np.sin(5 * t)]
    )


def _drive(filters, samples: int = 60) -> None:
    """The same measurements and commands into every filter."""
    rng = np.random.default_rng(3)
    for _ in range(samples):
        y = 0.1 * rng.normal(size=len(SENSORS))
        a_old, a_new = 1e3 * rng.normal(size=2), 1e3 * rng.normal(size=2)
        for f in filters:
            f.correct(y, a_old, _road(np.zeros(1))[0])
            f.predict_split(a_old, a_new, LATENCY, _road)


def test_the_compiled_filter_gives_the_virtual_machines_estimates():
    compiled, interpreted = _filter(), _filter()
    info = compiled.compile(LATENCY)
    assert info is not None and info.path.exists() and compiled.build_info is info
    interpreted.prepare(LATENCY)
    _drive([compiled, interpreted])
    np.testing.assert_allclose(compiled.x, interpreted.x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(compiled.P, interpreted.P, rtol=1e-12, atol=1e-18)
    pieces = [(np.array([500.0, -300.0]), LATENCY, 0.0)]
    np.testing.assert_allclose(
        compiled.ahead_through(pieces, _road), interpreted.ahead_through(pieces, _road), rtol=1e-12
    )


@pytest.mark.parametrize("duration", [LATENCY, H, 0.035])
def test_the_prediction_jacobian_is_the_finite_difference_one(duration):
    f = _filter()
    step = f._step(duration)
    rng = np.random.default_rng(1)
    x = np.r_[1e-3 * rng.normal(size=f.n_truck), 200.0, -100.0, 0.01 * rng.normal(size=6)]
    a = np.array([800.0, -400.0])
    R = _road(f.stage_offsets(duration)).T
    F = np.array(step(x, a, R)[1])
    numeric = np.zeros_like(F)
    for j in range(x.size):
        dx = 1e-6 * max(1.0, abs(x[j]))
        hi, lo = x.copy(), x.copy()
        hi[j] += dx
        lo[j] -= dx
        numeric[:, j] = (np.array(step(hi, a, R)[0]) - np.array(step(lo, a, R)[0])).ravel() / (
            2 * dx
        )
    np.testing.assert_allclose(F, numeric, rtol=1e-5, atol=1e-7 * np.max(np.abs(F)))


def test_without_a_compiler_the_filter_says_so_once_and_runs_in_the_virtual_machine(monkeypatch):
    def no_compiler(*args, **kwargs):
        raise CompilerNotFound("no C compiler (cc, gcc, clang) on PATH")

    monkeypatch.setattr(ekf_module.library_cache, "build_library", no_compiler)
    monkeypatch.setattr(ekf_module.library_cache, "_SAID", set())
    # nor a library loaded before in this process
    monkeypatch.setattr(ekf_module.library_cache, "_KEPT", LeastRecentlyUsed(32))
    first, second, reference = _filter(), _filter(), _filter()
    with pytest.warns(RuntimeWarning, match="virtual machine, not compiled .*no C compiler"):
        assert first.compile(LATENCY) is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once a process, not once a design
        assert second.compile(LATENCY) is None
    _drive([first, reference], samples=10)
    np.testing.assert_array_equal(first.x, reference.x)


def test_a_filter_of_a_truck_built_again_reuses_the_loaded_library(monkeypatch):
    first = _filter()
    assert first.compile(LATENCY) is not None

    def generated_again(self, durations):
        raise AssertionError("the library was generated again")

    monkeypatch.setattr(ExtendedKalmanFilter, "_build_library", generated_again)
    again = _filter()  # a new TruckModel of the same values
    info = again.compile(LATENCY)
    assert info.cached and info.codegen_s == 0.0 and info.path == first.build_info.path
    reference = _filter()
    reference.prepare(LATENCY)  # the virtual machine's filter, made from the symbols
    _drive([again, reference], samples=20)
    np.testing.assert_allclose(again.x, reference.x, rtol=1e-12, atol=1e-15)
    # what the functions are made from differs: generated, not reused
    for other in (
        ExtendedKalmanFilter(TruckModel(), SENSORS, SIGMA, H, actuator_tau=0.02),
        ExtendedKalmanFilter(TruckModel(), SENSORS[:-2], SIGMA[:-2], H, actuator_tau=TAU),
        ExtendedKalmanFilter(TruckModel(tyre_contact="lift-off"), SENSORS, SIGMA, H, TAU),
    ):
        with pytest.raises(AssertionError, match="generated again"):
            other.compile(LATENCY)
    with pytest.raises(AssertionError, match="generated again"):
        _filter().compile(0.015)  # other prediction lengths
