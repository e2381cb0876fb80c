"""Benchmark: what the realistic closed loop costs against the ideal one, in one run.

Per controller, a 20 s closed loop on ISO 8608 class C at 20 m/s on the
fixed-step engine, in the ideal loop and in the realistic one (sensors with
noise, estimators, the preview sensor, latency, the actuator as plant states,
tyre lift-off, end stops), and the realistic loop on the adaptive engine.  On
the fixed-step engine a linear design's whole loop, ideal or realistic, is
one compiled run (suspension/simulation/linear_loop.py); the MPC and the LQ
preview (which reads the preview sensor) are sampled from Python.  "wall s"
is the whole ``run_closed_loop`` call (scores included), "run s" its
``wall_s`` (the loop alone, as ``compare --json`` reports it), both medians
over ``--repeats`` runs after one warm-up run (which builds or loads the
compiled loop).

    python benchmarks/realistic_loop.py [--t-end 20] [--repeats 3] [--controllers passive,lqr,...]
"""

from __future__ import annotations

import argparse

from timing import median_time

from controllers import make_controller
from scenarios.loop import IDEAL, REALISTIC, run_closed_loop
from suspension import ISO8608Road, TruckModel
from suspension.tables import Table

CASES = (
    ("ideal", IDEAL, "fixed-step"),
    ("realistic", REALISTIC, "fixed-step"),
    ("realistic", REALISTIC, "adaptive"),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--controllers", default="passive,skyhook,lqr,lqg,hinf,lq-preview,mpc")
    args = parser.parse_args()
    model, road = TruckModel(), ISO8608Road("C", speed=20.0)
    table = Table(
        ["controller", "loop", "engine", "wall s", "run s", "× real time", "vs ideal", "a_w"],
        align_first_left=True,
    )
    for name in args.controllers.split(","):
        walls = {}
        for mode, conditions, engine in CASES:
            c = make_controller(name, model, road, conditions=conditions)
            reps = 1 if (engine == "adaptive" or "mpc" in name) else args.repeats
            wall, run = median_time(
                lambda c=c, conditions=conditions, engine=engine: run_closed_loop(
                    model, road, c, args.t_end, engine=engine, conditions=conditions
                ),
                reps,
                warmup=True,
            )
            walls[mode, engine] = wall
            table.add(
                [
                    name,
                    mode,
                    engine,
                    f"{wall:.3f}",
                    f"{run.wall_s:.3f}",
                    f"{args.t_end / run.wall_s:.0f}",
                    f"{wall / walls['ideal', 'fixed-step']:.1f}×",
                    f"{run.scorecard.a_w:.4f}",
                ]
            )
            print(table.text().splitlines()[-1], flush=True)
    print()
    print(table.text())


if __name__ == "__main__":
    main()
