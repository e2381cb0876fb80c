"""The ``truck-suspension`` command line."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from suspension import FORMULATIONS, SimulationError, TruckModel, simulate
from suspension.model import ELEMENTS

from .roads import make_road


def _equilibrium(args: argparse.Namespace) -> int:
    model = TruckModel()
    eq = model.equilibrium
    if args.json:
        print(json.dumps({"lambda": eq.lam, "rest_forces": eq.rest_forces, "Feq": eq.Feq,
                          "max_residual": float(abs(eq.residual).max())}, indent=2))
        return 0
    print("Static equilibrium of the truck (p = 0, u = 0), solved from the linear system")
    print(f"{'element':>8} {'F at rest [N]':>16} {'Feq [N]':>16}")
    for e in ELEMENTS:
        print(f"{e:>8} {eq.rest_forces[e]:16.4f} {eq.Feq[e]:16.4f}")
    print(f"{'lambda':>8} {eq.lam:16.4f}")
    print(f"max |residual| of the 11 equations: {abs(eq.residual).max():.2e} N")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    model = TruckModel()
    road = make_road(args.road, args.speed)
    try:
        result = simulate(model, road, args.t_end, args.formulation, dt_out=args.dt,
                          rtol=args.rtol, atol=args.atol)
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    st = result.stats
    summary = result.ride_summary()
    if args.save:
        result.to_csv(args.save)
    if args.plot:
        result.plot(args.plot)
    if args.json:
        print(json.dumps({
            "formulation": result.formulation, "road": road.describe(), "speed": road.speed,
            "t_end": args.t_end, "steps": st.steps, "rhs_evals": st.rhs_evals,
            "jac_evals": st.jac_evals, "error_test_failures": st.error_test_failures,
            "max_constraint_residual": result.max_constraint_residual,
            "max_velocity_constraint_residual": float(abs(result.Gv).max()),
            "wall_s": st.wall_s, "setup_s": st.setup_s,
            "lambda_equilibrium": model.equilibrium.lam, **summary,
            "csv": args.save, "plot": args.plot}, indent=2))
        return 0
    print(f"road: {road.describe()}")
    print(f"formulation: {FORMULATIONS[result.formulation].description}, "
          f"t = 0..{args.t_end:g} s, rtol {args.rtol:g}, atol {args.atol:g}")
    print(f"integrator: {st.steps} steps, {st.rhs_evals} residual evaluations, "
          f"{st.jac_evals} Jacobian evaluations, {st.error_test_failures} error-test "
          f"failures, {st.wall_s * 1e3:.1f} ms (+{st.setup_s * 1e3:.1f} ms setup)")
    print(f"constraints: max |g| = {result.max_constraint_residual:.2e} m, "
          f"max |G v| = {abs(result.Gv).max():.2e} m/s")
    print("ride:")
    print(f"  seat acceleration   peak {summary['seat_acc_peak']:.4f} m/s², "
          f"RMS {summary['seat_acc_rms']:.4f} m/s²")
    print(f"  dynamic tyre load   peak rear {summary['tyre_load_dyn_peak_rear'] / 1e3:.3f} kN, "
          f"front {summary['tyre_load_dyn_peak_front'] / 1e3:.3f} kN")
    if args.save:
        print(f"time histories: {args.save}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _linearize(args: argparse.Namespace) -> int:
    from suspension.export import export_mat
    from suspension.linear import linearize

    model = TruckModel(actuators=_names(args.actuators))
    sys = linearize(model, outputs=_names(args.outputs))
    export_mat(args.mat, sys, model)
    if args.json:
        print(json.dumps({"mat": args.mat, "states": sys.nstates, "inputs": sys.input_labels,
                          "outputs": sys.output_labels, "actuators": list(model.actuators)},
                         indent=2))
    else:
        print(f"linear model: {sys.nstates} states, inputs {', '.join(sys.input_labels)}; "
              f"outputs {', '.join(sys.output_labels)}")
        print(f"written: {args.mat}  (MATLAB/Octave: load {Path(args.mat).name}; "
              "sys = ss(A, B, C, D))")
    return 0


def _modes(args: argparse.Namespace) -> int:
    from suspension.linear import modes, modes_table, plot_modes

    mode_list = modes(TruckModel())
    if args.plot:
        plot_modes(mode_list, args.plot)
    if args.json:
        print(json.dumps([{"frequency_hz": m.frequency_hz, "damping": m.damping,
                           "body": m.body, "oscillatory": bool(m.oscillatory),
                           "eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag],
                           "shape": [float(abs(c)) for c in m.shape]} for m in mode_list],
                         indent=2))
        return 0
    print(modes_table(mode_list))
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from controllers import CONTROLLERS

    from .compare import compare, table, to_records
    from .report import write_report
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    names = _names(args.controllers) if args.controllers else list(sc.controllers)
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown or not names:
        raise ValueError(f"--controllers must name some of {', '.join(CONTROLLERS)}, "
                         f"got {args.controllers!r}")
    if args.speed and not args.road:
        raise ValueError("--speed needs --road (a scenario fixes its own speed)")
    road = make_road(args.road, args.speed) if args.road else sc.road
    t_end = args.t_end or sc.duration
    skip = min(sc.skip, 0.2 * t_end)
    model = TruckModel(actuators=sc.actuators)
    try:
        runs = compare(road, names, t_end, model=model, sample_time=args.sample_time
                       or sc.sample_time, force_limit=args.force_limit or sc.force_limit,
                       travel_limit=args.travel_limit or sc.travel_limit, skip=skip,
                       formulation=sc.formulation, progress=not args.json)
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    label = f"--road {args.road}" if args.road else f"scenario {sc.name}"
    title = f"{label}: {road.describe()}, {t_end:g} s"
    files = write_report(runs, args.out, title) if args.out else {}
    if args.json:
        print(json.dumps({"scenario": None if args.road else sc.name,
                          "road": road.describe(), "t_end": t_end,
                          "runs": to_records(runs),
                          "files": {k: str(v) for k, v in files.items()}}, indent=2))
        return 0
    print(f"{label}: {road.describe()}, {t_end:g} s (first {skip:g} s left out of the scores)")
    print(table(runs, "passive" if "passive" in runs else None))
    if files:
        print("report: " + ", ".join(str(p) for p in files.values()))
    return 0


def _scenarios(args: argparse.Namespace) -> int:
    from .scenario import available, load_scenario

    for name in available():
        print(f"{name:<12} {load_scenario(name).description}")
    return 0


def _paper(args: argparse.Namespace) -> int:
    from .paper_study import main as paper_main
    return paper_main(plot=args.plot, json_output=args.json)


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="truck-suspension",
        description="The nonlinear truck of Simeon et al. (1994): simulate it and design "
                    "its active suspension.")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run the truck over a road (default: the paper road, "
                                          "20 s)")
    sim.add_argument("--road", default="paper",
                     help="paper | iso:A..iso:H | bump | pothole | flat (default: paper)")
    sim.add_argument("--speed", type=_positive, default=None,
                     help="forward speed in m/s (default: 30 for the paper road, else 20)")
    sim.add_argument("--t-end", type=_positive, default=20.0, help="duration in s (default 20)")
    sim.add_argument("--formulation", choices=sorted(FORMULATIONS), default="ggl",
                     help="index3 | index1 | ggl (stabilised index 2, default) | state-space")
    sim.add_argument("--rtol", type=_positive, default=1e-4, help="relative tolerance (1e-4)")
    sim.add_argument("--atol", type=_positive, default=1e-5, help="absolute tolerance (1e-5)")
    sim.add_argument("--dt", type=_positive, default=0.01, help="output interval in s (0.01)")
    sim.add_argument("--save", metavar="FILE", help="write the time histories as CSV")
    sim.add_argument("--plot", metavar="FILE", default="truck-simulation.png",
                     help="PNG of road, seat and tyre loads (default truck-simulation.png; "
                          "'' for none)")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(func=_simulate)

    eq = sub.add_parser("equilibrium", help="the static equilibrium: λ and every element force")
    eq.add_argument("--json", action="store_true", help="print one JSON object")
    eq.set_defaults(func=_equilibrium)

    lin = sub.add_parser("linearize", help="linearise at rest and write the matrices as .mat")
    lin.add_argument("--mat", metavar="FILE", default="truck_linear.mat",
                     help="output file (default truck_linear.mat)")
    lin.add_argument("--actuators", default="13,23",
                     help="force elements with actuators, comma separated (default 13,23)")
    lin.add_argument("--outputs", default="seat_acc,cabin_acc,chassis_acc,chassis_pitch_acc,"
                                          "x13,x23,tyre_force_rear,tyre_force_front",
                     help="output signals, comma separated (see suspension.signals)")
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    lin.set_defaults(func=_linearize)

    mod = sub.add_parser("modes", help="natural frequencies, damping and mode shapes")
    mod.add_argument("--plot", metavar="FILE", default="", help="PNG of the modes")
    mod.add_argument("--json", action="store_true", help="print JSON")
    mod.set_defaults(func=_modes)

    cmp_ = sub.add_parser("compare", help="closed-loop comparison of controllers on the "
                                         "nonlinear truck")
    cmp_.add_argument("--scenario", default="iso-c-20",
                      help="a shipped scenario (see 'truck-suspension scenarios') or a .toml "
                           "file (default iso-c-20); the options below override it")
    cmp_.add_argument("--road", default=None, help="as for simulate, e.g. iso:C, paper, bump")
    cmp_.add_argument("--speed", type=_positive, default=None,
                      help="m/s, with --road (default 20; paper 30)")
    cmp_.add_argument("--t-end", type=_positive, default=None, help="duration in s")
    cmp_.add_argument("--controllers", default=None,
                      help="comma separated: passive, skyhook, lqr, lqg, hinf, mpc, "
                           "mpc-no-preview (default: the scenario's)")
    cmp_.add_argument("--sample-time", type=_positive, default=None,
                      help="controller sample time in s (default per design: MPC 0.02, "
                           "others 0.01)")
    cmp_.add_argument("--force-limit", type=_positive, default=None,
                      help="actuator saturation in N (scenario default 30000)")
    cmp_.add_argument("--travel-limit", type=_positive, default=None,
                      help="suspension travel limit in m (scenario default 0.1)")
    cmp_.add_argument("--out", metavar="DIR", default="report",
                      help="report folder: scorecard.csv, scorecard.md, comparison.png, "
                           "scorecard.png (default report; '' for none)")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    cmp_.set_defaults(func=_compare)

    scn = sub.add_parser("scenarios", help="list the shipped scenarios")
    scn.set_defaults(func=_scenarios)

    pap = sub.add_parser("paper", help="reproduce the paper's numerical findings")
    pap.add_argument("--plot", metavar="FILE", default="truck-paper-findings.png",
                     help="PNG of the findings ('' for none)")
    pap.add_argument("--json", action="store_true", help="print one JSON object")
    pap.set_defaults(func=_paper)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``truck-suspension``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        parser.exit(2, f"truck-suspension: error: {exc}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
