"""The ``truck-suspension frequency`` command: closed-loop frequency responses of designs."""

from __future__ import annotations

import argparse
import json

from scenarios.cli.argument_types import integer_at_least, positive_number
from scenarios.cli.condition_options import add_condition_options
from scenarios.cli.warning_lines import said_warnings
from suspension import defaults
from suspension.output_files import check_output_folder

DEFAULT_CONTROLLERS = "lqr,lqg,hinf,lq-preview,mpc"
FILES = ("frequency.png", "frequency_phase.png", "force_response.png", "frequency.csv")


def add_parser(sub) -> None:
    """Add the ``frequency`` command to the command line's sub-parsers."""
    fr = sub.add_parser(
        "frequency",
        help="closed-loop frequency responses: road and actuator forces to W_k seat "
        "acceleration, travel and tyre load, linear and measured on the nonlinear truck",
    )
    fr.add_argument(
        "--controllers",
        default=DEFAULT_CONTROLLERS,
        help=f"comma separated designs, yours by module:attribute (default {DEFAULT_CONTROLLERS}; "
        "passive is always drawn)",
    )
    fr.add_argument(
        "--out",
        metavar="DIR",
        default="frequency",
        help="folder for frequency.png, frequency_phase.png, force_response.png, "
        "frequency.csv (default frequency)",
    )
    fr.add_argument(
        "--amplitude",
        metavar="MM",
        type=positive_number,
        default=0.2,
        help="road height of each line of the multisine, mm (default 0.2: small, so that the "
        "truck and the actuators' rate limit stay linear)",
    )
    fr.add_argument(
        "--force-amplitude",
        metavar="N",
        type=positive_number,
        default=100.0,
        help="force of each line at an actuator, N (both routes; default 100)",
    )
    fr.add_argument("--speed", type=positive_number, default=20.0, help="m/s (default 20)")
    fr.add_argument(
        "--lines",
        type=integer_at_least(2),
        default=40,
        help="about how many lines between --f-min and --f-max (odd multiples of 0.25 Hz; "
        "default 40)",
    )
    fr.add_argument(
        "--f-min", type=positive_number, default=0.75, help="lowest line, Hz (default 0.75)"
    )
    fr.add_argument(
        "--f-max",
        type=positive_number,
        default=20.0,
        help="highest line, Hz (default 20, at most 50)",
    )
    fr.add_argument(
        "--no-measured",
        action="store_true",
        help="the linearised truck only (no runs on the nonlinear loop)",
    )
    fr.add_argument("--ideal", action="store_true", help="the ideal loop (default realistic)")
    fr.add_argument("--json", action="store_true", help="print one JSON object")
    add_condition_options(fr)
    fr.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scenarios.cli.commands import _names, options_over
    from scenarios.experiments import frequency as fq
    from scenarios.experiments.design_files import command_line_names
    from scenarios.experiments.frequency_plot import (
        plot_force_responses,
        plot_road_phases,
        plot_road_responses,
    )
    from scenarios.loop import IDEAL, REALISTIC
    from suspension.tables import Table, write_records_csv

    items = _names(args.controllers, "--controllers")
    try:
        from controllers.design_sources import find_design

        names = [find_design(n).name for n in command_line_names(items)]
    except ValueError as exc:
        raise ValueError(f"--controllers: {exc}") from None
    if args.f_max <= args.f_min:
        raise ValueError(f"--f-max must be above --f-min = {args.f_min:g} Hz, got {args.f_max:g}")
    try:
        lines = fq.default_lines(args.f_min, args.f_max, args.lines)
    except ValueError as exc:
        flags = {"f_min": "--f-min", "f_max": "--f-max", "n": "--lines"}
        flag = flags.get(str(exc).split()[0], "--f-min/--f-max")
        raise ValueError(f"{flag}: {exc}") from None
    if args.speed > defaults.MAX_SPEED:
        raise ValueError(f"--speed must be in (0, {defaults.MAX_SPEED:g}] m/s, got {args.speed:g}")
    conditions = options_over(args, IDEAL if args.ideal else REALISTIC)
    out = check_output_folder(args.out, "--out")
    with said_warnings() as said:  # in the notes (and --json), each once
        # with --no-measured a design without a linear law draws nothing: a note below
        drawn = [n for n in names if not args.no_measured or find_design(n).linear]
        responses = fq.frequency_analysis(
            drawn,
            lines,
            amplitude=args.amplitude * 1e-3,
            force_amplitude=args.force_amplitude,
            speed=args.speed,
            conditions=conditions,
            measured=not args.no_measured,
            progress=not args.json,
        )
    out.mkdir(parents=True, exist_ok=True)
    records = [row for r in responses for row in r.records()]
    # f_hz -> f_Hz: the header names its unit as every CSV does (suspension.tables); the
    # magnitude is in the unit its row names (road -> output, or force -> output)
    write_records_csv(records, out / "frequency.csv", display=True)
    plot_road_responses(responses, out / "frequency.png")
    plot_road_phases(responses, out / "frequency_phase.png")
    plot_force_responses(responses, out / "force_response.png")
    agree = fq.agreement(responses, min(15.0, args.f_max + 1e-9))
    summary = _summary(responses, agree)
    shown = {r.controller for r in responses}
    notes = [
        f"{n}: no response drawn — it is no linear law, and --no-measured asks for the "
        "linearised truck only"
        for n in names
        if n not in shown
    ]
    files = [str(out / f) for f in FILES]
    if args.json:
        body = {"controllers": summary, "notes": notes, "warnings": said, "files": files}
        print(json.dumps(body, indent=2))
        return 0
    table = Table(
        [
            "controller",
            "routes",
            "seat peak per m",
            "at Hz",
            "travel R peak m/m",
            "tyre R peak kN/m",
            f"measured vs linear < {min(15.0, args.f_max):g} Hz",
        ],
        align_first_left=True,
    )
    for row in summary:
        dev = row["measured_vs_linear"]
        table.add(
            [
                row["controller"],
                row["routes"],
                f"{row['seat_peak']:.1f}",
                f"{row['seat_peak_hz']:g}",
                f"{row['travel_rear_peak']:.2f}",
                f"{row['tyre_rear_peak'] / 1e3:.0f}",
                "—" if dev is None else f"{100 * dev:.2f} %",
            ]
        )
    print(
        f"closed-loop responses, {lines.size} lines {lines.min():g}–{lines.max():g} Hz, "
        f"{args.amplitude:g} mm each at {args.speed:g} m/s ({conditions.mode} loop"
        + (", quiet sensors)" if conditions.sensors is not None else ")")
    )
    print(table.text())
    for line in notes:
        print(f"note: {line}")
    for line in said:
        print(f"warning: {line}")
    print(f"written: {', '.join(files)}")
    return 0


def _summary(responses, agree: dict[str, float]) -> list[dict]:
    """Per controller: its routes, its peaks (measured where there is no linear one)."""
    out = {}
    for r in responses:
        if r.input != "road":
            continue
        row = out.setdefault(r.controller, {"controller": r.controller, "routes": []})
        row["routes"].append(r.route)
        if r.route == "linear" or "seat_peak" not in row:
            seat = r.magnitude("seat_acc_wk")
            row.update(
                seat_peak=float(seat.max()),
                seat_peak_hz=float(r.frequencies[seat.argmax()]),
                travel_rear_peak=float(r.magnitude("travel_rear").max()),
                tyre_rear_peak=float(r.magnitude("tyre_load_rear").max()),
            )
    for row in out.values():
        row["routes"] = "+".join(row["routes"])
        row["measured_vs_linear"] = agree.get(row["controller"])
    return list(out.values())
