"""Export of the linear model to MATLAB/Octave ``.mat`` files (MATLAB v5, via SciPy).

``load truck_linear.mat; sys = ss(A, B, C, D)`` works in MATLAB or Octave;
``state_names``, ``input_names`` and ``output_names`` are cell arrays of
strings, ``parameters`` and ``units`` are structs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from suspension.lazy_modules import control, lazy_module
from suspension.output_files import check_output_file, whole_file
from suspension.truck.model import ELEMENTS, TruckModel
from suspension.truck.signals import describe_signals, signals_at_rest

#: The FMU's names of the linear model's force inputs.
FMU_INPUT_NAMES = {f"a{e}": f"actuator{e}" for e in ELEMENTS}
#: SciPy's MATLAB file reader and writer, loaded when a file is written or read.
sio = lazy_module("scipy.io")


def cell_array(strings) -> np.ndarray:
    """A MATLAB cell array (column) of strings."""
    cell = np.empty((len(strings), 1), dtype=object)
    for i, s in enumerate(strings):
        cell[i, 0] = str(s)
    return cell


def fmu_input_order(labels) -> tuple[list[int], list[str]]:
    """The FMU's order and names of a linear model's inputs: the road inputs, then the
    actuator forces (``actuator13``): the columns of B and D taken, and their names."""
    labels = list(labels)
    order = [i for i, n in enumerate(labels) if n not in FMU_INPUT_NAMES]
    order += [i for i, n in enumerate(labels) if n in FMU_INPUT_NAMES]
    return order, [FMU_INPUT_NAMES.get(labels[i], labels[i]) for i in order]


def fmi_unit(unit: str) -> str:
    """A unit as the FMU spells it (``m/s^2`` -> ``m/s2``)."""
    from suspension.codegen.model_description import UNITS

    return UNITS[unit][0] if unit in UNITS else unit


def _signal_units(model: TruckModel, names) -> list[str]:
    known = {s.name: s.unit for s in describe_signals(model)}
    return [known[n] for n in names]


def _sample_time(sys) -> float:
    """0 for a continuous system, its sample time (s) for a discrete one."""
    return 0.0 if control.isctime(sys, strict=True) else float(sys.dt)


def _check_system(sys, model: TruckModel) -> None:
    """A clear error unless ``sys`` is a state space of ``model``'s truck: its states the
    truck's, its inputs among the truck's actuators and road inputs, a known sample time.
    A reduced or transformed system (``minreal``, a similarity transform) has states of
    its own, and a system of another truck other inputs: the file would contradict itself.
    """
    from suspension.analysis.linearization import input_names, state_names

    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"sys must be a control.StateSpace (linearize's), got {type(sys).__name__}")
    if sys.dt is True:
        raise ValueError("sys is discrete with an unspecified sample time (dt=True): give it one")
    states, inputs = state_names(model), input_names(model)
    if list(sys.state_labels) != states:
        raise ValueError(
            f"sys's states {list(sys.state_labels)[:4]}... are not the truck's {states[:4]}...: "
            "a reduced or transformed system (minreal, a sub-system) has states of its own; "
            "export linearize()'s, or the matrices with scipy.io.savemat"
        )
    foreign = [n for n in sys.input_labels if n not in inputs]
    if foreign:
        raise ValueError(
            f"sys's inputs {foreign} are not the truck's (its actuators "
            f"{list(model.actuators)} and road inputs {inputs[len(model.actuators) :]}): "
            "linearize the truck the file describes"
        )


def export_mat(path: str | Path, sys: control.StateSpace, model: TruckModel) -> Path:
    """Write the linear model ``sys`` of ``model`` to ``path`` (.mat, MATLAB v5).

    Contents: A, B, C, D (inputs in the FMU's order and names: the road inputs,
    then ``actuator13``, ``actuator23``), Ts = 0 (continuous) and a note; x0, u0,
    y0 (the operating point: the truck at rest); state_names, input_names,
    output_names (cells); state_units, input_units, output_units (cells, spelled
    as the FMU spells them, ``m/s2``); equilibrium (struct with
    lambda, Feq and rest_forces by element); actuators (cell); parameters and
    parameter_units (structs); f11_arm; description.
    """
    path = check_output_file(path, "the .mat file", suffix=".mat")
    _check_system(sys, model)
    if (
        len(set(sys.output_labels)) != sys.noutputs
        or len(sys.output_labels) != np.asarray(sys.C).shape[0]
    ):
        raise ValueError(
            f"the system's output names {list(sys.output_labels)} must be one "
            f"distinct name per row of C ({np.asarray(sys.C).shape[0]} rows)"
        )
    eq = model.equilibrium
    params = model.parameters.as_dict()
    units = {name: unit for name, (unit, _) in model.parameters.describe().items()}
    road_units = {"u_rear": "m", "u_front": "m", "u_rear_dot": "m/s", "u_front_dot": "m/s"}
    labels = list(sys.input_labels)
    order, inputs = fmu_input_order(labels)
    input_units = [road_units.get(labels[i], "N") for i in order]
    state_units = _signal_units(model, sys.state_labels)
    data = {
        "A": np.asarray(sys.A, dtype=float),
        "B": np.asarray(sys.B, dtype=float)[:, order],
        "C": np.asarray(sys.C, dtype=float),
        "D": np.asarray(sys.D, dtype=float)[:, order],
        "Ts": _sample_time(sys),
        "note": (
            (
                "continuous time (Ts = 0): x, u and y are deviations from the operating "
                "point x0, u0, y0 (the truck at rest); c2d(ss(A, B, C, D), h) samples it."
                if not _sample_time(sys)
                else "discrete time, sampled every Ts s: ss(A, B, C, D, Ts); x, u and y are "
                "deviations from the operating point x0, u0, y0 (the truck at rest)."
            )
            + " Inputs in the FMU's order and names."
        ),
        "x0": np.zeros((np.asarray(sys.A).shape[0], 1)),
        "u0": np.zeros((len(order), 1)),
        "y0": signals_at_rest(model, sys.output_labels).reshape(-1, 1),
        "state_names": cell_array(sys.state_labels),
        "input_names": cell_array(inputs),
        "output_names": cell_array(sys.output_labels),
        "state_units": cell_array([fmi_unit(u) for u in state_units]),
        "input_units": cell_array(input_units),
        "output_units": cell_array([fmi_unit(u) for u in _signal_units(model, sys.output_labels)]),
        "equilibrium": {
            "lambda": eq.lam,
            "Feq": {f"F{e}": eq.Feq[e] for e in ELEMENTS},
            "rest_forces": {f"F{e}": eq.rest_forces[e] for e in ELEMENTS},
        },
        "actuators": cell_array([f"F{e}" for e in model.actuators]),
        "parameters": params,
        "parameter_units": units,
        "f11_arm": model.f11_arm,
        "description": (
            "Linearisation at static equilibrium of the truck of Simeon, Grupp, "
            "Fuehrer and Rentrop (1994), state-space form (p10 and lambda "
            "eliminated); SI units; x = deviations from rest."
        ),
    }
    with whole_file(path) as partial, open(partial, "wb") as fh:
        sio.savemat(fh, data, format="5", oned_as="column", long_field_names=True)
    return path


def load_mat(path: str | Path) -> dict:
    """Read a file written by :func:`export_mat` back into Python types."""
    raw = sio.loadmat(path, simplify_cells=True)
    out = {k: v for k, v in raw.items() if not k.startswith("__")}
    for key in (
        "state_names",
        "input_names",
        "output_names",
        "state_units",
        "input_units",
        "output_units",
        "actuators",
    ):
        out[key] = [str(s) for s in np.atleast_1d(out[key])]
    for key in ("B", "C", "D"):
        out[key] = np.atleast_2d(out[key])
    return out
