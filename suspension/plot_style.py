"""Plot styling in one place: every figure of the toolkit gets the same look.

Every figure of the toolkit is made by :func:`new_figure` and finished by
:func:`finish`: matplotlib is imported only when a plot is made, a figure
written to a file needs no screen, and all share one look.
"""

from __future__ import annotations

from pathlib import Path

from suspension.output_files import whole_file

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
    """matplotlib.pyplot, on the file-only Agg backend when a figure goes to ``path``
    and no backend is chosen yet (a notebook's inline one is kept: its plots still show)."""
    import sys

    import matplotlib

    if path is not None and "matplotlib.pyplot" not in sys.modules:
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
        try:
            with whole_file(path) as partial:  # the format from the real name's suffix
                fig.savefig(partial, dpi=DPI, format=Path(path).suffix.lstrip(".").lower() or None)
        finally:
            pyplot(path).close(fig)
    return fig
