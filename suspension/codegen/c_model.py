"""The truck as self-contained C source: CasADi's code generator on the one symbolic model.

:func:`generate_c` writes ``truck_model.c`` and ``truck_model.h`` — the
state-space right-hand side, its Jacobians, named outputs, the residual of
the stabilised index-2 (GGL) DAE and its Jacobians, and the road — and the
fixed-step driver ``main.c`` (:mod:`suspension.codegen.driver`).  Nothing in
them is written by hand per equation: every function is an expression graph
of :class:`~suspension.truck.model.TruckModel` (or, for the FMU, of the same
equations on symbolic parameters) turned into C by CasADi.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from suspension.codegen.layout import header_text
from suspension.output_files import check_output_folder
from suspension.roads import PaperRoad, Road
from suspension.truck.equations import TruckEquations
from suspension.truck.formulations import StabilizedIndex2
from suspension.truck.model import TruckModel
from suspension.truck.state_space import StateSpaceFunctions

#: Outputs of the generated model and of the FMU: name, unit, meaning.  The first eight
#: are the linear model's default outputs in its order
#: (:data:`suspension.analysis.linearization.DEFAULT_OUTPUTS`), so that the FMU and the
#: plant's ``.mat`` name the same outputs in the same order.
OUTPUTS: tuple[tuple[str, str, str], ...] = (
    ("seat_acc", "m/s2", "driver seat vertical acceleration"),
    ("cabin_acc", "m/s2", "cabin vertical acceleration"),
    ("chassis_acc", "m/s2", "chassis vertical acceleration"),
    ("chassis_pitch_acc", "rad/s2", "chassis pitch acceleration"),
    ("x13", "m", "rear suspension deflection (pneumatic spring 13)"),
    ("x23", "m", "front suspension deflection (pneumatic spring 23)"),
    ("tyre_force_rear", "N", "dynamic rear tyre load (load minus static load)"),
    ("tyre_force_front", "N", "dynamic front tyre load (load minus static load)"),
    ("tyre_load_rear", "N", "rear tyre load on the road (-F10)"),
    ("tyre_load_front", "N", "front tyre load on the road (-F20)"),
    ("seat_displacement", "m", "seat vertical displacement p9"),
    ("p10", "m", "load vertical displacement (from the hinge constraint)"),
    ("lambda", "N", "load hinge constraint force"),
)
#: The signal-catalogue name of each output but the last, λ (no catalogue signal).
OUTPUT_SIGNALS: tuple[str, ...] = tuple(
    {"seat_displacement": "p9"}.get(name, name) for name, _, _ in OUTPUTS[:-1]
)
#: Files :func:`generate_c` writes.
C_FILES = ("truck_model.c", "truck_model.h", "main.c")


def state_space_expressions(
    eq: TruckEquations, ss: StateSpaceFunctions
) -> tuple[list[ca.SX], ca.SX, ca.SX]:
    """Symbols (x, u, a) and the expressions ẋ and y (:data:`OUTPUTS`) of the state-space truck.

    On symbolic parameters the expressions hold P, which the caller appends
    as an input.
    """
    nq = len(ss.indices)
    x, u, a = ca.SX.sym("x", 2 * nq), ca.SX.sym("u", eq.n_road), ca.SX.sym("a", eq.n_a)
    extra = [eq.P.vector] if eq.symbolic else []
    q, qd = x[:nq], x[nq:]
    xdot = ss.rhs(q, qd, u, a, *extra)
    p, v = ss.full_coordinates(q, qd, *extra)
    lam = ss.multiplier(q, qd, u, a, *extra)
    here = ca.vertcat(eq.p, eq.v, eq.u, eq.a)
    there = ca.vertcat(p, v, u, a)
    F10, F20, x13, x23 = ca.vertsplit(
        ca.substitute(ca.vertcat(eq.F["10"], eq.F["20"], eq.x["13"], eq.x["23"]), here, there)
    )
    acc = lambda i: xdot[nq + ss.indices.index(i)]  # the acceleration of p(i+1)
    y = ca.vertcat(
        acc(8),  # the seat: p9
        acc(6),  # the cabin: p7
        acc(2),  # the chassis: p3
        acc(3),  # its pitch: p4
        x13,
        x23,
        -(F10 - eq.rest["10"]),
        -(F20 - eq.rest["20"]),
        -F10,
        -F20,
        p[8],
        p[9],
        lam,
    )
    return [x, u, a], xdot, y


def c_functions(model: TruckModel, road: Road, lambda_scale: float) -> list[ca.Function]:
    """The C functions of :func:`generate_c`, on the numeric model (its parameters folded in)."""
    eq = model.equations
    (x, u, a), xdot, y = state_space_expressions(eq, eq.state_space())
    names = ["x", "u", "a"]
    jac = [ca.densify(ca.jacobian(xdot, s)) for s in (x, u, a)]
    ggl = StabilizedIndex2(model, lambda_scale=lambda_scale)
    dae = ggl.dae(u, a)
    xd = ca.SX.sym("xdot", ggl.n_x)
    r = ca.vertcat(xd - dae["ode"], dae["alg"])
    ggl_in, ggl_names = [xd, dae["x"], dae["z"], u, a], ["xdot", "x", "z", "u", "a"]
    t = ca.SX.sym("t")
    return [
        ca.Function("truck_rhs", [x, u, a], [xdot], names, ["xdot"]),
        ca.Function(
            "truck_rhs_jacobian", [x, u, a], jac, names, ["dxdot_dx", "dxdot_du", "dxdot_da"]
        ),
        ca.Function("truck_outputs", [x, u, a], [y], names, ["y"], {"cse": True}),
        ca.Function("truck_ggl_residual", ggl_in, [r], ggl_names, ["r"]),
        ca.Function(
            "truck_ggl_jacobian",
            ggl_in,
            [ca.densify(ca.jacobian(r, s)) for s in ggl_in[:3]],
            ggl_names,
            ["dr_dxdot", "dr_dx", "dr_dz"],
        ),
        ca.Function("truck_road", [t], [model.wheel_inputs(road, t)], ["t"], ["u"]),
    ]


def write_casadi_sources(
    functions: list[ca.Function], directory: Path, name: str, preamble: str
) -> tuple[Path, Path]:
    """``functions`` in C (CasADi) as ``name.c`` and ``name.h``; ``preamble`` opens the header."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        for fn in functions:
            cg.add(fn)
        cg.generate(tmp + "/")
        source = (Path(tmp) / f"{name}.c").read_text()
        header = (Path(tmp) / f"{name}.h").read_text()
    guard = name.upper() + "_H"
    c_path, h_path = directory / f"{name}.c", directory / f"{name}.h"
    c_path.write_text(source)
    h_path.write_text(f"#ifndef {guard}\n#define {guard}\n\n{preamble}\n{header}\n#endif\n")
    return c_path, h_path


@dataclass(frozen=True)
class GeneratedC:
    """What :func:`generate_c` wrote, and how to build the driver."""

    directory: Path
    files: tuple[Path, ...]
    compile_command: str
    functions: tuple[str, ...]
    driver: Path | None = None

    def record(self) -> dict:
        """A JSON-ready summary (``driver``: the built driver, if any)."""
        return {
            "dir": str(self.directory),
            "files": [str(f) for f in self.files],
            "functions": list(self.functions),
            "compile_command": self.compile_command,
            "driver": None if self.driver is None else str(self.driver),
        }

    def lines(self) -> list[str]:
        """What a person wants to read about it."""
        out = [
            f"C source of the truck in {self.directory}: " + ", ".join(f.name for f in self.files),
            "functions: " + ", ".join(self.functions) + " (documented in truck_model.h)",
            f"build the driver: cd {self.directory} && {self.compile_command}",
        ]
        if self.driver is not None:
            out.append(f"driver: {self.driver} [h] [t_end] [k]  (prints t and p9)")
        return out


def check_target_folder(directory: str | Path, files: tuple[str, ...], overwrite: bool, what: str):
    """``directory`` as a Path if ``files`` may be written into it (none there, or overwrite)."""
    directory = check_output_folder(directory, what)
    there = [f for f in files if (directory / f).exists()]
    if there and not overwrite:
        raise ValueError(
            f"{what} {str(directory)!r} already holds {', '.join(there)}; "
            "overwrite them with --force (Python: overwrite=True) or choose another folder"
        )
    return directory


def generate_c(
    directory: str | Path,
    model: TruckModel | None = None,
    road: Road | None = None,
    *,
    lambda_scale: float = 1e-6,
    overwrite: bool = False,
    compile_driver: bool = False,
) -> GeneratedC:
    """Write the truck as C source into ``directory`` (created if missing).

    Parameters
    ----------
    directory : str or Path
        Output folder; ``truck_model.c``, ``truck_model.h`` and ``main.c``.
    model : TruckModel, optional
        The truck (parameters, actuators, tyre contact); the paper's by default.
    road : Road, optional
        The road of ``truck_road(t)`` and the driver; the paper road by default.
    lambda_scale : float
        Scale s of the multiplier unknown λ̃ = s λ of the GGL residual.
    overwrite : bool
        Replace those files if they exist (else a ValueError naming them).
    compile_driver : bool
        Also build the driver ``truck_driver`` with the system C compiler
        (looked for before anything is written).

    Returns
    -------
    GeneratedC
        The files, the command that builds the driver, the driver if built.

    Raises
    ------
    CompilerNotFound, CompilationFailed
        With ``compile_driver``, when there is no C compiler or it fails.
    """
    from suspension.codegen.compiler import find_compiler
    from suspension.codegen.driver import DRIVER_COMMAND, build_driver, write_driver

    if model is not None and not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    if road is not None and not isinstance(road, Road):
        raise TypeError(f"road must be a Road, got {type(road).__name__}")
    directory = check_target_folder(directory, C_FILES, overwrite, "directory")
    if compile_driver:
        find_compiler()
    model = model if model is not None else TruckModel()
    road = road if road is not None else PaperRoad()
    functions = c_functions(model, road, lambda_scale)
    directory.mkdir(parents=True, exist_ok=True)
    preamble = header_text(model, road, functions, OUTPUTS, lambda_scale)
    files = write_casadi_sources(functions, directory, "truck_model", preamble)
    files += (write_driver(directory),)
    driver = build_driver(directory) if compile_driver else None
    names = tuple(f.name() for f in functions)
    return GeneratedC(directory, files, DRIVER_COMMAND, names, driver)
