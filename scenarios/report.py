"""The comparison report: the scorecard as CSV and Markdown, and its plots."""

from __future__ import annotations

from pathlib import Path

from .closed_loop import ClosedLoopResult
from .compare import TABLE_COLUMNS, plot_comparison, write_csv

#: Scorecard entries in the bar chart, relative to the reference controller.
BAR_METRICS = (("a_w", "a_w"), ("vdv", "VDV"), ("tyre_load_rms_rear", "tyre load R"),
               ("tyre_load_rms_front", "tyre load F"), ("travel_peak_rear", "travel R"),
               ("travel_peak_front", "travel F"))


def markdown_table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> str:
    """The scorecard as a Markdown table."""
    ref = runs.get(reference) if reference else None
    heads = ["controller"] + [h for _, h, _, _ in TABLE_COLUMNS] + ["Δa_w", "fallback steps"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for name, run in runs.items():
        sc = run.scorecard.as_dict()
        cells = [name] + [format(sc[k] * s, f) for k, _, s, f in TABLE_COLUMNS]
        cells.append(f"{100 * (sc['a_w'] / ref.scorecard.a_w - 1):+.0f} %" if ref else "")
        cells.append(str(len(run.events)))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_scorecard_bars(runs: dict[str, ClosedLoopResult], path: str | Path | None = None,
                        reference: str = "passive"):
    """Bar chart of the main scores of every controller, relative to ``reference``."""
    import matplotlib
    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    ref = runs.get(reference)
    fig, ax = plt.subplots(figsize=(11, 4.5), constrained_layout=True)
    width = 0.8 / len(runs)
    x = np.arange(len(BAR_METRICS))
    for i, (name, run) in enumerate(runs.items()):
        sc = run.scorecard.as_dict()
        values = [sc[k] / ref.scorecard.as_dict()[k] if ref and ref.scorecard.as_dict()[k]
                  else sc[k] for k, _ in BAR_METRICS]
        ax.bar(x + (i - (len(runs) - 1) / 2) * width, values, width, label=name)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, [label for _, label in BAR_METRICS])
    ax.set_ylabel(f"relative to {reference}" if ref else "value")
    ax.set_title("ride scorecard")
    ax.legend(ncol=len(runs), fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def write_report(runs: dict[str, ClosedLoopResult], out_dir: str | Path, title: str = "",
                 reference: str = "passive") -> dict[str, Path]:
    """Write scorecard.csv, scorecard.md, comparison.png and scorecard.png to ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"csv": write_csv(runs, out / "scorecard.csv"),
             "markdown": out / "scorecard.md", "comparison": out / "comparison.png",
             "bars": out / "scorecard.png"}
    md = (f"# {title}\n\n" if title else "") + markdown_table(runs, reference) + "\n"
    files["markdown"].write_text(md)
    plot_comparison(runs, files["comparison"])
    plot_scorecard_bars(runs, files["bars"], reference)
    return files
