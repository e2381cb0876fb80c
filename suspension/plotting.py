"""Plots of simulation results (matplotlib, imported only when used)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .result import SimulationResult


def plot_result(result: "SimulationResult", path: str | Path | None = None):
    """Three stacked panels: road at the wheels, seat motion, tyre loads.

    Returns the matplotlib figure; writes it as PNG when ``path`` is given.
    """
    import matplotlib
    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    t = result.t
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 8), constrained_layout=True)
    ax = axes[0]
    ax.plot(t, 1e3 * result.road[:, 1], label="front wheel u(t)")
    ax.plot(t, 1e3 * result.road[:, 0], label="rear wheel u(t − τ)", alpha=0.8)
    ax.set_ylabel("road [mm]")
    ax.set_title(result.road_description or "road")
    ax.legend(loc="upper right")
    ax = axes[1]
    ax.plot(t, 1e3 * result.p[:, 8], color="C2", label="seat p9 [mm]")
    ax.set_ylabel("seat displacement [mm]")
    ax2 = ax.twinx()
    ax2.plot(t, result.seat_acceleration, color="C3", lw=0.8, alpha=0.7)
    ax2.set_ylabel("seat acceleration [m/s²]", color="C3")
    ax.legend(loc="upper right")
    ax = axes[2]
    dyn = result.dynamic_tyre_loads
    ax.plot(t, 1e-3 * dyn[:, 0], label="rear")
    ax.plot(t, 1e-3 * dyn[:, 1], label="front")
    ax.set_ylabel("dynamic tyre load [kN]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right")
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.suptitle(f"truck on {result.formulation} formulation", fontsize=10)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
