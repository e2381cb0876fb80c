"""The FMU's variables, its ``modelDescription.xml`` and ``buildDescription.xml``.

Every Real of the FMU has a value reference in one of five consecutive
blocks — parameters, states, state derivatives, inputs, outputs — which the
C wrapper (``templates/fmi2_truck.c``) stores in one array in that order.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.truck.parameters import PARAMETER_NAMES, TruckParameters

MODEL_IDENTIFIER = "truck_suspension"
#: Source files compiled into the binary (all under ``sources/``).
SOURCE_FILES = ("fmi2_truck.c", "truck_fmu_model.c")

#: FMI unit names of the toolkit's units, with their SI base-unit exponents.
UNITS: dict[str, tuple[str, dict[str, int]]] = {
    "m": ("m", {"m": 1}),
    "rad": ("rad", {"rad": 1}),
    "m/s": ("m/s", {"m": 1, "s": -1}),
    "rad/s": ("rad/s", {"rad": 1, "s": -1}),
    "m/s2": ("m/s2", {"m": 1, "s": -2}),
    "m/s^2": ("m/s2", {"m": 1, "s": -2}),
    "rad/s2": ("rad/s2", {"rad": 1, "s": -2}),
    "rad/s^2": ("rad/s2", {"rad": 1, "s": -2}),
    "N": ("N", {"kg": 1, "m": 1, "s": -2}),
    "kg": ("kg", {"kg": 1}),
    "kg m^2": ("kg.m2", {"kg": 1, "m": 2}),
    "N/m": ("N/m", {"kg": 1, "s": -2}),
    "N s/m": ("N.s/m", {"kg": 1, "s": -1}),
    "Pa": ("Pa", {"kg": 1, "m": -1, "s": -2}),
    "m^2": ("m2", {"m": 2}),
    "1/m": ("1/m", {"m": -1}),
}


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the FMU (a Real unless ``kind`` says otherwise)."""

    name: str
    causality: str
    variability: str
    initial: str | None
    start: float | None
    unit: str | None
    description: str
    derivative_of: int | None = None  # 1-based index of the state it is the derivative of
    kind: str = "Real"  # or "Integer"
    minimum: float | None = None  # bounds of a variable that is no truck parameter
    maximum: float | None = None


#: The built-in road's parameters (Integer value references 0, 1, 2, then the Real
#: road_speed after the outputs): name, start, lower, upper, meaning.
ROAD_INTEGERS: tuple[tuple[str, int, int, int, str], ...] = (
    ("road", 0, 0, 2, "the road: 0 the road inputs, 1 the paper's road, 2 ISO 8608"),
    ("road_class", 3, 1, 8, "ISO 8608 class of the built-in road: 1 = A ... 8 = H"),
    ("road_seed", 0, 0, 2**31 - 1, "seed of the built-in ISO 8608 road's phases"),
)
#: Start and largest value (m/s) of the built-in road's speed.
ROAD_SPEED_START, ROAD_SPEED_MAX = 20.0, 60.0


def fmu_variables(
    states: list[tuple[str, str, str]],
    inputs: list[tuple[str, str, str]],
    outputs: list[tuple[str, str, str]],
    parameters: TruckParameters,
) -> list[Variable]:
    """All variables in value-reference order (the value reference is the list index)."""
    described = TruckParameters.describe()
    fmi_unit = lambda unit: UNITS[unit][0] if unit in UNITS else None
    out = [
        Variable(
            name,
            "parameter",
            "fixed",
            "exact",
            getattr(parameters, name),
            fmi_unit(described[name][0]),
            described[name][1],
        )
        for name in PARAMETER_NAMES
    ]
    first_state = len(out) + 1
    out += [Variable(n, "local", "continuous", "exact", 0.0, fmi_unit(u), d) for n, u, d in states]
    out += [
        Variable(
            f"der({n})",
            "local",
            "continuous",
            "calculated",
            None,
            fmi_unit(_rate_unit(u)),
            f"time derivative of {n}",
            first_state + i,
        )
        for i, (n, u, _) in enumerate(states)
    ]
    out += [Variable(n, "input", "continuous", None, 0.0, fmi_unit(u), d) for n, u, d in inputs]
    out += [
        Variable(n, "output", "continuous", "calculated", None, fmi_unit(u), d)
        for n, u, d in outputs
    ]
    out.append(
        Variable(
            "road_speed",
            "parameter",
            "fixed",
            "exact",
            ROAD_SPEED_START,
            "m/s",
            "speed of the built-in road (road = 1 or 2)",
            minimum=float(np.nextafter(0.0, 1.0)),
            maximum=ROAD_SPEED_MAX,
        )
    )
    out += [
        Variable(n, "parameter", "fixed", "exact", start, None, doc, None, "Integer", lo, hi)
        for n, start, lo, hi, doc in ROAD_INTEGERS
    ]
    return out


def _rate_unit(unit: str) -> str:
    return {"m": "m/s", "rad": "rad/s", "m/s": "m/s2", "rad/s": "rad/s2"}[unit]


def _dependencies(sparsity: ca.Sparsity, row: int, known_index: list[int]) -> str:
    """1-based indices of the knowns (states, inputs) that unknown ``row`` depends on."""
    cols = [j for j in range(sparsity.size2()) if sparsity.has_nz(row, j)]
    return " ".join(str(known_index[j]) for j in cols)


def model_description_xml(
    variables: list[Variable],
    guid: str,
    dependency: ca.Sparsity,
    description: str,
    generation_tool: str,
    generated: str = "",
) -> str:
    """The ``modelDescription.xml`` text.

    ``dependency`` is the structural Jacobian of (ẋ, y) with respect to
    (x, inputs), from which the ModelStructure's dependencies are read.
    """
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName="truck_suspension",
        guid=guid,
        description=description,
        generationTool=generation_tool,
        generationDateAndTime=generated,
        variableNamingConvention="flat",
        numberOfEventIndicators="0",
    )
    me = ET.SubElement(
        root,
        "ModelExchange",
        modelIdentifier=MODEL_IDENTIFIER,
        needsExecutionTool="false",
        completedIntegratorStepNotNeeded="true",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="false",
        canGetAndSetFMUstate="false",
        canSerializeFMUstate="false",
        providesDirectionalDerivative="false",
    )
    files = ET.SubElement(me, "SourceFiles")
    for name in SOURCE_FILES:
        ET.SubElement(files, "File", name=name)
    _unit_definitions(root, variables)
    categories = ET.SubElement(root, "LogCategories")
    ET.SubElement(categories, "Category", name="logStatusError", description="errors")
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime="20", tolerance="1e-06")
    _model_variables(root, variables)
    _model_structure(root, variables, dependency)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _unit_definitions(root: ET.Element, variables: list[Variable]) -> None:
    used = sorted({v.unit for v in variables if v.unit})
    units = ET.SubElement(root, "UnitDefinitions")
    base = {name: exps for name, exps in UNITS.values()}
    for name in used:
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in base[name].items()})


def _model_variables(root: ET.Element, variables: list[Variable]) -> None:
    lower = TruckParameters.bounds()
    mv = ET.SubElement(root, "ModelVariables")
    counters: dict[str, int] = {}  # value references count per type
    for v in variables:
        vr = counters[v.kind] = counters.get(v.kind, -1) + 1
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description}
        attrs.update(causality=v.causality, variability=v.variability)
        if v.initial is not None:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        real = {}
        if v.start is not None:
            real["start"] = repr(float(v.start))
        if v.unit:
            real["unit"] = v.unit
        if v.derivative_of is not None:
            real["derivative"] = str(v.derivative_of)
        if v.minimum is not None:
            real["min"] = repr(v.minimum) if v.kind == "Real" else str(int(v.minimum))
            real["max"] = repr(v.maximum) if v.kind == "Real" else str(int(v.maximum))
            if v.kind == "Integer":
                real["start"] = str(int(v.start))
        elif v.causality == "parameter":
            # FMI's min is inclusive: a strict bound (> 0) is its next double
            low, strict = lower[v.name]
            real["min"] = repr(float(np.nextafter(low, np.inf) if strict else low))
        ET.SubElement(sv, v.kind, real)


def _model_structure(root: ET.Element, variables: list[Variable], dependency: ca.Sparsity):
    index = {id(v): i + 1 for i, v in enumerate(variables)}
    states = [v for v in variables if v.causality == "local" and v.initial == "exact"]
    derivatives = [v for v in variables if v.derivative_of is not None]
    inputs = [v for v in variables if v.causality == "input"]
    outputs = [v for v in variables if v.causality == "output"]
    known = [index[id(v)] for v in states + inputs]
    ms = ET.SubElement(root, "ModelStructure")
    for tag, unknowns, offset in (
        ("Outputs", outputs, len(derivatives)),
        ("Derivatives", derivatives, 0),
    ):
        group = ET.SubElement(ms, tag)
        for k, v in enumerate(unknowns):
            deps = _dependencies(dependency, offset + k, known)
            ET.SubElement(group, "Unknown", index=str(index[id(v)]), dependencies=deps)
    group = ET.SubElement(ms, "InitialUnknowns")
    for v in sorted(derivatives + outputs, key=lambda v: index[id(v)]):
        ET.SubElement(group, "Unknown", index=str(index[id(v)]))


def build_description_xml() -> str:
    """``sources/buildDescription.xml`` (the FMI 3.0 format, optional in FMI 2.0.4)."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=MODEL_IDENTIFIER)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in SOURCE_FILES:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m", description="the C math library (-lm)")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"
