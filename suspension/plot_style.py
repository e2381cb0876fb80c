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
#: The colour of the reference (passive) truck, drawn behind every controller.
REFERENCE_COLOUR = "0.55"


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


def _palette() -> list:
    from matplotlib import colormaps

    # the greys (tab10's 7th, Dark2's 8th, Set1's 9th) are the reference's
    return [
        *colormaps["tab10"].colors[:7],
        *colormaps["tab10"].colors[8:],
        *colormaps["Dark2"].colors[:7],
        *colormaps["Set1"].colors[:8],
    ]


#: How many controllers get colours of their own before the palette repeats.
PALETTE_SIZE = 24


def controller_colours(names, reference: str = "passive") -> dict[str, object]:
    """One colour per controller, the same in every figure of a report.

    ``reference`` is grey; the others take the qualitative colours of
    ``tab10``, then those of ``Dark2`` and ``Set1``, each without its grey
    (the reference's): :data:`PALETTE_SIZE` in all, then the cycle repeats.
    """
    palette = _palette()
    out: dict[str, object] = {}
    others = [n for n in dict.fromkeys(names) if n != reference]
    if reference in names:
        out[reference] = REFERENCE_COLOUR
    out.update({n: palette[i % len(palette)] for i, n in enumerate(others)})
    return out


def legend_outside(fig, handles, labels, ncol: int | None = None, where: str = "upper"):
    """A figure legend above (``where="upper"``) or below the panels, never on data."""
    loc = "outside upper center" if where == "upper" else "outside lower center"
    return fig.legend(
        handles,
        labels,
        loc=loc,
        ncol=ncol or min(len(labels), 8),
        frameon=False,
        fontsize=STYLE["legend.fontsize"] + 1,
    )


def finish(fig, path: str | Path | None = None):
    """Write ``fig`` as PNG to ``path`` (and close it); return the figure."""
    if path is not None:
        try:
            with whole_file(path) as partial:  # the format from the real name's suffix
                fig.savefig(partial, dpi=DPI, format=Path(path).suffix.lstrip(".").lower() or None)
        finally:
            pyplot(path).close(fig)
    return fig
