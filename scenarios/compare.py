"""Compare controllers on one road: scorecards, a table and plots."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Sequence

from tqdm.auto import tqdm

from controllers import make_controller
from suspension import TruckModel

from .closed_loop import ClosedLoopResult, run_closed_loop

#: Scorecard columns shown in the comparison table: (key, header, scale, format).
TABLE_COLUMNS = (
    ("a_w", "a_w m/s²", 1.0, ".4f"),
    ("vdv", "VDV", 1.0, ".3f"),
    ("mtvv", "MTVV", 1.0, ".3f"),
    ("tyre_load_rms_rear", "tyre rms R", 1.0, ".3f"),
    ("tyre_load_rms_front", "tyre rms F", 1.0, ".3f"),
    ("tyre_load_min_rear", "min load R kN", 1e-3, ".1f"),
    ("travel_peak_rear", "travel R mm", 1e3, ".1f"),
    ("travel_peak_front", "travel F mm", 1e3, ".1f"),
    ("actuator_rms", "force rms kN", 1e-3, ".2f"),
    ("actuator_peak", "force peak kN", 1e-3, ".2f"),
    ("actuator_power_mean", "power kW", 1e-3, ".2f"),
)


def compare(road, controllers: Sequence[str], t_end: float, *, model: TruckModel | None = None,
            sample_time: float | None = None, progress: bool = True, **run_options
            ) -> dict[str, ClosedLoopResult]:
    """Run each named controller on ``road``; returns the runs by name."""
    model = TruckModel() if model is None else model
    runs = {}
    bar = tqdm(list(controllers), desc="closed-loop runs", unit="controller", disable=not progress)
    for name in bar:
        bar.set_postfix_str(name)
        controller = make_controller(name, model, sample_time, road=road,
                                     force_limit=run_options.get("force_limit"))
        runs[name] = run_closed_loop(model, road, controller, t_end, **run_options)
    return runs


def table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> str:
    """The scorecards as an aligned text table, with a_w change against ``reference``."""
    heads = ["controller"] + [h for _, h, _, _ in TABLE_COLUMNS] + ["Δa_w", "sat %",
                                                                     "fallback"]
    rows = []
    ref = runs.get(reference) if reference else None
    for name, run in runs.items():
        sc = run.scorecard.as_dict()
        row = [name] + [format(sc[k] * s, f) for k, _, s, f in TABLE_COLUMNS]
        row.append(f"{100 * (sc['a_w'] / ref.scorecard.a_w - 1):+.0f}%" if ref else "")
        row.append(f"{100 * run.saturated_fraction:.1f}")
        row.append(str(len(run.events)))
        rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(heads)]
    line = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([line(heads), line(["-" * w for w in widths])] + [line(r) for r in rows])


def to_records(runs: dict[str, ClosedLoopResult]) -> list[dict]:
    """One flat dict per run: the scorecard and the loop's bookkeeping."""
    return [{"controller": name, **run.scorecard.as_dict(),
             "saturated_fraction": run.saturated_fraction, "wall_s": run.wall_s,
             "controller_time_s": run.controller_time_s,
             "integrator_steps": run.result.stats.steps, "fallback_steps": len(run.events),
             **{f"solve_{k}_s": v for k, v in run.solve_times.items()}}
            for name, run in runs.items()]


def write_csv(runs: dict[str, ClosedLoopResult], path: str | Path) -> Path:
    path = Path(path)
    records = to_records(runs)
    fields = list(dict.fromkeys(k for r in records for k in r))
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(records)
    return path


def plot_comparison(runs: dict[str, ClosedLoopResult], path: str | Path | None = None,
                    window: tuple[float, float] | None = None):
    """Seat acceleration, tyre load, deflection, actuator force and the W_k spectrum."""
    import matplotlib
    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from suspension.model import ELEMENTS
    from suspension.ride import ISO2631Weighting, weighted_spectrum

    fig = plt.figure(figsize=(13, 10), constrained_layout=True)
    gs = fig.add_gridspec(3, 2)
    axes = [fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, 0]),
            fig.add_subplot(gs[1, 1]), fig.add_subplot(gs[2, :])]
    first = next(iter(runs.values())).result
    t0, t1 = window or (first.t[0], first.t[-1])
    for name, run in runs.items():
        res = run.result
        k = (res.t >= t0) & (res.t <= t1)
        dt = res.t[1] - res.t[0]
        a_w = ISO2631Weighting("k").filter(res.seat_acceleration, dt)
        axes[0].plot(res.t[k], a_w[k], lw=0.8, label=name)
        axes[1].plot(res.t[k], 1e-3 * res.dynamic_tyre_loads[k, 0], lw=0.8, label=name)
        x = res.model.evaluate_many(res.model.relative_displacement, res.p.T, res.road.T)[0]
        defl = x[ELEMENTS.index("13")]
        axes[2].plot(res.t[k], 1e3 * defl[k], lw=0.8, label=name)
        if res.actuator_forces.shape[1]:
            axes[3].plot(res.t[k], 1e-3 * res.actuator_forces[k, 0], lw=0.8, label=name)
        f, P = weighted_spectrum(res, skip=min(2.0, 0.2 * res.t[-1]))
        axes[4].loglog(f[1:], P[1:], lw=1.0, label=f"{name}  a_w = {run.scorecard.a_w:.3f}")
    titles = [("W_k-weighted seat acceleration", "m/s²"), ("dynamic rear tyre load", "kN"),
              ("rear suspension deflection x13", "mm"), ("rear actuator force", "kN")]
    for ax, (title, unit) in zip(axes[:4], titles):
        ax.set_title(title)
        ax.set_ylabel(unit)
        ax.set_xlabel("time [s]")
    axes[4].set_title("spectrum of the W_k-weighted seat acceleration")
    axes[4].set_xlabel("frequency [Hz]")
    axes[4].set_ylabel("PSD [(m/s²)²/Hz]")
    axes[4].set_xlim(0.2, 50)
    top = max(line.get_ydata().max() for line in axes[4].get_lines())
    axes[4].set_ylim(top * 1e-6, top * 3)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(first.road_description)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
