"""Benchmark: what the realistic closed loop costs against the ideal one, in one run.

Per controller, a 20 s closed loop on ISO 8608 class C at 20 m/s on the
fixed-step engine, in the ideal loop (linear controllers inside the compiled
sample function) and in the realistic one (sensors with noise, estimators,
the preview sensor, latency, the actuator as plant states, tyre lift-off:
the controller is sampled from Python), and the realistic loop on the
adaptive engine.  Wall times are medians over ``--repeats`` runs after one
warm-up run.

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
        ["controller", "loop", "engine", "wall s", "× real time", "vs ideal", "a_w"],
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
                    f"{args.t_end / wall:.0f}",
                    f"{wall / walls['ideal', 'fixed-step']:.1f}×",
                    f"{run.scorecard.a_w:.4f}",
                ]
            )
            print(table.text().splitlines()[-1], flush=True)
    print()
    print(table.text())


if __name__ == "__main__":
    main()
