"""The nonlinear truck as an FMI 2.0 Model-Exchange FMU.

The state-space truck is built on symbolic parameters
(:class:`~suspension.truck.equations.TruckEquations` on a
:class:`~suspension.truck.parameters.SymbolicParameters`), so every truck
parameter is an FMU parameter and the static equilibrium — Feq from the
11 × 11 linear system, solved symbolically — follows any change of them.
CasADi writes the model's C (``truck_fmu_eval``), a model-independent
wrapper (``templates/fmi2_truck.c``) gives it the FMI interface, and the
system C compiler builds the binary; the sources travel inside the FMU.
"""

from __future__ import annotations

import datetime
import hashlib
import os
import platform
import shutil
import struct
import tempfile
import time
import uuid
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from suspension.codegen.c_model import OUTPUTS, state_space_expressions, write_casadi_sources
from suspension.codegen.compiler import compile_c, find_compiler
from suspension.codegen.driver import TEMPLATES
from suspension.codegen.layout import input_layout, state_layout
from suspension.codegen.model_description import (
    MODEL_IDENTIFIER,
    ROAD_INTEGERS,
    ROAD_SPEED_MAX,
    ROAD_SPEED_START,
    SOURCE_FILES,
    build_description_xml,
    fmu_variables,
    model_description_xml,
)
from suspension.output_files import check_output_file
from suspension.roads import PaperRoad
from suspension.truck.end_stops import EndStops
from suspension.truck.equations import TruckEquations
from suspension.truck.model import TruckModel
from suspension.truck.parameters import PARAMETER_NAMES, SymbolicParameters, TruckParameters

FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


@dataclass(frozen=True)
class BuiltFMU:
    """What :func:`build_fmu` made."""

    path: Path
    platform: str
    compile_command: tuple[str, ...]
    seconds: float
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[str, ...]

    def record(self) -> dict:
        """A JSON-ready summary."""
        return {
            "fmu": str(self.path),
            "fmi_version": "2.0",
            "kind": "ModelExchange",
            "platform": self.platform,
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "parameters": list(self.parameters),
            "road_parameters": ["road", "road_class", "road_seed", "road_speed"],
            "seconds": self.seconds,
        }

    def lines(self) -> list[str]:
        """What a person wants to read about it."""
        return [
            f"FMI 2.0 Model Exchange FMU: {self.path} ({self.platform} binary, sources inside), "
            f"built in {self.seconds:.1f} s",
            f"{len(self.states)} states, {len(self.parameters)} parameters (the truck's), "
            f"inputs {', '.join(self.inputs)}",
            f"outputs {', '.join(self.outputs)}",
            "built-in road: road = 0 (the road inputs, default), 1 (the paper's road) or 2 "
            "(ISO 8608 of road_class 1..8 = A..H and road_seed), driven at road_speed m/s",
        ]


def binary_platform() -> tuple[str, str]:
    """The FMI platform folder and the shared-library suffix of this machine."""
    bits = 8 * struct.calcsize("P")
    system = platform.system()
    if system == "Linux":
        return f"linux{bits}", ".so"
    if system == "Darwin":
        return "darwin64", ".dylib"
    if system == "Windows":
        return f"win{bits}", ".dll"
    raise RuntimeError(f"no FMI binary platform for {system}; only Linux, macOS and Windows")


def _config_header(guid: str, parameters: TruckParameters, n: dict[str, int]) -> str:
    """``truck_fmu_config.h``: sizes, value-reference blocks, parameter starts and bounds."""
    bounds = TruckParameters.bounds()
    described = TruckParameters.describe()

    def array(ctype: str, name: str, size: str, items) -> str:
        return f"static const {ctype} {name}[{size}] = {{\n    " + ",\n    ".join(items) + "\n};"

    quote = lambda text: '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
    vr_x = n["p"]
    vr_dx = vr_x + n["x"]
    vr_u = vr_dx + n["x"]
    vr_y = vr_u + n["road"] + n["a"]
    lines = [
        "/* truck_fmu_config.h: written with modelDescription.xml by truck-suspension. */",
        "#ifndef TRUCK_FMU_CONFIG_H",
        "#define TRUCK_FMU_CONFIG_H",
        f"#define MODEL_GUID {quote(guid)}",
        f"#define N_P {n['p']}",
        f"#define N_X {n['x']}",
        f"#define N_ROAD {n['road']}",
        f"#define N_A {n['a']}",
        f"#define N_Y {n['y']}",
        "#define VR_P 0",
        f"#define VR_X {vr_x}",
        f"#define VR_DX {vr_dx}",
        f"#define VR_U {vr_u}",
        f"#define VR_Y {vr_y}",
        f"#define VR_ROAD_SPEED {vr_y + n['y']}",
        f"#define N_VR {vr_y + n['y'] + 1}",
        array(
            "double",
            "parameter_start",
            "N_P",
            [repr(getattr(parameters, k)) for k in PARAMETER_NAMES],
        ),
        array("double", "parameter_lower", "N_P", [repr(bounds[k][0]) for k in PARAMETER_NAMES]),
        array("int", "parameter_strict", "N_P", [str(int(bounds[k][1])) for k in PARAMETER_NAMES]),
        array("char *const", "parameter_names", "N_P", [quote(k) for k in PARAMETER_NAMES]),
        array(
            "char *const",
            "parameter_units",
            "N_P",
            [quote(described[k][0]) for k in PARAMETER_NAMES],
        ),
        array(
            "char *const",
            "parameter_docs",
            "N_P",
            [quote(described[k][1]) for k in PARAMETER_NAMES],
        ),
        array("double", "state_nominal", "N_X", ["1.0"] * n["x"]),
        *_road_config(),
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _road_config() -> list[str]:
    """The built-in road's part of ``truck_fmu_config.h``: its parameters, and the waves of
    the toolkit's ISO 8608 road of every class (the phases come from the seed at run time)."""
    from suspension.roads import ISO8608_CLASSES, ISO8608Road

    quote = lambda text: '"' + text.replace('"', '\\"') + '"'
    roads = [ISO8608Road(c) for c in ISO8608_CLASSES]
    waves = len(roads[0].frequencies)
    floats = lambda values: "{" + ", ".join(repr(float(v)) for v in values) + "}"
    return [
        f"#define N_INT {len(ROAD_INTEGERS)}",
        *(
            f"static const {ctype} integer_{name}[N_INT] = {{"
            + ", ".join(cell(r[column]) for r in ROAD_INTEGERS)
            + "};"
            for ctype, name, column, cell in (
                ("int", "start", 1, str),
                ("int", "lower", 2, str),
                ("int", "upper", 3, str),
                ("char *const", "names", 0, quote),
                ("char *const", "docs", 4, quote),
            )
        ),
        f"#define ROAD_SPEED_START {ROAD_SPEED_START!r}",
        f"#define ROAD_SPEED_MAX {ROAD_SPEED_MAX!r}",
        f"#define P_A13 {PARAMETER_NAMES.index('a13')}",
        f"#define P_A23 {PARAMETER_NAMES.index('a23')}",
        f"#define ISO_N_WAVES {waves}",
        f"#define ISO_LENGTH {roads[0].length!r}",
        f"#define ISO_TAPER {roads[0].taper!r}",
        f"static const double iso_frequencies[ISO_N_WAVES] = {floats(roads[0].frequencies)};",
        f"static const double iso_amplitudes[{len(roads)}][ISO_N_WAVES] = {{"
        + ", ".join(floats(r.amplitudes) for r in roads)
        + "};",
    ]


def fmu_functions(
    actuators: Sequence[str], tyre_contact: str, f11_arm: str, end_stops: EndStops | None = None
) -> tuple[TruckEquations, tuple[int, ...], ca.Function, ca.Sparsity]:
    """The parametric truck, its kept coordinates, ``truck_fmu_eval`` and the dependency pattern.

    ``end_stops`` (if any) are folded in as numbers: they are structure, not
    FMU parameters.
    """
    eq = TruckEquations(SymbolicParameters(), actuators, f11_arm, tyre_contact, end_stops)
    ss = eq.state_space()
    (x, u, a), xdot, y = state_space_expressions(eq, ss)
    fn = ca.Function(
        "truck_fmu_eval",
        [x, u, a, eq.P.vector],
        [xdot, y],
        ["x", "u", "a", "P"],
        ["xdot", "y"],
        {"cse": True},
    )
    dependency = ca.jacobian(ca.vertcat(xdot, y), ca.vertcat(x, u, a)).sparsity()
    return eq, ss.indices, fn, dependency


def check_fmu_path(path: str | Path, overwrite: bool, what: str = "path") -> Path:
    """``path`` as a Path if an FMU may be written there; else a ValueError naming ``what``."""
    path = check_output_file(path, what, suffix=".fmu")
    if path.exists() and not overwrite:
        raise ValueError(
            f"{what} {str(path)!r} exists; overwrite it with --force (Python: overwrite=True)"
        )
    return path


def build_fmu(
    path: str | Path, model: TruckModel | None = None, *, overwrite: bool = False
) -> BuiltFMU:
    """Write the truck as an FMI 2.0 Model-Exchange FMU with a binary for this machine.

    Besides the truck's parameters the FMU has a built-in road, chosen by its
    parameters ``road`` (0: the road inputs, the default; 1: the paper's road;
    2: the toolkit's ISO 8608 road of ``road_class`` 1..8 = A..H and
    ``road_seed``, the same waves and phases as :class:`~suspension.ISO8608Road`)
    and ``road_speed`` (m/s): with one, the FMU runs with no input table (the
    road inputs then report its values).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    model : TruckModel, optional
        The truck whose structure (actuators, tyre contact, F37 arm, end
        stops) the FMU has and whose parameters are the start values of the
        FMU's parameters; the paper's truck by default.  End stops are folded
        into the code as numbers (not FMU parameters); the stop forces are no
        FMU output.
    overwrite : bool
        Replace an existing file (else a ValueError).

    Returns
    -------
    BuiltFMU

    Raises
    ------
    CompilerNotFound, CompilationFailed
        No C compiler (found before any work), or the compilation failed;
        nothing is written then.
    """
    started = time.perf_counter()
    model = model if model is not None else TruckModel()
    if not isinstance(model, TruckModel):
        raise TypeError(f"model must be a TruckModel, got {type(model).__name__}")
    path = check_fmu_path(path, overwrite)
    build_time()  # a bad SOURCE_DATE_EPOCH is refused before anything is built
    find_compiler()
    parameters, tyre_contact, f11_arm = model.parameters, model.tyre_contact, model.f11_arm
    eq, indices, fn, dependency = fmu_functions(
        model.actuators, tyre_contact, f11_arm, model.end_stops
    )
    states = state_layout(indices)
    inputs = input_layout(eq.actuators)
    variables = fmu_variables(states, inputs, list(OUTPUTS), parameters)
    folder, suffix = binary_platform()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _write_sources(root / "sources", eq, fn, dependency, variables, parameters)
        binary = root / "binaries" / folder / (MODEL_IDENTIFIER + suffix)
        binary.parent.mkdir(parents=True)
        command = compile_c(
            [root / "sources" / f for f in SOURCE_FILES],
            binary,
            shared=True,
            include_dirs=[root / "sources"],
            extra_flags=["-fvisibility=hidden"],
        )
        _zip(root, path)
    names = lambda rows: tuple(r[0] for r in rows)
    return BuiltFMU(
        path,
        folder,
        tuple(command),
        time.perf_counter() - started,
        names(states),
        names(inputs),
        names(OUTPUTS),
        PARAMETER_NAMES,
    )


def _write_sources(
    sources: Path,
    eq: TruckEquations,
    fn: ca.Function,
    dependency: ca.Sparsity,
    variables: list,
    parameters: TruckParameters,
) -> None:
    """``sources/`` (model C, configuration, FMI wrapper, headers) and ``modelDescription.xml``."""
    sources.mkdir(parents=True)
    preamble = (
        "/* truck_fmu_model.h: truck_fmu_eval(x, u, a, P) -> (xdot, y) of the truck on\n"
        " * symbolic parameters P; generated by truck-suspension with CasADi. */\n"
    )
    # the paper's road in metres of road, for the built-in road (its speed an FMU parameter)
    x = ca.SX.sym("x")
    z, dz = PaperRoad()._height_function(x)
    paper = ca.Function("truck_fmu_paper_road", [x], [z, dz], ["x"], ["z", "dzdx"])
    write_casadi_sources([fn, paper], sources, "truck_fmu_model", preamble)
    # the GUID: a hash of the model's code and interface, the same for the same truck
    digest = hashlib.sha256((sources / "truck_fmu_model.c").read_bytes())
    structure = (variables, eq.actuators, eq.tyre_contact, eq.f11_arm)
    if eq.end_stops is not None:  # the paper's truck keeps the GUID it always had
        structure = (*structure, eq.end_stops)
    digest.update(repr(structure).encode())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, digest.hexdigest())) + "}"
    n_x = sum(v.derivative_of is not None for v in variables)
    n_y = sum(v.causality == "output" for v in variables)
    sizes = {"p": len(PARAMETER_NAMES), "x": n_x, "road": eq.n_road, "a": eq.n_a, "y": n_y}
    (sources / "truck_fmu_config.h").write_text(_config_header(guid, parameters, sizes))
    shutil.copyfile(TEMPLATES / "fmi2_truck.c", sources / "fmi2_truck.c")
    shutil.copyfile(TEMPLATES / "truck_fmu_road.h", sources / "truck_fmu_road.h")
    for name in FMI2_HEADERS:
        shutil.copyfile(TEMPLATES / "fmi2" / name, sources / name)
    shutil.copyfile(TEMPLATES / "fmi2" / "LICENSE.txt", sources / "LICENSE_fmi2_headers.txt")
    (sources / "buildDescription.xml").write_text(build_description_xml())
    description = (
        "The nonlinear planar truck of Simeon, Grupp, Fuehrer and Rentrop (1994), "
        f"state-space form; actuators at {', '.join(eq.actuators) or 'none'}, "
        f"tyre contact {eq.tyre_contact}, F37 arm {eq.f11_arm}"
    )
    if eq.end_stops is not None:
        description += f"; {eq.end_stops.describe()}"
    from suspension import __version__

    tool = f"truck-suspension {__version__} (CasADi {ca.__version__})"
    generated = build_time().strftime("%Y-%m-%dT%H:%M:%SZ")
    xml = model_description_xml(variables, guid, dependency, description, tool, generated)
    (sources.parent / "modelDescription.xml").write_text(xml)


#: The seconds since 1970 a zip entry can be dated with: 1980-01-01 to 2107-12-31 23:59:58.
_ZIP_DATES = (315532800, 4354819198)


def build_time() -> datetime.datetime:
    """When the FMU is built (UTC): now, or ``SOURCE_DATE_EPOCH`` where it is set.

    With ``SOURCE_DATE_EPOCH`` (seconds since 1970, the reproducible-builds
    convention) the FMU is the same file byte for byte on every build of the
    same truck: its ``generationDateAndTime`` and the dates of its zip entries
    are that time.
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        return datetime.datetime.now(datetime.timezone.utc)
    lo, hi = _ZIP_DATES
    try:
        seconds = int(epoch.strip()) if epoch.strip().isdigit() else None
    except ValueError:
        seconds = None
    if seconds is None or not lo <= seconds <= hi:
        raise ValueError(
            "SOURCE_DATE_EPOCH must be a whole number of seconds since 1970 in "
            f"[{lo}, {hi}] (1980-01-01 to 2107-12-31, the dates a zip file holds), "
            f"got {epoch!r}"
        )
    return datetime.datetime.fromtimestamp(seconds, datetime.timezone.utc)


def _zip(root: Path, path: Path) -> None:
    """Zip the folder ``root`` into ``path``, replacing it only once complete; with
    ``SOURCE_DATE_EPOCH`` every entry is dated then (:func:`build_time`)."""
    dated = os.environ.get("SOURCE_DATE_EPOCH") is not None
    stamp = build_time().timetuple()[:6] if dated else None
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for file in sorted(root.rglob("*")):
                if not file.is_file():
                    continue
                name = file.relative_to(root).as_posix()
                if stamp is None:
                    zf.write(file, name)
                    continue
                entry = zipfile.ZipInfo(name, date_time=stamp)
                entry.external_attr = (file.stat().st_mode & 0xFFFF) << 16
                zf.writestr(entry, file.read_bytes(), compress_type=zipfile.ZIP_DEFLATED)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
