"""What each command of ``truck-suspension`` does; :mod:`scenarios.cli.parser` calls these.

Each handler takes the parsed arguments, checks every path it will write
before computing, and returns the exit status (0, or 1 for a failed
integration, 130 for an interrupt); a ValueError becomes exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from scenarios.cli.warning_lines import said_warnings
from scenarios.experiments.road_names import make_road
from suspension import FORMULATIONS, SimulationError, TruckModel, defaults, simulate
from suspension.metrics import ImplausibleResultWarning
from suspension.output_files import (
    cannot_write,
    check_output_file,
    check_output_folder,
    check_plot_file,
)
from suspension.simulation.simulator import output_grid
from suspension.tables import Table
from suspension.truck.model import ELEMENTS


def equilibrium(args: argparse.Namespace) -> int:
    model = TruckModel()
    eq = model.equilibrium
    if args.json:
        print(
            json.dumps(
                {
                    "lambda": eq.lam,
                    "rest_forces": eq.rest_forces,
                    "Feq": eq.Feq,
                    "max_residual": float(abs(eq.residual).max()),
                },
                indent=2,
            )
        )
        return 0
    print("Static equilibrium of the truck (p = 0, u = 0), solved from the linear system")
    rows = Table(["element", "F at rest [N]", "Feq [N]"])
    for e in ELEMENTS:
        rows.add([e, f"{eq.rest_forces[e]:.4f}", f"{eq.Feq[e]:.4f}"])
    rows.add(["lambda", f"{eq.lam:.4f}", ""])
    print(rows.text())
    print(f"max |residual| of the 11 equations: {abs(eq.residual).max():.2e} N")
    return 0


@contextlib.contextmanager
def _flagged(flag: str):
    """Prefix the message of a ValueError raised in the block with the option's name."""
    try:
        yield
    except ValueError as exc:
        if str(exc).startswith(flag):
            raise
        raise ValueError(f"{flag}: {exc}") from None


def _road(args: argparse.Namespace):
    try:
        return make_road(args.road, args.speed)
    except ValueError as exc:  # a bad speed is --speed's, not --road's
        flag = "--speed" if str(exc).startswith("speed") else "--road"
        raise ValueError(f"{flag}: {exc}") from None


def simulate_command(args: argparse.Namespace) -> int:
    if args.save:
        check_output_file(args.save, "--save")
        suffix = Path(args.save).suffix.lower()
        if suffix and suffix != ".csv":  # it writes CSV; /dev/stdout has no suffix
            raise ValueError(f"--save {args.save!r} writes CSV: its name must end in .csv")
    if args.plot:
        check_plot_file(args.plot, "--plot")
    if args.dt > args.t_end:
        raise ValueError(f"--dt {args.dt:g} s must not exceed --t-end {args.t_end:g} s")
    if args.t_end / args.dt + 1 > defaults.MAX_OUTPUT_POINTS:
        raise ValueError(
            f"--t-end {args.t_end:g} s at --dt {args.dt:g} s would make more than "
            f"the {defaults.MAX_OUTPUT_POINTS:.0e} output points a run may hold"
        )
    with _flagged("--dt"):  # a --dt that does not divide --t-end, before the run
        output_grid(0.0, args.t_end, args.dt)
    model = TruckModel()
    road = _road(args)
    try:
        # printed below as the command's own warning lines (the implausible ones from the
        # result's findings)
        with said_warnings(ImplausibleResultWarning) as said:
            result = simulate(
                model,
                road,
                args.t_end,
                args.formulation,
                dt_out=args.dt,
                rtol=args.rtol,
                atol=args.atol,
            )
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    # a file that cannot be written (a full disk) costs that file, not the run's summary
    unwritten = []
    for option, write in (("save", result.to_csv), ("plot", result.plot)):
        if getattr(args, option):
            try:
                write(getattr(args, option))
            except OSError as exc:
                unwritten.append(cannot_write(exc, f"--{option}"))
                setattr(args, option, None)
    _print_simulation(args, model, road, result, said)
    for line in unwritten:
        print(f"truck-suspension: error: {line}", file=sys.stderr)
    return 1 if unwritten else 0


def _print_simulation(args: argparse.Namespace, model, road, result, said=()) -> None:
    st = result.stats
    summary = result.ride_summary()
    findings = [*said, *result.implausible]
    if args.json:
        print(
            json.dumps(
                {
                    "formulation": result.formulation,
                    "road": road.describe(),
                    "speed": road.speed,
                    "t_end": args.t_end,
                    "steps": st.steps,
                    "rhs_evals": st.rhs_evals,
                    "jac_evals": st.jac_evals,
                    "error_test_failures": st.error_test_failures,
                    "max_constraint_residual": result.max_constraint_residual,
                    "max_velocity_constraint_residual": float(abs(result.Gv).max()),
                    "wall_s": st.wall_s,
                    "setup_s": st.setup_s,
                    "lambda_equilibrium": model.equilibrium.lam,
                    **summary,
                    # the files written, null where none was (--plot '' writes none)
                    "csv": args.save or None,
                    "plot": args.plot or None,
                    "warnings": findings,
                },
                indent=2,
            )
        )
        return
    print(f"road: {road.describe()}")
    print(
        f"formulation: {FORMULATIONS[result.formulation].description}, "
        f"t = 0..{args.t_end:g} s, rtol {args.rtol:g}, atol {args.atol:g}"
    )
    print(
        f"integrator: {st.steps} steps, {st.rhs_evals} residual evaluations, "
        f"{st.jac_evals} Jacobian evaluations, {st.error_test_failures} error-test "
        f"failures, {st.wall_s * 1e3:.1f} ms (+{st.setup_s * 1e3:.1f} ms setup)"
    )
    print(
        f"constraints: max |g| = {result.max_constraint_residual:.2e} m, "
        f"max |G v| = {abs(result.Gv).max():.2e} m/s"
    )
    print("ride:")
    print(
        f"  seat acceleration   peak {summary['seat_acc_peak']:.4f} m/s², "
        f"RMS {summary['seat_acc_rms']:.4f} m/s²"
    )
    print(
        f"  dynamic tyre load   peak rear {summary['tyre_load_dyn_peak_rear'] / 1e3:.3f} kN, "
        f"front {summary['tyre_load_dyn_peak_front'] / 1e3:.3f} kN"
    )
    if args.save:
        print(f"time histories: {args.save}")
    if args.plot:
        print(f"plot: {args.plot}")
    for line in findings:
        print(f"warning: {line}")


def _names(text: str, flag: str) -> list[str]:
    """Comma-separated names: at least one, no empty item, none twice."""
    names = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not n for n in names):
        raise ValueError(f"{flag} needs comma-separated names with none empty, got {text!r}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{flag} names {repeated} more than once")
    return names


#: Options of compare by the run-plan setting they override.
PLAN_FLAGS = {
    "duration": "--t-end",
    "sample_time": "--sample-time",
    "controllers": "--controllers",
    "force_limit": "--force-limit",
    "travel_limit": "--travel-limit",
    "equal_effort": "--equal-effort",
}


def linearize(args: argparse.Namespace) -> int:
    from suspension.analysis.linearization import linearize
    from suspension.analysis.mat_export import export_mat, fmu_input_order

    check_output_file(args.mat, "--mat", suffix=".mat")
    with _flagged("--actuators"):
        model = TruckModel(actuators=_names(args.actuators, "--actuators"))
    with _flagged("--outputs"):
        sys = linearize(model, outputs=_names(args.outputs, "--outputs"))
    export_mat(args.mat, sys, model)
    inputs = fmu_input_order(sys.input_labels)[1]  # as the .mat (and the FMU) order them
    if args.json:
        print(
            json.dumps(
                {
                    "mat": args.mat,
                    "states": sys.nstates,
                    "inputs": inputs,
                    "outputs": sys.output_labels,
                    "actuators": list(model.actuators),
                },
                indent=2,
            )
        )
    else:
        print(
            f"linear model: {sys.nstates} states, inputs {', '.join(inputs)}; "
            f"outputs {', '.join(sys.output_labels)}"
        )
        print(
            f"written: {args.mat}  (MATLAB/Octave: load {Path(args.mat).name}; "
            "sys = ss(A, B, C, D))"
        )
    return 0


def modes(args: argparse.Namespace) -> int:
    from suspension.analysis.modes import modes, plot_modes

    if args.plot:
        check_plot_file(args.plot, "--plot")
    mode_list = modes(TruckModel())
    unwritten = None
    if args.plot:
        try:
            plot_modes(mode_list, args.plot)
        except OSError as exc:  # the table is still shown
            unwritten = cannot_write(exc, "--plot")
            args.plot = None
    status = _print_modes(args, mode_list)
    if unwritten:
        print(f"truck-suspension: error: {unwritten}", file=sys.stderr)
        return 1
    return status


def _print_modes(args: argparse.Namespace, mode_list) -> int:
    from suspension.analysis.modes import modes_table

    if args.json:
        print(
            json.dumps(
                [
                    {
                        "frequency_hz": m.frequency_hz,
                        "damping": m.damping,
                        "body": m.body,
                        "oscillatory": bool(m.oscillatory),
                        "eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag],
                        "shape": [float(abs(c)) for c in m.shape],
                    }
                    for m in mode_list
                ],
                indent=2,
            )
        )
        return 0
    print(modes_table(mode_list).text())
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def compare(args: argparse.Namespace) -> int:
    from controllers.design_range import OutsideDesignRangeWarning
    from scenarios.experiments.compare import ComparisonInterrupted
    from scenarios.experiments.compare import compare as compare_runs
    from scenarios.experiments.comparison_report import (
        ReportInterrupted,
        ReportNotWritten,
        write_report,
    )
    from scenarios.experiments.run_histories import check_histories_file
    from scenarios.loop.interrupts import InterruptGuard

    if args.out:
        check_output_folder(args.out, "--out")
    if args.save_runs:
        check_histories_file(args.save_runs)
    sc, plan = _plan(args)
    model = TruckModel(actuators=plan.actuators)
    options = plan.run_options()
    if args.engine != "adaptive" and options["formulation"] not in (None, "state-space"):
        # said, not dropped: the scenario asks for a form this engine does not integrate
        raise ValueError(
            f"--engine {args.engine} integrates the state-space form; the scenario's "
            f"run.formulation = {options['formulation']!r} asks for another: remove it from "
            "the scenario or run with --engine adaptive"
        )
    conditions = _conditions(args, sc)
    # one guard from the first run to the last line printed: a Ctrl-C anywhere in
    # between stops at a safe point, and the report holds every run that finished
    with InterruptGuard() as guard:
        try:
            # said once, in the notes after the table (and in --json's warnings), not as
            # each run ends: these two by warnings_for, the others as they came
            with said_warnings(OutsideDesignRangeWarning, ImplausibleResultWarning) as said:
                runs = compare_runs(
                    plan.road,
                    plan.controllers,
                    plan.duration,
                    model=model,
                    progress=not args.json,
                    engine=args.engine,
                    conditions=conditions,
                    seed=args.seed,
                    equal_effort=None if args.equal_effort is None else 1e3 * args.equal_effort,
                    **options,
                )
        except SimulationError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        except ComparisonInterrupted as stop:
            missing = [n for n in stop.planned if n not in stop.runs]
            where = ""
            if args.save_runs and stop.runs and _histories_written(args, stop.runs):
                where = f"; their time histories in {args.save_runs}"
            if args.out:
                try:
                    write_report(stop.runs, args.out, plan.title, missing=missing, interrupt=guard)
                    where = f"; partial report in {args.out}"
                except (ReportInterrupted, ReportNotWritten) as cut:
                    where = f"; partial report in {args.out} ({', '.join(cut.cut)} not written)"
            print(
                f"interrupted: {len(stop.runs)} of {len(stop.planned)} controllers finished{where}",
                file=sys.stderr,
            )
            return 130
        try:
            files = write_report(runs, args.out, plan.title, interrupt=guard) if args.out else {}
        except ReportNotWritten as exc:
            _print_comparison(args, sc, plan, runs, {}, said)  # the numbers, at least, on screen
            print(f"truck-suspension: error: {exc}", file=sys.stderr)
            return 1
        except ReportInterrupted as cut:
            print(
                f"interrupted while writing the report: all {len(runs)} controllers finished; "
                f"{', '.join(cut.written) or 'nothing'} written, {', '.join(cut.cut)} not, "
                f"in {args.out}",
                file=sys.stderr,
            )
            return 130
        if args.save_runs:
            if not _histories_written(args, runs):
                _print_comparison(args, sc, plan, runs, files, said)
                return 1
            files = {**files, "runs": Path(args.save_runs)}
        _print_comparison(args, sc, plan, runs, files, said)
        if guard.requested:  # it came after the last piece that could be left out
            print(
                "Ctrl-C came as the last piece was being written: nothing was cut short, "
                "the comparison is complete",
                file=sys.stderr,
            )
    return 0


def _histories_written(args: argparse.Namespace, runs) -> bool:
    """Write the runs' time histories to ``--save-runs``; False (said) if they do not fit."""
    from scenarios.experiments.run_histories import write_histories

    try:
        write_histories(runs, args.save_runs)
    except OSError as exc:
        print(f"truck-suspension: error: {cannot_write(exc, '--save-runs')}", file=sys.stderr)
        return False
    return True


def _option_notes(args: argparse.Namespace) -> list[str]:
    """One line for every option given that does nothing in the chosen mode."""
    if args.ideal and args.seed != 0:
        return [
            f"--seed {args.seed} does nothing with --ideal: it seeds the sensor and preview "
            "noise, and the ideal loop has neither (a random road's own seed is the "
            "scenario's road seed)"
        ]
    return []


def _conditions(args: argparse.Namespace, scenario):
    """The loop's conditions: the mode, the scenario's [conditions], then the options'."""
    from scenarios.loop import IDEAL, REALISTIC

    return options_over(args, scenario.conditions_for(IDEAL if args.ideal else REALISTIC))


def options_over(args: argparse.Namespace, base):
    """``base`` conditions with the realism options of ``args``; a bad value names its option."""
    from scenarios.cli.condition_options import condition_settings
    from scenarios.loop.settings import apply_settings

    chosen = condition_settings(args)
    try:
        return apply_settings(base, chosen)
    except ValueError as exc:
        flag = next((n for n in chosen if str(exc).startswith(n)), None)
        where = f"{_option_of(flag)}: " if flag else ""
        raise ValueError(f"{where}{exc}") from None


def _option_of(setting: str) -> str:
    """The command-line option that gives ``setting``."""
    head, _, parameter = setting.partition(".")
    if head == "plant" and parameter != "payload":
        return f"--plant-error {parameter}"
    return "--" + setting.replace(".", "-").replace("_", "-")


def _plan(args: argparse.Namespace):
    """The scenario and the run plan of ``compare``'s arguments."""
    from scenarios.experiments.run_plan import PlanError, check_conditions
    from scenarios.experiments.scenario_file import load_scenario

    sc = load_scenario(args.scenario)
    names = None
    if args.controllers is not None:
        from scenarios.experiments.design_files import command_line_names

        items = _names(args.controllers, "--controllers")
        try:  # a design file stands for its designs
            names = command_line_names(items)
        except ValueError as exc:
            raise ValueError(f"--controllers: {exc}") from None
    if args.speed and not args.road:
        raise ValueError("--speed needs --road (a scenario fixes its own speed)")
    road = _road(args) if args.road else None
    try:
        plan = sc.plan(
            road=road,
            controllers=names,
            duration=args.t_end,
            sample_time=args.sample_time,
            force_limit=args.force_limit,
            travel_limit=args.travel_limit,
            label=f"--road {args.road}" if args.road else None,
        )
        effort = None if args.equal_effort is None else 1e3 * args.equal_effort
        check_conditions(plan, _conditions(args, sc), effort)
    except PlanError as exc:
        raise ValueError(f"{PLAN_FLAGS.get(exc.parameter, exc.parameter)}: {exc}") from None
    return sc, plan


def _print_comparison(
    args: argparse.Namespace, sc, plan, runs, files, said: list[str] = ()
) -> None:
    """The table and its notes (or ``--json``); ``said``: the warnings the runs gave."""
    from scenarios.experiments.compare import table, to_records, warnings_for

    notes = _option_notes(args) + list(said) + warnings_for(runs)
    if args.equal_effort is not None:
        from controllers import get_design

        fixed = [n for n in runs if n != "passive" and not get_design(n).has_effort_weight]
        if fixed:
            notes.append(
                f"--equal-effort: {', '.join(fixed)} ran at their own effort (no effort "
                "weight to tune)"
            )
    if args.json:
        print(
            json.dumps(
                {
                    "scenario": None if args.road else sc.name,
                    "road": plan.road.describe(),
                    "t_end": plan.duration,
                    "runs": to_records(runs),
                    "warnings": notes,
                    "files": {k: str(v) for k, v in files.items()},
                },
                indent=2,
            )
        )
        return
    print(f"{plan.title} (first {plan.skip:g} s left out of the scores)")
    print(table(runs, "passive" if "passive" in runs else None))
    for line in notes:
        print(f"warning: {line}")
    if files:
        print("report: " + ", ".join(str(p) for p in files.values()))


def scenarios(args: argparse.Namespace) -> int:
    from scenarios.experiments.scenario_file import available, load_scenario

    for name in available():
        print(f"{name:<12} {load_scenario(name).description}")
    return 0


def paper(args: argparse.Namespace) -> int:
    from scenarios.experiments.paper import main as paper_main

    if args.plot:
        check_plot_file(args.plot, "--plot")
    return paper_main(plot=args.plot, json_output=args.json)


def _export(args: argparse.Namespace, build) -> int:
    """Build an export of the truck (codegen, fmu); a C compiler's failure is one line, status 1."""
    from suspension.codegen import CompilationFailed, CompilerNotFound

    try:
        with _flagged("--actuators"):
            actuators = _names(args.actuators, "--actuators")
            model = TruckModel(actuators=actuators, tyre_contact=args.tyre_contact)
        made = build(model)
    except (CompilerNotFound, CompilationFailed) as exc:
        print(f"truck-suspension: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(made.record(), indent=2) if args.json else "\n".join(made.lines()))
    return 0


def codegen(args: argparse.Namespace) -> int:
    from suspension.codegen import generate_c
    from suspension.codegen.c_model import C_FILES, check_target_folder

    check_target_folder(args.dir, C_FILES, True, "DIR")
    road = _road(args)
    options = {"overwrite": True, "compile_driver": args.compile}
    return _export(args, lambda model: generate_c(args.dir, model, road, **options))


def fmu(args: argparse.Namespace) -> int:
    from suspension.codegen import build_fmu
    from suspension.codegen.fmu import check_fmu_path

    check_fmu_path(args.file, True, "FILE.fmu")
    return _export(args, lambda model: build_fmu(args.file, model, overwrite=True))
