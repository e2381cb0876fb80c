"""The ``truck-suspension export-controller`` command: a designed controller as .mat and C."""

from __future__ import annotations

import argparse
import json

from scenarios.cli.condition_options import add_condition_options


def add_parser(sub) -> None:
    """Add the ``export-controller`` command to the command line's sub-parsers."""
    ex = sub.add_parser(
        "export-controller",
        help="a designed linear controller (LQR/LQG, H-infinity, skyhook, yours) as a "
        "discrete state space in .mat and as C; an MPC's compiled RTI step as C",
    )
    ex.add_argument("controller", help="the design, by name or module:attribute")
    ex.add_argument(
        "--mat", metavar="FILE.mat", default=None, help="the .mat file to write (replaced)"
    )
    ex.add_argument(
        "--c", metavar="DIR", default=None, help="folder for <name>.h and <name>.c (replaced)"
    )
    ex.add_argument(
        "--scenario",
        default="iso-c-20",
        help="the scenario whose road the design's road model takes its speed from "
        "(default iso-c-20)",
    )
    ex.add_argument("--ideal", action="store_true", help="design for the ideal loop")
    ex.add_argument("--json", action="store_true", help="print one JSON object")
    add_condition_options(ex)
    ex.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from controllers import make_controller
    from controllers.design_sources import find_design
    from controllers.export import export_controller_c, export_controller_mat, linear_law
    from scenarios.cli.commands import _conditions
    from scenarios.experiments.scenario_file import load_scenario
    from suspension import TruckModel
    from suspension.output_files import check_output_file, check_output_folder

    if args.mat is None and args.c is None:
        raise ValueError("give --mat FILE.mat, --c DIR or both: where the controller goes")
    if args.mat is not None:
        check_output_file(args.mat, "--mat", suffix=".mat")
    if args.c is not None:
        check_output_folder(args.c, "--c")
    from scenarios.experiments.design_files import command_line_names

    scenario = load_scenario(args.scenario)  # its [[controllers.design]] tables too
    try:
        names = command_line_names([args.controller])  # a design file: its design
        if len(names) != 1:
            raise ValueError(f"{args.controller} holds {len(names)} designs {names}: name one")
        design = find_design(names[0])
    except ValueError as exc:
        raise ValueError(f"controller: {exc}") from None
    if not design.linear and args.mat is not None:  # said before an MPC is built
        raise ValueError(
            f"--mat: controller {design.name!r} is no linear law: there is no state space to "
            "export (linear designs: lqr, lqg, hinf, skyhook and their payload variants, or "
            "yours: a Controller subclass with linear_law = True and a linear_form(), or a "
            "build registered with linear=True; an MPC's RTI step goes out as C with --c)"
        )
    name = design.name
    conditions = _conditions(args, scenario)
    model = TruckModel(actuators=scenario.actuators)
    controller = make_controller(name, model, scenario.road, conditions=conditions)
    if not design.linear:
        return _mpc_step(args, controller)
    law = linear_law(controller)
    files = []
    if args.mat is not None:
        files.append(str(export_controller_mat(controller, args.mat)))
    if args.c is not None:
        header = export_controller_c(controller, args.c)
        files += [str(header), str(header.with_suffix(".c"))]
    if args.json:
        record = {
            "controller": name,
            "sample_time": controller.sample_time,
            "states": int(law.A.shape[0]),
            "measurements": list(law.measurements),
            "files": files,
        }
        print(json.dumps(record, indent=2))
        return 0
    print(
        f"{name}: a discrete law, {law.A.shape[0]} states, {len(law.measurements)} "
        f"measurements ({', '.join(law.measurements)}), Ts = {controller.sample_time:g} s, "
        f"designed for the {conditions.mode} loop"
    )
    print(f"written: {', '.join(files)}")
    return 0


def _mpc_step(args: argparse.Namespace, controller) -> int:
    """An MPC's compiled RTI step as C (``--c``), or why a nonlinear design cannot go."""
    from controllers.mpc import MPC
    from controllers.mpc.step_export import FILES, export_mpc_step

    if not isinstance(controller, MPC):
        raise ValueError(
            f"controller {controller.name!r} is no linear law and no MPC: nothing to export"
        )
    layout = export_mpc_step(controller, args.c)
    files = [str(layout.parent / f) for f in FILES]
    if args.json:
        print(json.dumps({"controller": controller.name, "files": files}, indent=2))
        return 0
    print(
        f"{controller.name}: its RTI step as C (HPIPM), the interface in {layout.name}, "
        "the build command in BUILD.txt"
    )
    print(f"written: {', '.join(files)}")
    return 0
