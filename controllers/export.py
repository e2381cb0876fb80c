"""A designed linear controller out of the toolkit: MATLAB/Octave ``.mat`` and C.

Every linear design that has a state-space form (:meth:`Controller.linear_form`:
LQR/LQG with its Kalman filter, the W_k filter and the prediction across the
latency; H∞; skyhook; the payload variants) leaves as the discrete system it
runs in the loop, sample by sample:

    a[k] = C x[k] + D y[k],   x[k+1] = A x[k] + B y[k] + E a_applied[k] + F a_applied[k−1],

with y the measured signals in the order of ``input_names`` (SI units, as the
sensors give them), a the actuator force commands (N) and ``a_applied`` the
forces the actuators really gave (the commands, or less where they
saturate).  While nothing saturates the law is the plain
``ss(Ac, Bc, Cc, Dc, Ts)`` the ``.mat`` holds as ``A``, ``B``, ``C``, ``D``.
The command is meant to act ``latency`` seconds after the sample.
"""

from __future__ import annotations

import datetime
import re
from pathlib import Path

import numpy as np

from controllers.interface import Controller
from suspension import defaults
from suspension.analysis.mat_export import cell_array
from suspension.lazy_modules import lazy_module
from suspension.output_files import check_output_file, check_output_folder, whole_file
from suspension.simulation.engine import LinearFeedback
from suspension.truck.signals import describe_signals, signals_at_rest

sio = lazy_module("scipy.io")


def linear_law(controller: Controller) -> LinearFeedback:
    """The controller's discrete state-space form, or a ValueError saying why there is none."""
    if not isinstance(controller, Controller):
        raise TypeError(f"controller must be a Controller, got {type(controller).__name__}")
    law = controller.linear_form()
    if law is None:
        raise ValueError(
            f"controller {controller.name!r} has no state-space form to export: it is no "
            "linear law of its measurements alone (the MPC, and the LQ preview, which reads "
            "the preview sensor's readings, are not)"
        )
    return law


def closed_form(law: LinearFeedback) -> tuple[np.ndarray, ...]:
    """``(A, B, C, D)`` of the law with the applied forces equal to the commands (no
    saturation): inputs the measurements, outputs the commands, the previous command a
    state where the law reads it (F ≠ 0)."""
    A, B, C, D, E, F = law.A, law.B, law.C, law.D, law.E, law.F
    if not np.any(F):
        return A + E @ C, B + E @ D, C, D
    n_a = C.shape[0]
    Ac = np.block([[A + E @ C, F], [C, np.zeros((n_a, n_a))]])
    Bc = np.vstack([B + E @ D, D])
    return Ac, Bc, np.hstack([C, np.zeros((n_a, n_a))]), D


def _conditions_record(controller: Controller) -> dict:
    """What the design was made for, as a flat struct."""
    told = controller.design_conditions or controller.conditions
    out = {"design": controller.name, "sample_time": controller.sample_time}
    if told is None:
        return out
    actuation = told.actuation
    out.update(
        mode=told.mode,
        latency=0.0 if actuation.ideal else actuation.latency,
        actuator_bandwidth_hz=0.0 if actuation.ideal else actuation.actuator.bandwidth_hz,
        sensors="exact state" if told.sensors is None else ", ".join(controller.measurements),
    )
    return out


def output_names(controller: Controller) -> list[str]:
    """The command outputs, named as the FMU's and the plant ``.mat``'s force inputs
    (``actuator13``, ``actuator23``)."""
    return [f"actuator{e}" for e in controller.model.actuators]


def export_controller_mat(controller: Controller, path: str | Path) -> Path:
    """Write ``controller`` to ``path`` (.mat, MATLAB v5): see the module docstring.

    Contents: ``A``, ``B``, ``C``, ``D`` (no saturation) and ``Ts``;
    ``input_names``/``input_units`` (the measurements), ``output_names``/
    ``output_units``; ``x0`` (the initial state), ``y0`` and ``u0`` (the
    measurements and forces at rest); ``law`` (``A``…``F`` of the form with the
    applied forces); ``latency``; ``conditions`` (what it was designed for);
    ``toolkit_version``, ``created`` and ``description``.  In MATLAB/Octave:
    ``load FILE; K = ss(A, B, C, D, Ts)``.
    """
    from suspension import __version__

    law = linear_law(controller)
    path = check_output_file(path, "the .mat file", suffix=".mat")
    Ac, Bc, Cc, Dc = closed_form(law)
    units = {s.name: s.unit for s in describe_signals(controller.model)}
    record = _conditions_record(controller)
    data = {
        "A": Ac,
        "B": Bc,
        "C": Cc,
        "D": Dc,
        "Ts": float(controller.sample_time),
        "input_names": cell_array(law.measurements),
        "input_units": cell_array([units[m] for m in law.measurements]),
        "output_names": cell_array(output_names(controller)),
        "output_units": cell_array(["N"] * controller.model.n_a),
        "x0": np.zeros((Ac.shape[0], 1)),
        "y0": signals_at_rest(controller.model, controller.measurements).reshape(-1, 1),
        "u0": np.zeros((controller.model.n_a, 1)),
        "law": {k: getattr(law, k) for k in "ABCDEF"},
        "latency": float(record.get("latency", 0.0)),
        "conditions": record,
        "toolkit_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "description": (
            f"Controller {controller.name!r} of the truck-suspension toolkit, discrete "
            f"(Ts = {controller.sample_time:g} s): a = C x + D y, x+ = A x + B y while no "
            "force saturates; law.A..F: x+ = A x + B y + E a_applied + F a_applied_prev."
        ),
    }
    with whole_file(path) as partial:
        sio.savemat(partial, data, oned_as="column", format="5")
    return path


def _c_array(name: str, M: np.ndarray) -> str:
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.size == 0:
        return f"static const double {name}[1][1] = {{{{0.0}}}};  /* empty */"
    rows = ",\n    ".join("{" + ", ".join(f"{v:.17g}" for v in row) + "}" for row in M)
    return f"static const double {name}[{M.shape[0]}][{M.shape[1]}] = {{\n    {rows}\n}};"


def export_controller_c(controller: Controller, folder: str | Path, prefix: str = "") -> Path:
    """Write ``controller`` as C: ``<prefix>.h`` (sizes, signal order and units, sample
    time, the two step functions) and ``<prefix>.c``; returns the header's path.

    ``prefix`` defaults to the controller's name (a C identifier).  Per sample:
    ``<prefix>_output(x, y, a)`` gives the commands; after saturation,
    ``<prefix>_update(x, y, a_applied, a_applied_prev)`` advances the state.
    """
    law = linear_law(controller)
    prefix = prefix or re.sub(r"\W", "_", controller.name).strip("_").lower() or "controller"
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise ValueError(f"prefix must be a C identifier, got {prefix!r}")
    folder = check_output_folder(folder, "the C folder")
    folder.mkdir(parents=True, exist_ok=True)
    units = {s.name: s.unit for s in describe_signals(controller.model)}
    nx, ny, na = law.A.shape[0], len(law.measurements), controller.model.n_a
    big = prefix.upper()
    record = _conditions_record(controller)
    told = controller.design_conditions or controller.conditions
    actuation = None if told is None or told.actuation.ideal else told.actuation
    limit = defaults.FORCE_LIMIT
    rate = None if actuation is None else actuation.actuator.rate_limit
    rate = float("inf") if rate is None else rate
    inputs = "\n".join(f" *   y[{i}]  {m} [{units[m]}]" for i, m in enumerate(law.measurements))
    outputs = "\n".join(f" *   a[{i}]  {n} [N]" for i, n in enumerate(output_names(controller)))
    header = f"""/* {prefix}.h: controller {controller.name!r} of the truck-suspension toolkit.
 *
 * A discrete linear law, sample time {controller.sample_time:g} s
 * (designed for: {", ".join(f"{k} = {v}" for k, v in record.items())}).
 * The command is meant to act {record.get("latency", 0.0):g} s after the sample.
 *
 * Measurements in (SI units, as the sensors give them):
{inputs}
 * Commands out:
{outputs}
 *
 * Each sample k:  {prefix}_output(x, y, a);  saturate a into a_applied;
 *                 {prefix}_update(x, y, a_applied, a_applied_prev);
 * x starts at zero ({prefix}_reset), a_applied_prev at zero (the truck at rest).
 * A positive force pulls the chassis down towards the axle (tensile positive, as in the
 * FMU).  The toolkit's loop clips each force to +-{limit:g} N and its rate to
 * {rate:g} N/s; "act {record.get("latency", 0.0):g} s after the sample" is the delay the
 * law was designed for (the loop's, not one to add): the command computed from the
 * sample at t reaches the actuator at t + {record.get("latency", 0.0):g} s.
 */
#ifndef {big}_H
#define {big}_H

#define {big}_NX {nx}
#define {big}_NY {ny}
#define {big}_NA {na}
/* array sizes: at least 1 (a law without state still passes a state array) */
#define {big}_NX_ALLOC ({big}_NX > 0 ? {big}_NX : 1)
#define {big}_NY_ALLOC ({big}_NY > 0 ? {big}_NY : 1)
#define {big}_TS {controller.sample_time!r}

void {prefix}_reset(double x[{big}_NX_ALLOC]);
void {prefix}_output(const double x[{big}_NX_ALLOC], const double y[{big}_NY_ALLOC],
                     double a[{big}_NA]);
void {prefix}_update(double x[{big}_NX_ALLOC], const double y[{big}_NY_ALLOC],
                     const double a_applied[{big}_NA], const double a_applied_prev[{big}_NA]);

#endif
"""
    source = f"""/* {prefix}.c: generated by the truck-suspension toolkit; see {prefix}.h. */
#include <string.h>
#include "{prefix}.h"

{_c_array("A", law.A)}
{_c_array("B", law.B)}
{_c_array("C", law.C)}
{_c_array("D", law.D)}
{_c_array("E", law.E)}
{_c_array("F", law.F)}

void {prefix}_reset(double x[{big}_NX_ALLOC]) {{
    memset(x, 0, sizeof(double) * {big}_NX_ALLOC);
}}

void {prefix}_output(const double x[{big}_NX_ALLOC], const double y[{big}_NY_ALLOC],
                     double a[{big}_NA]) {{
    for (int i = 0; i < {big}_NA; ++i) {{
        double s = 0.0;
        for (int j = 0; j < {big}_NX; ++j) s += C[i][j] * x[j];
        for (int j = 0; j < {big}_NY; ++j) s += D[i][j] * y[j];
        a[i] = s;
    }}
}}

void {prefix}_update(double x[{big}_NX_ALLOC], const double y[{big}_NY_ALLOC],
                     const double a_applied[{big}_NA], const double a_applied_prev[{big}_NA]) {{
    double next[{big}_NX_ALLOC];
    for (int i = 0; i < {big}_NX; ++i) {{
        double s = 0.0;
        for (int j = 0; j < {big}_NX; ++j) s += A[i][j] * x[j];
        for (int j = 0; j < {big}_NY; ++j) s += B[i][j] * y[j];
        for (int j = 0; j < {big}_NA; ++j)
            s += E[i][j] * a_applied[j] + F[i][j] * a_applied_prev[j];
        next[i] = s;
    }}
    memcpy(x, next, sizeof(double) * {big}_NX);
}}
"""
    h_path, c_path = folder / f"{prefix}.h", folder / f"{prefix}.c"
    for path, text in ((h_path, header), (c_path, source)):
        check_output_file(path, "the C folder")
        with whole_file(path) as partial:
            partial.write_text(text, encoding="utf-8")
    return h_path
