"""The .mat export (suspension/analysis/mat_export.py): a round trip, Octave, and paths
checked before anything is written.
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess

import numpy as np
import pytest
from refusals import assert_refuses, make_paths

import suspension
from suspension import TruckModel
from suspension.analysis.linearization import linearize
from suspension.analysis.mat_export import export_mat, load_mat
from suspension.lazy_modules import control


@pytest.fixture(scope="module")
def sys(model):
    return linearize(model)


@functools.cache
def _model() -> suspension.TruckModel:
    return suspension.TruckModel()


@functools.cache
def _linear_sys():
    return suspension.linearize(_model())


def test_mat_export_round_trip(model, sys, tmp_path):
    path = export_mat(tmp_path / "truck_linear.mat", sys, model)
    data = load_mat(path)
    # the inputs in the FMU's order and names: the road, then the actuators
    order = [*range(2, 6), 0, 1]
    assert np.array_equal(data["A"], np.asarray(sys.A))
    assert np.array_equal(data["C"], np.asarray(sys.C))
    assert np.array_equal(data["B"], np.asarray(sys.B)[:, order])
    assert np.array_equal(data["D"], np.asarray(sys.D)[:, order])
    assert data["state_names"] == sys.state_labels
    assert data["input_names"] == [*sys.input_labels[2:], "actuator13", "actuator23"]
    assert data["output_names"] == sys.output_labels
    assert data["Ts"] == 0.0 and "continuous" in data["note"]
    assert np.all(np.asarray(data["x0"]) == 0) and np.all(np.asarray(data["u0"]) == 0)
    assert data["actuators"] == ["F13", "F23"]
    assert data["equilibrium"]["lambda"] == model.equilibrium.lam
    assert data["equilibrium"]["Feq"]["F37"] == model.equilibrium.Feq["37"]
    assert data["parameters"]["m7"] == model.parameters.m7
    assert data["parameter_units"]["m7"] == "kg" and data["output_units"][0] == "m/s2"
    with pytest.raises(ValueError, match=r"\.mat"):
        export_mat(tmp_path / "truck.txt", sys, model)


@pytest.mark.skipif(shutil.which("octave") is None, reason="Octave is not installed")
def test_octave_loads_the_export(model, sys, tmp_path):
    path = export_mat(tmp_path / "truck_linear.mat", sys, model)
    script = (
        f"load('{path}'); printf('%d %d %s %s %.4f\\n', size(A, 1), size(B, 2), "
        "state_names{1}, output_names{1}, equilibrium.lambda);"
    )
    out = subprocess.run(
        ["octave", "--no-gui", "--quiet", "--eval", script],
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout.split()
    assert out[:4] == ["20", "6", "p1", "seat_acc"]
    assert float(out[4]) == pytest.approx(model.equilibrium.lam)


@pytest.mark.parametrize(
    "name, fragment",
    [
        ("nowhere/model.mat", "nowhere"),
        ("model.txt", ".mat"),
        ("folder.mat", "folder.mat"),
        ("a_file/model.mat", "a_file"),
    ],
    ids=["missing-folder", "wrong-suffix", "is-a-folder", "parent-is-a-file"],
)
def test_export_mat_checks_the_path_before_writing(name, fragment, tmp_path):
    make_paths(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    export = lambda: suspension.export_mat(tmp_path / name, _linear_sys(), _model())
    assert_refuses(export, ValueError, (fragment, str(tmp_path / name)))
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_a_discrete_system_is_written_with_its_sample_time(model, sys, tmp_path):
    """A c2d'd system was written with Ts = 0 and the note "continuous time"."""
    discrete = control.c2d(sys, 0.01)
    data = load_mat(export_mat(tmp_path / "d.mat", discrete, model))
    assert float(np.squeeze(data["Ts"])) == 0.01 and "discrete time" in str(data["note"])
    assert np.allclose(data["A"], discrete.A)
    data = load_mat(export_mat(tmp_path / "c.mat", sys, model))
    assert float(np.squeeze(data["Ts"])) == 0.0 and "continuous time" in str(data["note"])


@pytest.mark.parametrize(
    "make, error, fragment",
    [
        (lambda m, s: None, TypeError, "control.StateSpace"),
        (lambda m, s: control.tf([1.0], [1.0, 1.0]), TypeError, "TransferFunction"),
        (lambda m, s: control.minreal(s, verbose=False), ValueError, "states of its own"),
        (
            lambda m, s: linearize(TruckModel(actuators=(13, 23, 56)), outputs=("seat_acc",)),
            ValueError,
            "inputs ['a56'] are not the truck's",
        ),
    ],
    ids=["none", "transfer-function", "minreal", "another-truck"],
)
def test_a_system_that_is_not_this_trucks_linearisation_is_refused(
    model, sys, tmp_path, make, error, fragment
):
    """These gave internal errors (KeyError 'x[0]', AttributeError) or, for another
    truck's system, a file whose inputs and actuators contradicted each other."""
    with pytest.raises(error, match=re.escape(fragment)):
        export_mat(tmp_path / "x.mat", make(model, sys), model)
    assert not (tmp_path / "x.mat").exists()
