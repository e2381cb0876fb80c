"""Work against precision: how much accuracy each integration route buys per second.

For the open loop, every formulation of the plant on its SUNDIALS
integrator across tolerances; for the closed loop (an LQR on the nonlinear
truck), the adaptive engine across tolerances and the fixed-step engine
across step sizes.  The error of each run is the largest deviation of the
seat displacement p9 from a reference at rtol 1e-10, on a common 10 ms grid.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from controllers import make_controller
from scenarios.loop.runner import run_closed_loop
from suspension import IntegratorSettings, ISO8608Road, TruckModel, simulate
from suspension.hardware.conditions import IDEAL
from suspension.plot_style import finish, new_figure, style_axes
from suspension.simulation.fixed_step import FixedStepEngine
from suspension.simulation.sundials import PlantIntegration

#: Output interval of the common grid the errors are taken on (s).
GRID = 0.01


def _error(t: np.ndarray, p9: np.ndarray, ref_t: np.ndarray, ref_p9: np.ndarray) -> float:
    common = np.arange(0.0, min(t[-1], ref_t[-1]) + 1e-12, GRID)
    return float(np.max(np.abs(np.interp(common, t, p9) - np.interp(common, ref_t, ref_p9))))


def open_loop(model: TruckModel, road, t_end: float, tolerances) -> list[dict]:
    """Formulations × tolerances on the open-loop road run."""
    ref = simulate(model, road, t_end, "state-space", rtol=1e-10, atol=1e-12, dt_out=GRID)
    rows = []
    for form in ("state-space", "ggl", "index1"):
        for rtol in tolerances:
            tic = time.perf_counter()
            res = simulate(model, road, t_end, form, rtol=rtol, atol=rtol * 1e-2, dt_out=GRID)
            rows.append(
                {
                    "loop": "open",
                    "method": f"{form} (SUNDIALS)",
                    "setting": rtol,
                    "wall_s": time.perf_counter() - tic,
                    "error_m": _error(res.t, res.p[:, 8], ref.t, ref.p[:, 8]),
                }
            )
    return rows


def closed_loop(model: TruckModel, road, t_end: float, tolerances, steps) -> list[dict]:
    """The adaptive engine across tolerances and the fixed-step engine across steps (LQR)."""
    # the ideal loop: exact state and instant forces, so the error is the integrator's alone
    c = make_controller("lqr", model, road, conditions=IDEAL)
    ref = run_closed_loop(
        model, road, c, t_end, formulation="state-space", rtol=1e-10, atol=1e-12
    ).result
    rows = []

    def measure(method: str, setting: float, **options) -> None:
        tic = time.perf_counter()
        res = run_closed_loop(model, road, c, t_end, **options).result
        rows.append(
            {
                "loop": "closed",
                "method": method,
                "setting": setting,
                "wall_s": time.perf_counter() - tic,
                "error_m": _error(res.t, res.p[:, 8], ref.t, ref.p[:, 8]),
            }
        )

    for rtol in tolerances:
        measure(
            "adaptive engine (CVODES)", rtol, formulation="state-space", rtol=rtol, atol=rtol * 1e-2
        )
    plant = PlantIntegration(model, road, "state-space", IntegratorSettings())
    for h in steps:
        # one RK4 step per output interval, so that the step is h (the engine's own
        # choice would keep it at 2 ms); a first run builds the sample function
        engine = FixedStepEngine(plant, substeps=1)
        run_closed_loop(model, road, c, t_end, engine=engine, dt_out=h)
        measure("fixed-step engine (RK4)", h, engine=engine, dt_out=h)
    return rows


def work_precision(t_end: float = 10.0, quick: bool = False) -> pd.DataFrame:
    """Both studies on ISO 8608 class C at 20 m/s: one row per run."""
    model, road = TruckModel(), ISO8608Road("C", speed=20.0)
    tolerances = (1e-3, 1e-5, 1e-7) if quick else (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
    steps = (0.005, 0.002, 0.001) if quick else (0.01, 0.005, 0.002, 0.001, 0.0005)
    rows = open_loop(model, road, t_end, tolerances)
    rows += closed_loop(model, road, t_end, tolerances, steps)
    return pd.DataFrame(rows)


def plot_work_precision(df: pd.DataFrame, path=None):
    """Error against wall time, one line per method, open and closed loop side by side."""
    fig, axes = new_figure(path, nrows=1, ncols=2, figsize=(12, 4.5))
    for ax, loop in zip(axes, ("open", "closed")):
        for method, part in df[df["loop"] == loop].groupby("method", sort=False):
            ax.loglog(part["wall_s"], np.maximum(part["error_m"], 1e-16), "o-", label=method)
            for r in part.itertuples():
                ax.annotate(
                    f"{r.setting:g}",
                    (r.wall_s, max(r.error_m, 1e-16)),
                    fontsize=6,
                    textcoords="offset points",
                    xytext=(3, 3),
                )
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("max |p9 − reference| [m]")
        ax.set_title(f"{loop} loop: error against work (labels: rtol or step s)")
    style_axes(*axes)
    return finish(fig, path)
