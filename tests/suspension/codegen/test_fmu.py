"""The FMI 2.0 Model-Exchange FMU of the truck (suspension/codegen/fmu.py), validated and
simulated with FMPy.

FMPy (a test dependency only) validates the model description and
simulates the FMU with its CVode; the toolkit's own state-space simulation
is the reference.  The road inputs are computed at every time FMPy gives
the FMU (FMPy's input tables are held between communication points, which
would be an error of the test, not of the FMU).
"""

import ctypes
import json
import shutil
import zipfile

import casadi as ca
import numpy as np
import pytest

from scenarios.cli import main
from suspension import ISO8608Road, PaperRoad, TruckModel, TruckParameters, simulate
from suspension.codegen import OUTPUTS, build_fmu, compile_c
from suspension.codegen.c_model import OUTPUT_SIGNALS
from suspension.truck.equations import TruckEquations
from suspension.truck.parameters import PARAMETER_NAMES, SymbolicParameters
from suspension.truck.signals import signal_function

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Model  # noqa: E402
from fmpy.model_description import read_build_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

pytestmark = pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler"
)
ROAD = ("u_rear", "u_front", "u_rear_dot", "u_front_dot")
#: A heavier, longer truck: the load, its inertia and the wheelbase changed.
CHANGED = {"m7": 8000.0, "I7": 25000.0, "a13": 2.2, "k37": 1.1e6}


class FMU2RoadDriven(FMU2Model):
    """The FMU with its road inputs computed whenever FMPy sets the time (FMPy needs "FMU2")."""

    def setTime(self, time):
        status = super().setTime(time)
        self.setReal(self.road_refs, list(self.model.wheel_inputs(self.road, time)[0]))
        return status


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    """The paper's truck as an FMU, built once and unzipped."""
    folder = tmp_path_factory.mktemp("fmu")
    built = build_fmu(folder / "truck.fmu")
    unzipped = folder / "unzipped"
    with zipfile.ZipFile(built.path) as zf:
        zf.extractall(unzipped)
    md = read_model_description(str(built.path))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return {"built": built, "dir": unzipped, "md": md, "refs": refs}


def instance(fmu, cls=FMU2Model, unzipped=None):
    md = fmu["md"]
    inst = cls(
        guid=md.guid,
        unzipDirectory=str(unzipped or fmu["dir"]),
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="truck",
    )
    inst.instantiate()
    return inst


def derivatives(inst, refs, x, inputs, parameters=None):
    """ẋ and the outputs of a fresh instance at state x and inputs (u, a)."""
    inst.setupExperiment(startTime=0.0)
    if parameters:
        inst.setReal([refs[k] for k in parameters], list(parameters.values()))
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    inst.enterContinuousTimeMode()
    inst.setContinuousStates((ctypes.c_double * 20)(*x), 20)
    names = [*ROAD, "actuator13", "actuator23"]
    inst.setReal([refs[n] for n in names], list(inputs))
    dx = (ctypes.c_double * 20)()
    inst.getDerivatives(dx, 20)
    y = inst.getReal([refs[name] for name, _, _ in OUTPUTS])
    return np.array(dx[:]), np.array(y)


@pytest.mark.slow
def test_fmpy_finds_nothing_wrong(fmu):
    assert validate_fmu(str(fmu["built"].path)) == []
    configs = read_build_description(str(fmu["dir"] / "sources" / "buildDescription.xml"))
    assert configs[0].sourceFileSets[0].sourceFiles == ["fmi2_truck.c", "truck_fmu_model.c"]


@pytest.mark.slow
def test_variables_have_names_units_and_the_papers_parameters(fmu):
    variables = {v.name: v for v in fmu["md"].modelVariables}
    defaults = TruckParameters()
    for name in PARAMETER_NAMES:
        v = variables[name]
        assert v.causality == "parameter" and float(v.start) == getattr(defaults, name)
    assert [v.name for v in fmu["md"].modelVariables if v.causality == "input"] == [
        *ROAD,
        "actuator13",
        "actuator23",
    ]
    units = {v.name: v.unit for v in fmu["md"].modelVariables if v.causality == "output"}
    assert units["seat_acc"] == "m/s2" and units["x13"] == units["x23"] == "m"
    assert units["tyre_force_rear"] == "N" and variables["m7"].unit == "kg"
    assert [d.variable.name for d in fmu["md"].derivatives][:2] == ["der(p1)", "der(p2)"]
    assert fmu["md"].numberOfContinuousStates == 20


def random_points(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        # displacements well short of the pneumatic springs' bottoming (x = -0.19 m)
        x = np.r_[rng.normal(scale=0.01, size=10), rng.normal(scale=0.3, size=10)]
        u = np.r_[rng.normal(scale=0.02, size=2), rng.normal(scale=0.3, size=2)]
        yield x, np.r_[u, rng.normal(scale=5e3, size=2)]


@pytest.mark.slow
@pytest.mark.parametrize("changes", [{}, CHANGED], ids=["paper", "changed"])
def test_derivatives_and_outputs_are_the_models(fmu, changes):
    model = TruckModel(TruckParameters().replace(**changes))
    names = list(OUTPUT_SIGNALS)
    catalogue = signal_function(model, names)
    inst = instance(fmu)
    try:
        for x, inputs in random_points(5, seed=7):
            u, a = inputs[:4], inputs[4:]
            dx, y = derivatives(inst, fmu["refs"], x, inputs, changes)
            inst.reset()
            expected = np.array(model.state_space_rhs(x[:10], x[10:], u, a)).ravel()
            assert np.max(np.abs(dx - expected)) <= 1e-12 * np.max(np.abs(expected))
            p, v = model.full_coordinates(x[:10], x[10:])
            lam = float(model.accelerations(p, v, u, a)[1])
            ref = np.r_[np.array(catalogue(p, v, u, a)).ravel(), lam]
            assert np.all(np.abs(y - ref) <= 1e-9 * np.maximum(np.abs(ref), 1e-3))
    finally:
        inst.freeInstance()


@pytest.mark.slow
def test_a_changed_mass_moves_the_equilibrium_with_it(fmu):
    # at rest on a flat road nothing moves, whatever the parameters, as the equilibrium
    # forces are solved from them; with the paper's Feq kept, the heavier load would sink
    inst = instance(fmu)
    try:
        dx, y = derivatives(inst, fmu["refs"], np.zeros(20), np.zeros(6), CHANGED)
    finally:
        inst.freeInstance()
    assert np.max(np.abs(dx)) < 1e-9
    heavier = TruckModel(TruckParameters().replace(**CHANGED))
    assert y[-1] == pytest.approx(heavier.equilibrium.lam, rel=1e-12)  # λ at rest


def test_symbolic_equilibrium_is_the_numeric_one():
    eq = TruckEquations(SymbolicParameters())
    forces = ca.Function("Feq", [eq.P.vector], [ca.vertcat(*eq.Feq.values(), eq.lam_rest)])
    for changes in ({}, CHANGED):
        parameters = TruckParameters().replace(**changes)
        numeric = TruckModel(parameters).equilibrium
        expected = np.r_[list(numeric.Feq.values()), numeric.lam]
        got = np.array(forces(parameters.as_vector())).ravel()
        assert np.max(np.abs(got - expected) / np.abs(expected)) < 1e-12


def simulate_paper_road(fmu, start_values, rtol=1e-9, t_end=20.0):
    parameters = TruckParameters().replace(**start_values)
    inst = instance(fmu, FMU2RoadDriven)
    inst.model, inst.road = TruckModel(parameters), PaperRoad()
    inst.road_refs = [fmu["refs"][n] for n in ROAD]
    try:
        result = simulate_fmu(
            str(fmu["dir"]),
            stop_time=t_end,
            fmu_instance=inst,
            start_values=start_values,
            output=["p9", "seat_displacement"],
            output_interval=0.01,
            relative_tolerance=rtol,
            record_events=False,
        )
    finally:
        inst.freeInstance()
    reference = simulate(
        inst.model, inst.road, t_end, "state-space", dt_out=0.01, rtol=1e-11, atol=1e-13
    )
    assert np.allclose(result["time"], reference.t, rtol=0, atol=1e-9)
    assert np.array_equal(result["p9"], result["seat_displacement"])
    return float(np.max(np.abs(result["p9"] - reference["p9"])))


@pytest.mark.slow
def test_paper_road_p9_matches_the_toolkit(fmu):
    assert simulate_paper_road(fmu, {}) < 1e-6  # m; measured 1e-9 at rtol 1e-9


@pytest.mark.slow
def test_paper_road_p9_matches_with_changed_parameters(fmu):
    assert simulate_paper_road(fmu, CHANGED, t_end=5.0) < 1e-6


@pytest.mark.slow
def test_a_bad_parameter_is_refused_naming_it(fmu, capsys):
    inst = instance(fmu)
    try:
        inst.setupExperiment(startTime=0.0)
        with pytest.raises(Exception, match="fmi2SetReal failed"):
            inst.setReal([fmu["refs"]["m1"]], [-1.0])
    finally:
        inst.freeInstance()
    assert "parameter 'm1' (rear tyre (axle) mass) must be a finite number > 0 kg" in (
        capsys.readouterr().out
    )


@pytest.mark.slow
def test_the_sources_inside_rebuild_the_same_binary(fmu, tmp_path):
    rebuilt = tmp_path / "rebuilt"
    shutil.copytree(fmu["dir"], rebuilt)
    sources = [
        rebuilt / "sources" / f
        for f in fmu["md"].buildConfigurations[0].sourceFileSets[0].sourceFiles
    ]
    binary = rebuilt / "binaries" / "linux64" / "truck_suspension.so"
    binary.unlink()
    compile_c(sources, binary, shared=True, include_dirs=[rebuilt / "sources"])
    x, inputs = next(random_points(1, seed=9))
    results = []
    for folder in (fmu["dir"], rebuilt):
        inst = instance(fmu, unzipped=folder)
        try:
            results.append(derivatives(inst, fmu["refs"], x, inputs))
        finally:
            inst.freeInstance()
    assert np.array_equal(results[0][0], results[1][0])


@pytest.mark.slow
def test_lift_off_is_a_structural_choice(tmp_path, capsys):
    path = tmp_path / "lift.fmu"
    assert main(["fmu", str(path), "--tyre-contact", "lift-off", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["fmu"] == str(path) and record["platform"] == "linux64"
    md = read_model_description(str(path))
    fmu = {
        "md": md,
        "dir": tmp_path / "lift",
        "refs": {v.name: v.valueReference for v in md.modelVariables},
    }
    with zipfile.ZipFile(path) as zf:
        zf.extractall(fmu["dir"])
    x = np.zeros(20)
    x[0] = 0.05  # the rear axle 5 cm up: a linear tyre would pull it down with 220 kN
    model = TruckModel(tyre_contact="lift-off")
    inst = instance(fmu)
    try:
        dx, y = derivatives(inst, fmu["refs"], x, np.zeros(6))
    finally:
        inst.freeInstance()
    expected = np.array(model.state_space_rhs(x[:10], x[10:], np.zeros(4), np.zeros(2))).ravel()
    assert np.max(np.abs(dx - expected)) <= 1e-12 * np.max(np.abs(expected))
    assert y[[n for n, _, _ in OUTPUTS].index("tyre_load_rear")] == 0.0  # off the road


@pytest.mark.slow
def test_end_stops_are_a_structural_choice(fmu, tmp_path):
    from suspension import EndStops

    model = TruckModel(end_stops=EndStops())
    built = build_fmu(tmp_path / "stops.fmu", model)
    md = read_model_description(str(built.path))
    assert md.guid != fmu["md"].guid and "end stops 100 mm" in md.description
    stops = {"md": md, "dir": tmp_path / "stops", "refs": fmu["refs"]}
    with zipfile.ZipFile(built.path) as zf:
        zf.extractall(stops["dir"])
    x = np.zeros(20)
    x[0] = -0.12  # the rear axle hanging 20 mm into its rebound stop
    for which, truck in ((stops, model), (fmu, TruckModel())):
        inst = instance(which)
        try:
            dx, _ = derivatives(inst, which["refs"], x, np.zeros(6))
        finally:
            inst.freeInstance()
        expected = np.array(truck.state_space_rhs(x[:10], x[10:], np.zeros(4), np.zeros(2)))
        assert np.max(np.abs(dx - expected.ravel())) <= 1e-12 * np.max(np.abs(expected))


@pytest.mark.slow
def test_bad_paths_and_a_missing_compiler(fmu, tmp_path, monkeypatch, capsys):
    for argv, fragment in (
        (["fmu", str(tmp_path / "truck.zip")], "must end in .fmu"),
        (["fmu", str(tmp_path / "missing" / "t.fmu")], "does not exist"),
    ):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2 and fragment in capsys.readouterr().err
    monkeypatch.setenv("CC", "")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert main(["fmu", str(tmp_path / "t.fmu")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "truck-suspension: error: CompilerNotFound: no C compiler found (looked for $CC "
        "(unset), cc, gcc, clang); install one (e.g. 'apt install gcc') or set CC to its path"
    ]
    assert not (tmp_path / "t.fmu").exists()


@pytest.mark.slow
def test_the_plant_mat_and_the_fmu_name_the_same_signals_in_the_same_order(fmu, tmp_path):
    from suspension import __version__
    from suspension.analysis.linearization import linearize
    from suspension.analysis.mat_export import export_mat, load_mat

    model = TruckModel()
    mat = load_mat(export_mat(tmp_path / "plant.mat", linearize(model), model))
    variables = fmu["md"].modelVariables
    inputs = [(v.name, v.unit) for v in variables if v.causality == "input"]
    outputs = [(v.name, v.unit) for v in variables if v.causality == "output"]
    assert inputs == list(zip(mat["input_names"], mat["input_units"]))
    # the .mat's default outputs are the FMU's first ones, spelled alike
    assert outputs[: len(mat["output_names"])] == list(
        zip(mat["output_names"], mat["output_units"])
    )
    assert fmu["md"].generationTool.startswith(f"truck-suspension {__version__}")
    assert fmu["md"].generationDateAndTime.endswith("Z")
    # a parameter that must be > 0 advertises a minimum above 0, one that may be 0, 0
    bounds = TruckParameters.bounds()
    for v in variables:
        if v.name in bounds:
            low, strict = bounds[v.name]
            assert (float(v.min) > low) if strict else (float(v.min) == low), v.name


BUILT_IN_ROADS = [
    pytest.param(PaperRoad(25.0), {"road": 1, "road_speed": 25.0}, id="paper"),
    pytest.param(
        ISO8608Road("D", 20.0, seed=7),
        {"road": 2, "road_class": 4, "road_seed": 7, "road_speed": 20.0},
        id="iso-D-seed-7",
    ),
    pytest.param(
        ISO8608Road("B", 30.0, seed=2**31 - 1),
        {"road": 2, "road_class": 2, "road_seed": 2**31 - 1, "road_speed": 30.0},
        id="iso-B-largest-seed",
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("road, start", BUILT_IN_ROADS)
def test_the_built_in_road_is_the_toolkits(fmu, road, start):
    """With no input at all the FMU's road inputs are the toolkit's road, to 1e-12."""
    refs, md = fmu["refs"], fmu["md"]
    kinds = {v.name: v.type for v in md.modelVariables}
    inst = instance(fmu)
    try:
        inst.setupExperiment(startTime=0.0)
        for name, value in start.items():
            if kinds[name] == "Integer":
                inst.setInteger([refs[name]], [value])
            else:
                inst.setReal([refs[name]], [value])
        inst.enterInitializationMode()
        inst.exitInitializationMode()
        inst.enterContinuousTimeMode()
        times = np.random.default_rng(3).uniform(0.0, 25.0, 40)
        model = TruckModel()
        for t in times:
            inst.setTime(float(t))
            got = np.array(inst.getReal([refs[n] for n in ROAD]))
            expected = model.wheel_inputs(road, np.array([t]))[0]
            scale = max(np.abs(expected).max(), 1e-3)
            assert np.max(np.abs(got - expected)) <= 1e-12 * scale, (t, got, expected)
    finally:
        inst.freeInstance()


@pytest.mark.slow
@pytest.mark.parametrize("road, start", BUILT_IN_ROADS[:2])
def test_the_fmu_on_its_built_in_road_runs_as_the_toolkit(fmu, road, start):
    """FMPy with no input table: the seat's travel is the toolkit's to 1e-8 m."""
    result = simulate_fmu(
        str(fmu["built"].path),
        stop_time=4.0,
        start_values=start,
        output=["seat_displacement", "x13"],
        output_interval=0.01,
        relative_tolerance=1e-11,
        record_events=False,
    )
    reference = simulate(
        TruckModel(), road, 4.0, "state-space", dt_out=0.01, rtol=1e-11, atol=1e-13
    )
    assert np.allclose(result["time"], reference.t, rtol=0, atol=1e-9)
    assert np.max(np.abs(reference["p9"])) > 1e-3  # the road moves the seat
    assert np.max(np.abs(result["seat_displacement"] - reference["p9"])) < 1e-8
    assert np.max(np.abs(result["x13"] - reference["x13"])) < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, value, fragment",
    [
        ("road", 3, "road must be an integer from 0 to 2"),
        ("road_class", 9, "road_class must be an integer from 1 to 8"),
        ("road_seed", -1, "road_seed must be an integer from 0"),
        ("road_speed", 0.0, "road_speed must be a speed in (0, 60] m/s"),
    ],
)
def test_a_bad_road_parameter_is_refused_naming_it(fmu, capsys, name, value, fragment):
    kinds = {v.name: v.type for v in fmu["md"].modelVariables}
    inst = instance(fmu)
    try:
        inst.setupExperiment(startTime=0.0)
        setter = inst.setInteger if kinds[name] == "Integer" else inst.setReal
        with pytest.raises(Exception, match=f"fmi2Set{kinds[name]} failed"):
            setter([fmu["refs"][name]], [value])
    finally:
        inst.freeInstance()
    assert fragment in capsys.readouterr().out


@pytest.mark.slow
def test_with_source_date_epoch_two_builds_are_the_same_file(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1766361600")  # 2025-12-22 00:00 UTC
    first = build_fmu(tmp_path / "a.fmu").path.read_bytes()
    second = build_fmu(tmp_path / "b.fmu").path.read_bytes()
    assert first == second
    md = read_model_description(str(tmp_path / "a.fmu"))
    assert md.generationDateAndTime == "2025-12-22T00:00:00Z"
    with zipfile.ZipFile(tmp_path / "a.fmu") as zf:
        assert {info.date_time for info in zf.infolist()} == {(2025, 12, 22, 0, 0, 0)}


@pytest.mark.parametrize("epoch", ["yesterday", "12.5", "100", "4354819200", "9" * 15, "-5", ""])
def test_a_bad_source_date_epoch_is_refused_before_anything_is_built(tmp_path, monkeypatch, epoch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", epoch)
    with pytest.raises(
        ValueError, match=r"SOURCE_DATE_EPOCH must be a whole number .* in \[315532800, "
    ):
        build_fmu(tmp_path / "bad.fmu")
    assert not (tmp_path / "bad.fmu").exists()
