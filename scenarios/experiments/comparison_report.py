"""The comparison report: the scorecard as CSV, Markdown and a web page, and its plots.

The CSV is in display units, each column's unit in its name
(:mod:`suspension.tables`); the Markdown and HTML tables carry their units in
their headers.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scenarios.experiments.compare import (
    TABLE_COLUMNS,
    relative_change,
    scorecard_table,
    to_records,
    warnings_for,
)
from scenarios.experiments.report_page import write_page
from scenarios.loop.interrupts import InterruptGuard
from scenarios.loop.runner import ClosedLoopResult
from suspension.metrics import running_rms, weighted_seat_acceleration, weighted_spectrum
from suspension.output_files import check_output_folder
from suspension.plot_style import (
    REFERENCE_COLOUR,
    controller_colours,
    finish,
    legend_outside,
    new_figure,
)
from suspension.tables import Table, display_scale, display_unit, write_records_csv

#: Scorecard entries in the bar chart, relative to the reference controller: (key, title).
BAR_METRICS = (
    ("a_w", "W_k-weighted seat acceleration a_w"),
    ("vdv", "vibration dose value VDV"),
    ("tyre_load_rms_rear", "rear tyre-load RMS"),
    ("tyre_load_rms_front", "front tyre-load RMS"),
    ("travel_peak_rear", "rear peak suspension travel"),
    ("travel_peak_front", "front peak suspension travel"),
)
#: Length of the zoomed window of the comparison plot (s).
ZOOM_S = 3.0
#: Quantiles of the tyre-load panel: the thin bar, the thick bar, the tick.
TYRE_QUANTILES = ((0.01, 0.99), (0.25, 0.75), 0.5)


#: Units of the scorecard table's columns that are no score (compare's own): header -> unit.
_EXTRA_UNITS = {
    "Δa_w": "%",
    "lift-off": "% of time",
    "sat %": "%",
    "fallback": "steps",
    "late": "updates",
}
#: Units of scores that are counts, not in the display-unit registry.
_COUNTS = {"stop_impacts": "count"}


def unit_headers(headers: Sequence[str]) -> list[str]:
    """The scorecard table's headers, each with its unit in brackets: ``travel R [mm]``.

    The units are those of :mod:`suspension.tables` (the table's numbers are
    already in them); a header that ends in its unit loses that ending.
    """
    out = [headers[0]]
    keys = [key for key, _, _, _ in TABLE_COLUMNS]
    for i, head in enumerate(headers[1:]):
        key = keys[i] if i < len(keys) else None
        unit = (display_unit(key) or _COUNTS.get(key, "")) if key else _EXTRA_UNITS.get(head, "")
        name = head
        for ending in (unit, unit.lstrip("% ")) if unit else ():
            if ending and name.endswith(" " + ending):
                name = name[: -len(ending) - 1]
        name = name.replace(" %", "") if unit == "%" else name
        out.append(f"{name} [{unit or '—'}]")
    return out


def report_table(runs: dict[str, ClosedLoopResult], reference: str | None = "passive") -> Table:
    """The scorecard table of the report files (Markdown, HTML), units in its headers."""
    table = scorecard_table(runs, reference)
    return Table(unit_headers(table.headers), table.rows, table.align_first_left)


def zoom_window(
    runs: dict[str, ClosedLoopResult], reference: str = "passive", length: float = ZOOM_S
) -> tuple[float, float]:
    """The ``length`` seconds of the scored part around the roughest second of the ride.

    The second with the largest running RMS of the reference's weighted seat
    acceleration (the first run's, without a reference): where the
    controllers have most to do.  The whole scored part when it is shorter.
    """
    run = runs.get(reference) or next(iter(runs.values()))
    res = run.result
    t = res.t
    start, stop = t[0] + run.skip, t[-1]
    if stop - start <= length:
        return float(start), float(stop)
    dt = float(t[1] - t[0])
    rms = running_rms(weighted_seat_acceleration(res), dt, 1.0)
    scored = t >= start + 1.0  # a full second of the scored part behind it
    end = float(t[scored][np.argmax(rms[scored])]) if scored.any() else start + length
    t0 = min(max(end - 0.5 - length / 2, start), stop - length)
    return float(t0), float(t0 + length)


def _rows(runs: dict[str, ClosedLoopResult], reference: str) -> list[str]:
    """The controllers with a row: all but the reference, which is in every row."""
    others = [n for n in runs if n != reference]
    return others or list(runs)


def _tyre_ratio(res, side: str) -> np.ndarray:
    """Dynamic tyre load over the static load of one axle (—)."""
    dyn = res[f"tyre_force_{side}"]
    static = float(res[f"tyre_load_{side}"][0] - dyn[0])
    return dyn / static


def plot_comparison(
    runs: dict[str, ClosedLoopResult],
    path: str | Path | None = None,
    window: tuple[float, float] | None = None,
    reference: str = "passive",
):
    """Small multiples: one row per controller, the reference truck in grey behind it.

    Columns: the W_k-weighted seat acceleration over the whole run (the
    zoomed window shaded); the same, the rear suspension travel and the
    actuator forces in the zoomed window (``window``, or :func:`zoom_window`);
    the distribution of the dynamic tyre load over the static one, both
    axles, over the scored part (quantile bars: lift-off at −1); the
    spectrum of the weighted seat acceleration.  Every panel of a column
    shares its scales, so the rows compare at a glance.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    names = _rows(runs, reference)
    ref = runs.get(reference) if reference not in names else None
    colours = controller_colours(list(runs), reference)
    t0, t1 = window or zoom_window(runs, reference)
    columns = (
        ("whole run: W_k-weighted seat acceleration", "a_w(t) [m/s²]"),
        (f"zoom {t0:.1f}–{t1:.1f} s: seat acceleration", "a_w(t) [m/s²]"),
        ("zoom: rear suspension travel x13", "x13 [mm]"),
        ("zoom: actuator force (rear —, front - -)", "force [kN]"),
        ("dynamic tyre load / static (scored part)", ""),
        ("spectrum of a_w (scored part)", "PSD [(m/s²)²/Hz]"),
    )
    fig, _ = new_figure(path, figsize=(20, 1.2 + 2.05 * len(names)))
    grid = fig.add_gridspec(len(names), len(columns), width_ratios=[2.4, 1.2, 1.2, 1.2, 1.3, 1.3])
    axes = np.empty((len(names), len(columns)), dtype=object)
    for i in range(len(names)):
        for j in range(len(columns)):
            share = axes[0, j] if i else None
            axes[i, j] = fig.add_subplot(grid[i, j], sharex=share, sharey=share)
    drawn = {}
    for i, name in enumerate(names):
        run = runs[name]
        row = axes[i]
        for other, colour, width, z in (
            (ref, REFERENCE_COLOUR, 0.9, 1),
            (run, colours[name], 0.9, 2),
        ):
            if other is None:
                continue
            label = reference if other is ref else "controller"
            drawn[label] = _draw_run(row, other, (t0, t1), colour, width, z)
        _draw_tyre_bands(row[4], run, ref, colours[name])
        row[0].axvspan(t0, t1, color="gold", alpha=0.25, lw=0, zorder=0)
        flag = " (infeasible)" if run.infeasible else ""
        change = ""
        if ref is not None and not run.infeasible:
            change = f", {relative_change(run.scorecard.a_w, ref.scorecard.a_w)}"
        row[0].set_ylabel(
            f"{name}{flag}\na_w = {run.scorecard.a_w:.3f} m/s²{change}\n{columns[0][1]}",
            fontsize=9,
            color=colours[name] if name != reference else "black",
        )
        for ax, (_, ylabel) in zip(row[1:], columns[1:]):
            ax.set_ylabel(ylabel, fontsize=8)
    for j, (title, _) in enumerate(columns):
        axes[0, j].set_title(title, fontsize=9)
        unit = "frequency [Hz]" if j == 5 else "time [s]"
        axes[-1, j].set_xlabel("tyre load change / static load [—]" if j == 4 else unit)
    for ax in axes[:, 5]:
        ax.set_xscale("log")
        ax.set_yscale("log")
    axes[0, 5].set_xlim(0.3, 50)
    tops = [line.get_ydata().max() for ax in axes[:, 5] for line in ax.get_lines()]
    if tops and max(tops) > 0:
        axes[0, 5].set_ylim(max(tops) * 1e-5, max(tops) * 3)
    axes[0, 0].set_xlim(runs[names[0]].result.t[0], runs[names[0]].result.t[-1])
    axes[0, 1].set_xlim(t0, t1)
    _tyre_limits(axes[:, 4])
    low, high = axes[0, 3].get_ylim()  # forces of rounding size (a passive truck): ±1 kN
    axes[0, 3].set_ylim(min(low, -1.0), max(high, 1.0))
    for ax in axes.ravel():
        ax.grid(True, which="major", alpha=0.3)
        ax.tick_params(labelsize=8)
    for ax in axes[:-1].ravel():  # shared scales: the bottom row carries the tick labels
        ax.tick_params(labelbottom=False)
    handles = [
        Line2D([], [], color=REFERENCE_COLOUR, lw=2),
        Line2D([], [], color="k", lw=2),
        Patch(color="gold", alpha=0.25),
        Line2D([], [], color="crimson", ls="--"),
        Line2D([], [], color="k", lw=5, marker="|", ms=10, mew=1.5),
    ]
    labels = [
        f"{reference} (grey, behind every row)" if ref is not None else "",
        "the row's controller (its colour)",
        "zoomed window",
        "lift-off (tyre load −100 %)",
        "tyre load: thin bar 1–99 %, thick 25–75 %, | median, dots the extremes",
    ]
    keep = [k for k, label in enumerate(labels) if label]
    legend_outside(fig, [handles[k] for k in keep], [labels[k] for k in keep], where="lower")
    first = runs[names[0]].result
    fig.suptitle(first.road_description, fontsize=11)
    return finish(fig, path)


def _draw_run(row, run: ClosedLoopResult, window, colour, width: float, z: int):
    """One run's time histories and spectrum into the panels of a row."""
    res = run.result
    t0, t1 = window
    a_w = weighted_seat_acceleration(res)
    k = (res.t >= t0) & (res.t <= t1)
    line = row[0].plot(res.t, a_w, color=colour, lw=0.6, zorder=z)[0]
    row[1].plot(res.t[k], a_w[k], color=colour, lw=width, zorder=z)
    row[2].plot(res.t[k], 1e3 * res["x13"][k], color=colour, lw=width, zorder=z)
    forces = res.actuator_forces
    for col, style in zip(range(forces.shape[1]), ("-", "--")):
        row[3].plot(res.t[k], 1e-3 * forces[k, col], style, color=colour, lw=width, zorder=z)
    f, P = weighted_spectrum(res, skip=run.skip)
    row[5].plot(f[1:], P[1:], color=colour, lw=width, zorder=z)
    return line


def _draw_tyre_bands(ax, run: ClosedLoopResult, ref: ClosedLoopResult | None, colour) -> None:
    """Quantile bars of the dynamic tyre load over the static, per axle, the reference's
    beside the controller's: thin 1–99 %, thick 25–75 %, a tick at the median."""
    from matplotlib.ticker import PercentFormatter

    (lo, hi), (q1, q3), mid = TYRE_QUANTILES
    ticks, labels = [], []
    for a, side in enumerate(("rear", "front")):
        for b, (other, c) in enumerate(((ref, REFERENCE_COLOUR), (run, colour))):
            if other is None:
                continue
            res = other.result
            ratio = _tyre_ratio(res, side)[res.t >= res.t[0] + other.skip]
            y = 2.5 * a + b
            qs = np.quantile(ratio, [lo, q1, mid, q3, hi])
            ax.hlines(y, qs[0], qs[4], color=c, lw=1.5)
            ax.hlines(y, qs[1], qs[3], color=c, lw=7)
            ax.plot([qs[2]], [y], "|", color="k", ms=10, mew=1.5)
            ax.plot([ratio.min(), ratio.max()], [y, y], ".", color=c, ms=4)
            ticks.append(y)
            labels.append(side if b == 1 or ref is None else "")
    ax.axvline(0.0, color="k", lw=0.6)
    ax.axvline(-1.0, color="crimson", ls="--", lw=1)
    ax.set_yticks(ticks, labels, fontsize=8)
    ax.xaxis.set_major_formatter(PercentFormatter(1.0, decimals=0))
    ax.set_ylim(-0.8, 4.3)
    ax.grid(False, axis="y")


def _tyre_limits(axes) -> None:
    """The tyre panels' common x range: the data's (and zero), widened to lift-off only
    when a run comes near it; otherwise an arrow at the left edge says where it is."""
    lows, highs = [], []
    for ax in axes:
        for line in ax.get_lines():
            x = np.asarray(line.get_xdata(), dtype=float)
            if x.size > 1 and np.ptp(x) > 0:  # a run's extremes, not a vertical marker line
                lows.append(x.min())
                highs.append(x.max())
    if not lows:
        return
    low, high = min(min(lows), 0.0), max(max(highs), 0.0)
    pad = 0.08 * (high - low or 1.0)
    near = low - pad <= -0.85  # a wheel close to leaving the road: show the line itself
    axes[0].set_xlim(min(low - pad, -1.05) if near else low - pad, high + pad)
    if not near:
        for ax in axes:
            ax.annotate(
                "← lift-off at −100 %",
                (0.02, 0.97),
                xycoords="axes fraction",
                ha="left",
                va="top",
                fontsize=7,
                color="crimson",
            )


def plot_scorecard_bars(
    runs: dict[str, ClosedLoopResult], path: str | Path | None = None, reference: str = "passive"
):
    """The main scores of every controller, one panel per score, relative to ``reference``.

    A bar per controller (its colour of the comparison plot, the value
    written on it); an infeasible run's bar is hatched and says so.
    """
    ref = runs.get(reference)
    names = list(runs)
    colours = controller_colours(names, reference)
    fig, axes = new_figure(
        path, nrows=2, ncols=3, figsize=(13, 6.6 + 0.12 * len(names)), squeeze=False
    )
    base = ref.scorecard.as_dict() if ref else {}
    x = np.arange(len(names))
    for ax, (key, title) in zip(axes.ravel(), BAR_METRICS):
        values = []
        for name in names:
            v = runs[name].scorecard.as_dict()[key]
            values.append(v / base[key] if base.get(key) else v * display_scale(key))
        hatch = ["//" if runs[n].infeasible else None for n in names]
        bars = ax.bar(x, values, 0.7, color=[colours[n] for n in names], edgecolor="k", lw=0.5)
        for bar, h in zip(bars, hatch):
            bar.set_hatch(h)
        for xi, v, name in zip(x, values, names):
            text = f"{v:.2f}" + ("\ninfeasible" if runs[name].infeasible else "")
            ax.annotate(
                text,
                (xi, v),
                xytext=(0, 2),
                textcoords="offset points",
                ha="center",
                va="bottom",
                fontsize=7,
            )
        if base.get(key):
            ax.axhline(1.0, color="k", lw=0.8)
            ax.set_ylabel(f"ratio to {reference} [—]")
        else:
            ax.set_ylabel(f"[{display_unit(key) or '—'}]")
        ax.set_ylim(0, 1.18 * max([*values, 1e-12]))
        ax.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
        if base.get(key):  # what 1 stands for
            unit = display_unit(key)
            value = base[key] * display_scale(key)
            title = f"{title}\n({reference}: {value:.3g} {unit})"
        ax.set_title(title, fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
        ax.grid(False, axis="x")
    what = f"relative to {reference} (1 = as {reference}; lower is better)" if ref else "values"
    fig.suptitle(f"ride scorecard, {what}", fontsize=11)
    return finish(fig, path)


class ReportInterrupted(KeyboardInterrupt):
    """Ctrl-C while a report was written: ``written`` files are in place, ``cut`` are not
    (the report says so, in ``scorecard.md`` and ``INCOMPLETE``)."""

    def __init__(self, written: Sequence[str], cut: Sequence[str]) -> None:
        super().__init__(f"report cut short: {', '.join(cut)} not written")
        self.written, self.cut = list(written), list(cut)


class ReportNotWritten(OSError):
    """A report only partly written (a full disk, a folder made read-only): ``written``
    files are in place, ``cut`` are not, and the report says so where it could."""

    def __init__(self, written: Sequence[str], cut: Sequence[str], why: str, out: Path) -> None:
        kept = ", ".join(written) or "nothing"
        super().__init__(
            f"cannot write the report in {out} ({why}): {kept} written, {', '.join(cut)} not"
        )
        self.written, self.cut = list(written), list(cut)


def write_report(
    runs: dict[str, ClosedLoopResult],
    out_dir: str | Path,
    title: str = "",
    reference: str = "passive",
    missing: Sequence[str] = (),
    interrupt: InterruptGuard | None = None,
) -> dict[str, Path]:
    """Write scorecard.csv, scorecard.md, index.html, comparison.png and scorecard.png to
    ``out_dir``.

    The tables and the page (:mod:`scenarios.experiments.report_page`, which
    links the plots) go first, then each plot: every piece is written into a fresh
    folder inside ``out_dir`` and moved into place by an atomic rename as it
    is done, under a lock on ``out_dir`` (once two runs writing there at once
    are done, it holds one run's whole report).  Nothing else in ``out_dir``
    is touched.  ``missing`` names controllers that did not finish (an
    interrupted run): the report then says it is incomplete, in
    ``scorecard.md`` (and the page) and in a file ``INCOMPLETE``.

    Ctrl-C (through ``interrupt``, or a guard of its own) is looked at between
    the pieces: the pieces written stay, the report is marked incomplete with
    the ones cut, and :class:`ReportInterrupted` is raised; an OSError (a full
    disk) does the same with :class:`ReportNotWritten`.  The plots of an older
    report are removed with its tables, never left beside new ones.
    """
    out = check_output_folder(out_dir, "report folder")
    out.mkdir(parents=True, exist_ok=True)
    plots = list(PLOT_FILES) if runs else []
    owned = contextlib.nullcontext(interrupt) if interrupt is not None else InterruptGuard()
    with owned as guard, _folder_lock(out):
        staging = Path(tempfile.mkdtemp(prefix=".report.", dir=out))
        written: list[str] = []
        try:
            _write_tables(runs, staging, title, reference, missing)
            _swap_in(staging, out, TABLE_FILES + tuple(PLOT_FILES))  # old plots go too
            written += [name for name in TABLE_FILES if (out / name).exists()]
            for name in plots:
                guard.check()
                PLOT_FILES[name](runs, staging / name, reference)
                _swap_in(staging, out, (name,))
                written.append(name)
        except (KeyboardInterrupt, OSError) as exc:
            stopped = isinstance(exc, KeyboardInterrupt)
            why = "interrupted" if stopped else f"{exc.strerror or exc}"
            cut = [name for name in plots if name not in written]
            if not written:
                cut = [*TABLES, *cut]
            with contextlib.suppress(OSError):  # on a full disk even the mark may not fit
                if not written:  # what is there is an older report's
                    (out / INCOMPLETE).write_text(
                        f"{why} before this comparison's report was written: any other "
                        "file here is from an earlier one\n"
                    )
                else:  # the tables are in: they say what is missing
                    _write_tables(runs, staging, title, reference, missing, cut, why)
                    _swap_in(staging, out, TABLE_FILES)
            if stopped:
                raise ReportInterrupted(written, cut) from None
            raise ReportNotWritten(written, cut, why, out) from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {k: out / name for k, name in REPORT_FILES.items() if (out / name).exists()}


#: The files of a report folder, by role.
REPORT_FILES = {
    "csv": "scorecard.csv",
    "markdown": "scorecard.md",
    "page": "index.html",
    "comparison": "comparison.png",
    "bars": "scorecard.png",
}
#: The marker of a report that does not hold everything planned.
INCOMPLETE = "INCOMPLETE"
#: The tables of a report and its page (written first, together).
TABLES = (REPORT_FILES["csv"], REPORT_FILES["markdown"], REPORT_FILES["page"])
#: The tables and page of a report, with its marker.
TABLE_FILES = (*TABLES, INCOMPLETE)
#: The plots of a report, each drawn by its function of (runs, path, reference).
PLOT_FILES = {
    REPORT_FILES["comparison"]: lambda runs, path, reference: plot_comparison(
        runs, path, reference=reference
    ),
    REPORT_FILES["bars"]: plot_scorecard_bars,
}


def _write_tables(
    runs, folder: Path, title: str, reference: str, missing, cut=(), why="interrupted"
) -> None:
    """scorecard.csv, scorecard.md, index.html (and INCOMPLETE, if anything is missing)
    into ``folder``; the page links the figures planned and not ``cut``."""
    write_records_csv(to_records(runs), folder / REPORT_FILES["csv"], display=True)
    notes = []
    if missing:
        notes.append(
            f"**Incomplete**: interrupted before {', '.join(missing)} finished; "
            f"{len(runs)} controller(s) below."
        )
    if cut:
        notes.append(f"**Incomplete**: {why} while writing; {', '.join(cut)} not written.")
    if notes:
        lines = [f"not run: {', '.join(missing)}"] if missing else []
        lines += [f"not written ({why}): {', '.join(cut)}"] if cut else []
        (folder / INCOMPLETE).write_text("incomplete; " + "; ".join(lines) + "\n")
    warnings = warnings_for(runs)
    warn = "".join(f"\n- warning: {line}" for line in warnings)
    table = report_table(runs, reference)
    md = (
        (f"# {title}\n\n" if title else "")
        + "".join(note + "\n\n" for note in notes)
        + table.markdown()
        + "\n"
        + (warn + "\n" if warn else "")
    )
    (folder / REPORT_FILES["markdown"]).write_text(md)
    skips = {run.skip for run in runs.values()}
    conditions = [f"first {s:g} s left out of the scores" for s in sorted(skips)]
    if reference in runs:
        conditions.append(f"Δa_w and the figures' ratios are against {reference}")
    figures = [name for name in PLOT_FILES if runs and name not in cut]
    write_page(
        folder / REPORT_FILES["page"],
        table,
        title,
        conditions,
        [note.replace("**", "") for note in notes],
        warnings,
        figures,
        reference if reference in runs else None,
    )


@contextlib.contextmanager
def _folder_lock(out: Path):
    """An exclusive lock on the report folder itself: no lock file is left behind.

    A POSIX advisory lock on the folder (Linux and macOS lock directories
    too); no lock elsewhere.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _swap_in(staging: Path, out: Path, names: Sequence[str]) -> None:
    """Move the files ``names`` of ``staging`` into ``out``; drop those it lacks."""
    for name in names:
        new = staging / name
        if new.exists():
            new.chmod(0o666 & ~_umask())
            os.replace(new, out / name)
        elif (out / name).exists():  # e.g. an old INCOMPLETE, or plots of an empty run
            (out / name).unlink()
