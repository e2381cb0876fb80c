"""Benchmark: the closed-loop engines, today's runner against the fast engine, in one run.

Per controller, a 20 s closed loop on ISO 8608 class C at 20 m/s with
  * the adaptive engine as the runner used it until now (SUNDIALS IDAS on the
    GGL form, restarted every sample, rtol 1e-5),
  * the fixed-step engine (RK4 on the state space, 2 ms; linear controllers
    run inside the compiled sample function, the MPC from Python),
and their scores against a reference (the adaptive engine at rtol 1e-8 on the
state space).  Wall times are medians over ``--repeats`` runs after one warm-up
run (the warm-up builds what a study builds once per worker).

    python benchmarks/closed_loop.py [--t-end 20] [--repeats 3] [--controllers passive,lqr,...]
"""

from __future__ import annotations

import argparse

from timing import median_time

from controllers import make_controller
from scenarios.loop.runner import run_closed_loop
from suspension import ISO8608Road, TruckModel
from suspension.hardware.conditions import IDEAL
from suspension.tables import Table

SCORES = ("a_w", "tyre_load_rms_rear", "travel_peak_front")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--controllers", default="passive,skyhook,lqr,lqg,hinf,mpc")
    args = parser.parse_args()
    model, road = TruckModel(), ISO8608Road("C", speed=20.0)
    table = Table(
        [
            "controller",
            "engine",
            "wall s",
            "× real time",
            "vs adaptive",
            *(f"Δ{s} %" for s in SCORES),
        ],
        align_first_left=True,
    )
    for name in args.controllers.split(","):
        c = make_controller(name, model, road, conditions=IDEAL)
        ref = run_closed_loop(
            model,
            road,
            c,
            args.t_end,
            formulation="state-space",
            rtol=1e-8,
            atol=1e-10,
            conditions=IDEAL,
        ).scorecard
        rows = {}
        for engine in ("adaptive", "fixed-step"):
            reps = 1 if (engine == "adaptive" or name.startswith("mpc")) else args.repeats
            wall, run = median_time(
                lambda e=engine, c=c: run_closed_loop(
                    model, road, c, args.t_end, engine=e, conditions=IDEAL
                ),
                reps,
                warmup=True,
            )
            rows[engine] = (wall, run.scorecard)
        for engine, (wall, sc) in rows.items():
            table.add(
                [
                    name,
                    engine,
                    f"{wall:.3f}",
                    f"{args.t_end / wall:.0f}",
                    f"{rows['adaptive'][0] / wall:.1f}×",
                    *(
                        f"{100 * (getattr(sc, s) / getattr(ref, s) - 1):+.3f}"
                        if getattr(ref, s)
                        else "0"
                        for s in SCORES
                    ),
                ]
            )
        print(table.text().splitlines()[-1 if len(table.rows) > 1 else 0], flush=True)
    print()
    print(table.text())


if __name__ == "__main__":
    main()
