"""The ``truck-suspension`` command line."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from controllers import design_names
from scenarios.cli import commands
from scenarios.cli.argument_types import integer_at_least, positive_number
from scenarios.cli.condition_options import add_condition_options
from scenarios.experiments.scenario_file import DEFAULT_SCENARIO
from suspension import ENGINES, FORMULATIONS, SimulationError, __version__, defaults
from suspension.hardware.conditions import REALISTIC_SAMPLE_TIME
from suspension.output_files import cannot_write
from suspension.truck.model import TYRE_CONTACTS


def _tolerance(text: str) -> float:
    value = positive_number(text)
    if value >= MAX_TOLERANCE:
        raise argparse.ArgumentTypeError(f"must be below {MAX_TOLERANCE:g}, got {text}")
    return value


#: Tolerances at or above this are refused (the integrator's own bound).
MAX_TOLERANCE = 1e3

#: The file ``linearize`` writes unless told another.
LINEAR_MAT = "truck_linear.mat"

#: The rules every command keeps with the files it writes (the main --help's epilog).
OUTPUT_RULES = """\
output files, the same for every command:
  a command replaces the files it writes (each named in its --help) and no other
  file; an output folder (--out) is created if missing, while a file's folder
  must exist; an output that cannot be written is refused before anything is
  computed; `study` resumes from the runs
  its folder already holds instead of running them again.
exit codes: 0 done, 1 a run or a write failed, 2 bad input, 130 interrupted.
"""


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose bad-input error is one line: the usage block (29 lines
    for ``compare``) buried the error under it; ``--help`` still shows it."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="truck-suspension",
        description="The nonlinear truck of Simeon et al. (1994): simulate it and design "
        "its active suspension.",
        epilog=OUTPUT_RULES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"truck-suspension {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser(
        "simulate", help="run the truck over a road (default: the paper road, 20 s)"
    )
    sim.add_argument(
        "--road",
        default="paper",
        help="paper | iso:A..iso:H | bump | pothole | flat (default: paper)",
    )
    sim.add_argument(
        "--speed",
        type=positive_number,
        default=None,
        help="forward speed in m/s (default: 30 for the paper road, else 20)",
    )
    sim.add_argument(
        "--t-end", type=positive_number, default=20.0, help="duration in s (default 20)"
    )
    sim.add_argument(
        "--formulation",
        choices=sorted(FORMULATIONS),
        default="ggl",
        help="index3 | index1 | ggl (stabilised index 2, default) | state-space",
    )
    sim.add_argument("--rtol", type=_tolerance, default=1e-4, help="relative tolerance (1e-4)")
    sim.add_argument("--atol", type=_tolerance, default=1e-5, help="absolute tolerance (1e-5)")
    sim.add_argument(
        "--dt",
        type=positive_number,
        default=defaults.OUTPUT_INTERVAL,
        help=f"output interval in s ({defaults.OUTPUT_INTERVAL:g})",
    )
    sim.add_argument(
        "--save", metavar="FILE", help="write the time histories as CSV (replaced if it exists)"
    )
    sim.add_argument(
        "--plot",
        metavar="FILE",
        default="truck-simulation.png",
        help="PNG of road, seat and tyre loads (default truck-simulation.png; '' for none; "
        "replaced if it exists)",
    )
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(func=commands.simulate_command)

    eq = sub.add_parser("equilibrium", help="the static equilibrium: λ and every element force")
    eq.add_argument("--json", action="store_true", help="print one JSON object")
    eq.set_defaults(func=commands.equilibrium)

    lin = sub.add_parser("linearize", help="linearise at rest and write the matrices as .mat")
    lin.add_argument(
        "--mat",
        metavar="FILE",
        nargs="?",
        const=LINEAR_MAT,
        default=LINEAR_MAT,
        help=f"the .mat file to write (default, and --mat alone: {LINEAR_MAT}; "
        "replaced if it exists)",
    )
    lin.add_argument(
        "--actuators",
        default="13,23",
        help="force elements with actuators, comma separated (default 13,23)",
    )
    lin.add_argument(
        "--outputs",
        default="seat_acc,cabin_acc,chassis_acc,chassis_pitch_acc,"
        "x13,x23,tyre_force_rear,tyre_force_front",
        help="output signals, comma separated (see suspension.truck.signals)",
    )
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    lin.set_defaults(func=commands.linearize)

    mod = sub.add_parser("modes", help="natural frequencies, damping and mode shapes")
    mod.add_argument(
        "--plot", metavar="FILE", default="", help="PNG of the modes (replaced if it exists)"
    )
    mod.add_argument("--json", action="store_true", help="print JSON")
    mod.set_defaults(func=commands.modes)

    cmp_ = sub.add_parser(
        "compare", help="closed-loop comparison of controllers on the nonlinear truck"
    )
    cmp_.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        help="a shipped scenario (see 'truck-suspension scenarios') or a .toml "
        "file (default iso-c-20); the options below override it",
    )
    cmp_.add_argument("--road", default=None, help="as for simulate, e.g. iso:C, paper, bump")
    cmp_.add_argument(
        "--speed",
        type=positive_number,
        default=None,
        help="m/s, with --road (default 20; paper 30)",
    )
    cmp_.add_argument("--t-end", type=positive_number, default=None, help="duration in s")
    cmp_.add_argument(
        "--controllers",
        default=None,
        help=f"comma separated, from: {', '.join(design_names())}; a design of yours as "
        "module:attribute (or name=module:attribute), a design file such as a tune's "
        "tuned.toml (default: the scenario's)",
    )
    cmp_.add_argument(
        "--sample-time",
        type=positive_number,
        default=None,
        help="controller sample time in s, a multiple of the "
        f"{defaults.CLOSED_LOOP_OUTPUT_INTERVAL * 1e3:g} ms output interval and, in the "
        "realistic loop, longer than its latency (default: every controller "
        f"{REALISTIC_SAMPLE_TIME:g}; with --ideal each design's own: MPC "
        f"{defaults.MPC_SAMPLE_TIME:g}, others {defaults.SAMPLE_TIME:g})",
    )
    cmp_.add_argument(
        "--force-limit",
        type=positive_number,
        default=None,
        help=f"actuator saturation in N (default {defaults.FORCE_LIMIT:g})",
    )
    cmp_.add_argument(
        "--travel-limit",
        type=positive_number,
        default=None,
        help=f"suspension travel limit in m (default {defaults.TRAVEL_LIMIT:g})",
    )
    cmp_.add_argument(
        "--engine",
        choices=sorted(ENGINES),
        default="adaptive",
        help="closed-loop engine: adaptive (SUNDIALS restarted every sample, the reference; "
        "default) or fixed-step (RK4 on the state space, about 18x faster)",
    )
    cmp_.add_argument(
        "--out",
        metavar="DIR",
        default="report",
        help="report folder: scorecard.csv, scorecard.md, index.html and the figures "
        "(default report; '' for none); an older report there is replaced, other files "
        "are left alone",
    )
    cmp_.add_argument(
        "--save-runs",
        metavar="FILE.parquet",
        default=None,
        help="every run's time histories, one Parquet table (controller, time, each signal "
        "with its unit): pandas.read_parquet(FILE); replaced if it exists",
    )
    cmp_.add_argument(
        "--ideal",
        action="store_true",
        help="the ideal loop: exact state, the MPC reads the road itself, forces act at once "
        "as commanded, two-way linear tyres (default: realistic — noisy sensors and "
        "estimators, a 15 m preview sensor, 10 ms latency, 10 Hz actuators, tyres that "
        "lift off, every controller at 50 Hz)",
    )
    cmp_.add_argument(
        "--equal-effort",
        metavar="KN",
        type=positive_number,
        default=None,
        help="tune every controller with an effort weight to this actuator RMS force (kN) "
        "first, so a_w is compared at equal effort (several closed loops each)",
    )
    cmp_.add_argument(
        "--seed",
        type=integer_at_least(0),
        default=0,
        help="seed of the sensor and preview noise (default 0)",
    )
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    add_condition_options(cmp_)
    cmp_.set_defaults(func=commands.compare)

    scn = sub.add_parser("scenarios", help="list the shipped scenarios")
    scn.set_defaults(func=commands.scenarios)

    from scenarios.cli.study_command import add_parser as add_study_parser

    add_study_parser(sub)

    from scenarios.cli.tune_command import add_parser as add_tune_parser

    add_tune_parser(sub)

    from scenarios.cli.frequency_command import add_parser as add_frequency_parser

    add_frequency_parser(sub)

    from scenarios.cli.export_command import add_parser as add_export_parser

    add_export_parser(sub)

    cg = sub.add_parser(
        "codegen",
        help="the nonlinear truck as C source: state-space right-hand side, GGL residual, "
        "their Jacobians, outputs, and an RK4 driver over the paper road",
    )
    cg.add_argument(
        "dir",
        metavar="DIR",
        help="output folder (created if missing); the files it generates there are replaced",
    )
    cg.add_argument("--road", default="paper", help="road of the driver, as for simulate")
    cg.add_argument(
        "--speed", type=positive_number, default=None, help="m/s (default 30 for paper, else 20)"
    )
    cg.add_argument("--compile", action="store_true", help="also build DIR/truck_driver")
    _add_export_options(cg)
    cg.set_defaults(func=commands.codegen)

    fmu = sub.add_parser(
        "fmu",
        help="the nonlinear truck as an FMI 2.0 Model-Exchange FMU (state-space form)",
        description="Build the nonlinear truck as an FMI 2.0 Model-Exchange FMU. With "
        "SOURCE_DATE_EPOCH set (whole seconds since 1970, 1980 to 2107) two builds of the "
        "same truck are the same file byte for byte, dated then.",
    )
    fmu.add_argument("file", metavar="FILE.fmu", help="the FMU to write (replaced if it exists)")
    _add_export_options(fmu)
    fmu.set_defaults(func=commands.fmu)

    pap = sub.add_parser("paper", help="reproduce the paper's numerical findings")
    pap.add_argument(
        "--plot",
        metavar="FILE",
        default="truck-paper-findings.png",
        help="PNG of the findings ('' for none; replaced if it exists)",
    )
    pap.add_argument("--json", action="store_true", help="print one JSON object")
    pap.set_defaults(func=commands.paper)
    return parser


def _add_export_options(parser: argparse.ArgumentParser) -> None:
    """Options of the exported truck's structure, shared by codegen and fmu."""
    parser.add_argument(
        "--actuators",
        default="13,23",
        help="force elements with actuators, comma separated (default 13,23)",
    )
    parser.add_argument(
        "--tyre-contact",
        choices=TYRE_CONTACTS,
        default="linear",
        help="linear (the paper's, default) or lift-off (a tyre that never pulls)",
    )
    # every command replaces its own outputs; --force, which these two once needed
    # for that, is still taken so that older scripts run
    parser.add_argument("--force", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # through tqdm: a progress bar on the line is moved below the warning, not run into
    from tqdm import tqdm

    tqdm.write(f"truck-suspension: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``truck-suspension``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    shown, warnings.showwarning = warnings.showwarning, _show_warning
    try:
        return args.func(args)
    except SimulationError as exc:  # a run that failed (the integrator, a controller's bug)
        # first: a controller's output that is no forces is a ValueError too
        print(f"truck-suspension: error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        parser.exit(2, f"truck-suspension: error: {exc}\n")
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader closed the pipe (`| head`): stop quietly, as Unix tools do; what
        # is still buffered for stdout goes nowhere instead of into a second error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE
    except OSError as exc:  # a full disk, a folder gone or made read-only while working
        print(f"truck-suspension: error: {cannot_write(exc)}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = shown
    return 0


if __name__ == "__main__":
    sys.exit(main())
