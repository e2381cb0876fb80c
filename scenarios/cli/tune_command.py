"""The ``truck-suspension tune`` command: tune a controller's weights, report held-out seeds."""

from __future__ import annotations

import argparse
import json
import sys

from scenarios.cli.argument_types import integer_at_least
from scenarios.tune.spec import load_tune
from scenarios.tune.tuner import plot_history, tune
from suspension.output_files import cannot_write, check_output_file, check_output_folder, whole_file


def add_parser(sub) -> None:
    """Add the ``tune`` command to the command line's sub-parsers."""
    tu = sub.add_parser(
        "tune", help="search a controller's weights (Optuna TPE) under ride constraints"
    )
    tu.add_argument("tune", help="a shipped tune (e.g. lqr-iso-c) or a .toml file")
    tu.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="folder for tuned.toml, history.json, history.png (default tune-<name>)",
    )
    tu.add_argument(
        "--trials", type=integer_at_least(1), default=None, help="override the file's trials"
    )
    tu.add_argument("--json", action="store_true", help="print one JSON object")
    tu.set_defaults(func=run)


def _line(name: str, m: dict) -> str:
    return (
        f"{name:8s} a_w {m['a_w']:.4f}  tyre rms R/F {m['tyre_load_rms_rear']:.3f}/"
        f"{m['tyre_load_rms_front']:.3f}  travel {1000 * m['travel_peak']:.0f} mm  "
        f"force rms {m['force_rms'] / 1000:.2f} kN  lift-off {'yes' if m['lift_off'] else 'no'}"
        f"  {'feasible' if m['feasible'] else 'VIOLATES'}"
        + (
            ""
            if "holds_elsewhere" not in m
            else f", {'holds' if m['holds_elsewhere'] else 'VIOLATES'} on also_hold_on"
        )
    )


def run(args: argparse.Namespace) -> int:
    spec = load_tune(args.tune)
    if args.trials is not None:
        spec.trials = args.trials
    # every file it will write checked before the first trial, not after the last
    out = check_output_folder(args.out if args.out is not None else f"tune-{spec.name}", "--out")
    out.mkdir(parents=True, exist_ok=True)
    for name in ("tuned.toml", "history.json", "history.png"):
        check_output_file(out / name, "--out")
    rows: list[dict] = []
    unwritten: list[str] = []

    def finished(row: dict) -> None:
        # each trial kept as it finishes: an interrupted tune leaves its history
        rows.append(row)
        history = {"history": rows, "held_out": None, "complete": False}
        if not _written(out / "history.json", json.dumps(history, default=str), unwritten):
            if len(unwritten) == 1:  # said once; the trials go on, printed as they finish
                print(f"truck-suspension: warning: {unwritten[0]}; tuning on", file=sys.stderr)
        if not args.json:
            flag = "" if row["feasible"] else " (violates)"
            print(f"trial {row['trial']}: a_w {row['a_w']:.4f}{flag}")

    result = tune(spec, progress=finished)
    unwritten.clear()
    if result.weights is not None:  # no design file at all rather than one of a comment
        _written(out / "tuned.toml", result.toml(), unwritten)
    history = {"history": result.history, "held_out": result.held_out, "complete": True}
    _written(out / "history.json", json.dumps(history, default=str), unwritten)
    try:
        plot_history(result, out / "history.png")
    except OSError as exc:
        unwritten.append(cannot_write(exc))
    if unwritten:  # the result on screen, then what could not be kept
        print(result.toml())
        for line in unwritten:
            print(f"truck-suspension: error: {line}", file=sys.stderr)
        return 1
    if result.weights is None:
        # nothing tuned is a failed tune: a script must not carry on with a design file
        (out / "tuned.toml").unlink(missing_ok=True)
        print(
            f"truck-suspension: error: tune {spec.name}: none of the {len(result.history)} "
            "trials met the constraints, so nothing was tuned (history.json, history.png "
            "show how far each was; widen the search ranges or relax the constraints)",
            file=sys.stderr,
        )
        return 1
    if args.json:
        print(json.dumps({"tune": spec.name, "toml": result.toml(), "held_out": result.held_out}))
        return 0
    print(result.toml())
    print(f"held-out seeds {list(spec.test_seeds)}:")
    for name, metrics in result.held_out.items():
        print(_line(name, metrics))
    print(f"written: {out / 'tuned.toml'}, {out / 'history.json'}, {out / 'history.png'}")
    return 0


def _written(path, text: str, unwritten: list[str]) -> bool:
    """Write ``text`` to ``path`` whole (or leave the older file); False, with the reason
    appended to ``unwritten``, if it cannot be written."""
    try:
        with whole_file(path) as partial:
            partial.write_text(text, encoding="utf-8")
    except OSError as exc:
        unwritten.append(cannot_write(exc))
        return False
    return True
