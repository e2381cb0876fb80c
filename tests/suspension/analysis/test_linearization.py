"""Linearisation at rest (suspension/analysis/linearization.py): the minimal state-space
form, its derivatives against finite differences, outputs and inputs by name.
"""

from __future__ import annotations

import functools

import control
import numpy as np
import pytest
from oracle import NumpyStateSpace
from refusals import assert_refuses

import suspension
from suspension import TruckModel, simulate
from suspension.analysis.linearization import linearize
from suspension.roads import CosineBump
from suspension.truck.signals import signal_function


@pytest.fixture(scope="module")
def sys(model):
    return linearize(model)


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


def test_linear_model_is_the_minimal_state_space_form(sys, model):
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (20, 6, 8)
    assert sys.input_labels == ["a13", "a23", "u_rear", "u_front", "u_rear_dot", "u_front_dot"]
    assert sys.state_labels[:3] == ["p1", "p2", "p3"] and "p10" not in sys.state_labels
    poles = sys.poles()
    # no spurious constraint modes: every pole strictly stable, none at the origin
    assert np.all(poles.real < -0.1)


def test_jacobians_match_finite_differences_of_the_numpy_transcription(sys, model):
    road = np.zeros(4)
    ref = NumpyStateSpace(model.equilibrium.Feq, lambda t: road)
    A_fd = np.empty((20, 20))
    for j in range(20):
        h = 1e-7
        e = np.zeros(20)
        e[j] = h
        A_fd[:, j] = (ref(0.0, e) - ref(0.0, -e)) / (2 * h)
    assert np.allclose(np.asarray(sys.A), A_fd, rtol=1e-5, atol=1e-6 * np.abs(A_fd).max())
    B_fd = np.empty((20, 4))
    for j in range(4):
        h = 1e-7
        up, um = np.zeros(4), np.zeros(4)
        up[j], um[j] = h, -h
        fp = NumpyStateSpace(model.equilibrium.Feq, lambda t, u=up: u)(0.0, np.zeros(20))
        fm = NumpyStateSpace(model.equilibrium.Feq, lambda t, u=um: u)(0.0, np.zeros(20))
        B_fd[:, j] = (fp - fm) / (2 * h)
    B_road = np.asarray(sys.B)[:, 2:]
    assert np.allclose(B_road, B_fd, rtol=1e-5, atol=1e-6 * np.abs(B_fd).max())


def test_output_matrices_match_finite_differences(sys, model):
    fn = signal_function(model, sys.output_labels)
    keep = list(model.state_space_indices)

    def y(x, inputs):
        p, v = model.full_coordinates(x[:10], x[10:])
        return np.array(fn(p, v, inputs[2:], inputs[:2])).ravel()

    C_fd = np.empty((8, 20))
    for j in range(20):
        e = np.zeros(20)
        e[j] = 1e-7
        C_fd[:, j] = (y(e, np.zeros(6)) - y(-e, np.zeros(6))) / 2e-7
    D_fd = np.empty((8, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-3 if j < 2 else 1e-7
        D_fd[:, j] = (y(np.zeros(20), e) - y(np.zeros(20), -e)) / (2 * e[j])
    scale = np.abs(np.asarray(sys.C)).max(axis=1, keepdims=True) + 1e-30
    assert np.allclose(np.asarray(sys.C) / scale, C_fd / scale, atol=1e-6)
    assert np.allclose(np.asarray(sys.D), D_fd, rtol=1e-5, atol=1e-9)
    assert keep == [0, 1, 2, 3, 4, 5, 6, 7, 8, 10]


def test_linear_and_nonlinear_agree_on_a_1mm_bump(model):
    road = CosineBump(height=0.001, length=2.0, start=2.0, speed=20.0)
    res = simulate(model, road, 3.0, "ggl", rtol=1e-9, atol=1e-11, atol_lambda=1e-9, dt_out=0.002)
    lin = linearize(model, outputs=("p9", "seat_acc"))
    inputs = np.vstack([np.zeros((2, res.t.size)), model.wheel_inputs(road, res.t).T])
    y = control.forced_response(lin, res.t, inputs).outputs
    for i, nonlinear in enumerate((res.p[:, 8], res.seat_acceleration)):
        peak = np.max(np.abs(nonlinear))
        assert np.max(np.abs(y[i] - nonlinear)) < 0.01 * peak


def test_unknown_output_is_refused(model):
    with pytest.raises(ValueError, match="unknown signal"):
        linearize(model, outputs=("seat_jerk",))


@pytest.mark.parametrize("outputs", [None, [], ()])
def test_no_outputs_are_refused_by_name(model, outputs):
    with pytest.raises(ValueError, match=r"outputs must name at least one signal.*default"):
        linearize(model, outputs=outputs)


@pytest.mark.parametrize("model", ["truck", None, 3.0])
def test_what_is_not_a_truck_is_refused_by_name(model):
    # was: "cannot create weak reference to 'str' object"
    with pytest.raises(TypeError, match="model must be a TruckModel"):
        linearize(model)


def test_other_actuators_change_the_inputs():
    m = TruckModel(actuators=("56",))
    s = linearize(m, outputs=("seat_acc",))
    assert s.input_labels[0] == "a56" and s.ninputs == 5
    # a force in the seat spring pulls seat and cabin together: on the seat it is −a/m6
    assert np.asarray(s.D)[0, 0] == pytest.approx(-1 / m.parameters.m6, rel=1e-9)


def test_a_single_output_name_is_one_output_not_its_letters():
    sys = suspension.linearize(_model(), outputs="seat_acc")
    assert list(sys.output_labels) == ["seat_acc"] and sys.noutputs == 1


API_CASES = [
    # linearisation
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=("seat_acc", "seat_acc")),
        ValueError,
        ("outputs", "seat_acc"),
        id="linearize-outputs-duplicated",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=("nosuch",)),
        ValueError,
        ("outputs", "nosuch"),
        id="linearize-outputs-unknown",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs=()),
        ValueError,
        "outputs",
        id="linearize-outputs-empty",
    ),
    pytest.param(
        lambda: suspension.linearize(_model(), outputs="no_such_signal"),
        ValueError,
        ("outputs", "no_such_signal"),
        id="linearize-outputs-a-string-unknown",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    _model()  # built outside the timing
    assert_refuses(call, error, fragments)


def test_a_truck_built_again_from_the_same_values_is_linearised_once(monkeypatch):
    from suspension.analysis import linearization
    from suspension.truck.payload import with_payload

    params = with_payload(suspension.TruckParameters(), 4321.0)
    first = linearize(TruckModel(params))
    fresh = linearization._jacobians_at_rest(TruckModel(params), first.output_labels, True)
    assert np.array_equal(fresh[0], first.A) and np.array_equal(fresh[3], first.D)
    calls, original = [], linearization._jacobians_at_rest
    monkeypatch.setattr(
        linearization, "_jacobians_at_rest", lambda *a: calls.append(a) or original(*a)
    )
    again = linearize(TruckModel(params))
    assert calls == []  # the same values: the kept Jacobians
    assert np.array_equal(first.A, again.A) and np.array_equal(first.D, again.D)
    again.A[0, 0] = 1e9  # a caller's change reaches no other caller
    assert linearize(TruckModel(params)).A[0, 0] == first.A[0, 0]
    other = linearize(TruckModel(with_payload(suspension.TruckParameters(), 4322.0)))
    assert len(calls) == 1 and not np.array_equal(other.A, first.A)

    class Subclass(TruckModel):  # a subclass may add what the values do not say
        pass

    linearize(Subclass(params))
    assert len(calls) == 2
