"""Plot styling in one place, and the plots of single simulation results.

Every figure of the toolkit is made by :func:`new_figure` and finished by
:func:`finish`: matplotlib is imported only when a plot is made, a figure
written to a file needs no screen, and all share one look.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .result import SimulationResult

#: The toolkit's look, applied to every figure it makes.
STYLE = {
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "figure.dpi": 100,
}
#: Resolution of written PNG files.
DPI = 110


def pyplot(path: str | Path | None = None):
    """matplotlib.pyplot, on the file-only Agg backend when a figure goes to ``path``."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def new_figure(path: str | Path | None = None, **subplots):
    """``(figure, axes)`` from ``plt.subplots(**subplots)`` in the toolkit's style.

    With no ``nrows``/``ncols`` given, returns a figure with no axes yet
    (for grid specs) and None.
    """
    plt = pyplot(path)
    with plt.rc_context(STYLE):
        if not {"nrows", "ncols"} & set(subplots):
            fig = plt.figure(figsize=subplots.pop("figsize", None), layout="constrained")
            return fig, None
        fig, axes = plt.subplots(layout="constrained", **subplots)
    return fig, axes


def style_axes(*axes) -> None:
    """Grid and legend on each axis, as every plot of the toolkit has them."""
    for ax in axes:
        ax.grid(True, which="both", alpha=STYLE["grid.alpha"])
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=STYLE["legend.fontsize"])


def finish(fig, path: str | Path | None = None):
    """Write ``fig`` as PNG to ``path`` (and close it); return the figure."""
    if path is not None:
        fig.savefig(path, dpi=DPI)
        pyplot(path).close(fig)
    return fig


def plot_result(result: SimulationResult, path: str | Path | None = None):
    """Three stacked panels: road at the wheels, seat motion, tyre loads.

    Returns the matplotlib figure; writes it as PNG when ``path`` is given.
    """
    t = result.t
    fig, axes = new_figure(path, nrows=3, ncols=1, sharex=True, figsize=(9, 8))
    ax = axes[0]
    ax.plot(t, 1e3 * result["u_front"], label="front wheel u(t)")
    ax.plot(t, 1e3 * result["u_rear"], label="rear wheel u(t − τ)", alpha=0.8)
    ax.set_ylabel("road [mm]")
    ax.set_title(result.road_description or "road")
    ax = axes[1]
    ax.plot(t, 1e3 * result["p9"], color="C2", label="seat p9 [mm]")
    ax.set_ylabel("seat displacement [mm]")
    ax2 = ax.twinx()
    ax2.plot(t, result.seat_acceleration, color="C3", lw=0.8, alpha=0.7)
    ax2.set_ylabel("seat acceleration [m/s²]", color="C3")
    ax2.grid(False)
    ax = axes[2]
    dyn = result.dynamic_tyre_loads
    ax.plot(t, 1e-3 * dyn[:, 0], label="rear")
    ax.plot(t, 1e-3 * dyn[:, 1], label="front")
    ax.set_ylabel("dynamic tyre load [kN]")
    ax.set_xlabel("time [s]")
    style_axes(*axes)
    fig.suptitle(f"truck on {result.formulation} formulation", fontsize=10)
    return finish(fig, path)
