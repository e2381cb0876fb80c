"""Benchmark: linear design and closed-loop runs, as one table.

Times linearisation, LQR, LQG and H-infinity synthesis (ours with the verified
γ-bisection beside python-control's ``hinfsyn``, with the closed-loop norm
each really achieves), and a closed-loop run per controller on the nonlinear
truck, with its real-time factor.

    python benchmarks/linear.py [--road iso:C] [--speed 20] [--t-end 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import control
from timing import median_time
from tqdm import tqdm

from controllers import LQG, LQR, HInfinity, make_controller
from controllers.estimation.kalman import DEFAULT_SENSORS
from scenarios.experiments.road_names import make_road
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel
from suspension.analysis.linearization import linearize
from suspension.hardware.conditions import IDEAL

#: The designs whose closed loops this benchmark times.
LINEAR_DESIGNS = ("passive", "skyhook", "lqr", "lqr-road", "lqg", "hinf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="iso:C")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    model = TruckModel()
    rows = []
    t, _ = median_time(lambda: linearize(model), args.repeats)
    rows.append(("linearise (20 states, exact Jacobians)", t, ""))
    t, _ = median_time(lambda: LQR(model), args.repeats)
    rows.append(("LQR synthesis (W_k-shaped, 24 states)", t, ""))
    t, _ = median_time(lambda: LQG(model), args.repeats)
    rows.append(("LQG synthesis (LQR + discrete Kalman)", t, ""))
    t, hinf = median_time(lambda: HInfinity(model), args.repeats)
    rows.append(
        (
            "H-inf synthesis, verified γ-bisection",
            t,
            f"γ = {hinf.gamma:.4f}, closed-loop ‖·‖∞ = {hinf.closed_loop_norm:.4f}",
        )
    )
    ny, nu = len(DEFAULT_SENSORS), model.n_a
    t, (K, _, gamma, _) = median_time(lambda: control.hinfsyn(hinf.plant, ny, nu), args.repeats)
    norm = control.system_norm(hinf.plant.lft(K, nu=nu, ny=ny), p="inf")
    rows.append(
        ("H-inf synthesis, control.hinfsyn", t, f"γ = {gamma:.4f}, closed-loop ‖·‖∞ = {norm:.4f}")
    )

    road = make_road(args.road, args.speed)
    runs = []
    # the linear designs (the previewing ones have their own benchmark, mpc.py)
    for name in tqdm(LINEAR_DESIGNS, desc="closed-loop runs", unit="controller"):
        c = make_controller(name, model, road, conditions=IDEAL)
        for form in ("ggl", "state-space"):
            tic = time.perf_counter()
            run = run_closed_loop(model, road, c, args.t_end, formulation=form, conditions=IDEAL)
            wall = time.perf_counter() - tic
            runs.append(
                (name, form, wall, run.result.stats.steps, run.controller_time_s, run.scorecard.a_w)
            )

    print(f"\n{'design step':<42}{'median s':>10}  note")
    for label, t, note in rows:
        print(f"{label:<42}{t:10.3f}  {note}")
    print(f"\nclosed loop, {road.describe()}, {args.t_end:g} s, controllers at 100 Hz")
    print(
        f"{'controller':<11}{'plant':<13}{'wall s':>8}{'× real time':>13}{'steps':>8}"
        f"{'controller ms':>15}{'a_w':>8}"
    )
    for name, form, wall, steps, ctrl, a_w in runs:
        print(
            f"{name:<11}{form:<13}{wall:8.2f}{args.t_end / wall:13.2f}{steps:8d}"
            f"{ctrl * 1e3:15.1f}{a_w:8.4f}"
        )


if __name__ == "__main__":
    main()
