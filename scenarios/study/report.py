"""A study's report folder: the summary as CSV and Markdown, and its pictures.

``distributions.png`` — each controller's a_w over the study's points (box
plot, points on top); ``pareto.png`` — a_w against rear tyre-load RMS, each
run in its controller's colour and marker, each controller's mean labelled
at its point, the non-dominated means joined; ``sensitivity.png`` — mean a_w
with its 95 % interval against every swept parameter that is not a seed, at
most six lines a panel (the reference in each).

The tables and summary.csv are in display units, each CSV column's (or
metric's) unit in its name (:mod:`suspension.tables`); results.parquet
stays in SI.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from scenarios.study.spec import CASE_COLUMN
from scenarios.study.summary import (
    METRICS,
    axis_columns,
    case_summary,
    display_summary,
    feasible_runs,
    summarize,
)
from suspension.plot_style import (
    PALETTE_SIZE,
    REFERENCE_COLOUR,
    controller_colours,
    finish,
    new_figure,
)
from suspension.tables import Table, display_scale

SEED_AXES = ("road.seed",)
#: Most lines in one panel of the sensitivity plot (the reference's among them).
MAX_LINES = 6
#: Units of the road keys a study can sweep.
_ROAD_UNITS = {
    "speed": "m/s",
    "reference_speed": "m/s",
    "length": "m",
    "height": "m",
    "depth": "m",
    "start": "m",
    "edge": "m",
    "sample_interval": "m",
    "seed": "—",
    "n_waves": "—",
    "class": "—",
}


def axis_unit(axis: str) -> str:
    """The unit of a study axis ("—" for a pure number, "" where none is known).

    ``road.speed`` m/s, ``truck.payload`` kg, ``truck.<parameter>`` the
    parameter's unit, ``conditions.<setting>`` the setting's,
    ``plant.<parameter>`` a relative error (—), ``<controller>.<weight>`` a
    design weight (—).
    """
    group, _, key = axis.partition(".")
    if group == "road":
        return _ROAD_UNITS.get(key, "")
    if key in ("payload", "load_mass"):
        return "kg"
    if group == "truck":
        from suspension.truck.parameters import TruckParameters

        return TruckParameters.describe().get(key, ("—",))[0] if key != "levelled" else "—"
    if group == "plant":
        return "—"  # a relative error of the parameter
    if group == "conditions":
        from scenarios.loop.settings import SETTINGS

        return SETTINGS[key].unit if key in SETTINGS else ""
    return "—" if key else ""  # a controller's design weight


def axis_label(axis: str) -> str:
    """``axis`` with its unit, as a plot's axis or a table's header names it."""
    unit = axis_unit(axis)
    if axis.startswith("plant.") and axis != "plant.payload":
        return f"{axis} (relative error) [—]"
    return f"{axis} [{unit}]" if unit else axis


def _mean_ci(row, scale: float = 1.0) -> str:
    """ "mean [low, high]" (times ``scale``: display units), or the mean alone where there
    is no interval (one run)."""
    mean, low, high = (scale * row[k] for k in ("mean", "ci_low", "ci_high"))
    if np.isfinite(low):
        return f"{mean:.4g} [{low:.4g}, {high:.4g}]"
    return f"{mean:.4g}"


def summary_table(summary: pd.DataFrame, reference: str = "passive") -> Table:
    """Per controller: every metric's mean [95 % CI], and a_w against the reference."""
    metrics = list(METRICS)
    table = Table(
        ["controller", "runs", *(METRICS[m] for m in metrics), f"Δa_w vs {reference} [95 % CI]"],
        align_first_left=True,
    )
    for name, part in summary.groupby("controller", sort=False):
        cells = [name, str(int(part["runs"].iloc[0]))]
        if int(part["runs"].iloc[0]) == 0:  # every run of it failed (summarize)
            table.add([*cells, *("—" for _ in metrics), "every run failed"])
            continue
        by = part.set_index("metric")
        for m in metrics:
            cells.append(_mean_ci(by.loc[m], display_scale(m)))
        a = by.loc["a_w"]
        rel = a.get("rel_mean", np.nan)
        flagged = int(a.get("infeasible_runs", 0) or 0)
        if flagged:  # no performance figure: the flag, never a percentage
            cells.append(f"infeasible in {flagged} of {int(a['runs'])} runs")
        elif name != reference and np.isfinite(rel):
            lo, hi = (100 * a[k] / a["ref_mean"] for k in ("diff_ci_low", "diff_ci_high"))
            ci = f"[{lo:+.1f}, {hi:+.1f}]" if np.isfinite(lo) else "(one pair: no interval)"
            cells.append(f"{rel:+.1f} % {ci}")
        elif name != reference and np.isfinite(a.get("ref_mean", np.nan)):
            cells.append(f"— ({reference} a_w is noise)")
        else:
            cells.append("")
        table.add(cells)
    return table


def plot_distributions(results: pd.DataFrame, path=None, metric: str = "a_w"):
    """Each controller's ``metric`` over the study's points: a box (the mean a triangle)
    over its feasible runs, those on top in the controller's colour, and its infeasible
    runs (no performance figure, in no box) as grey crosses."""
    done = results[results["error"] == ""]
    ok = feasible_runs(done)
    flagged = done.drop(index=ok.index)
    names = list(dict.fromkeys(done["controller"]))
    colours = controller_colours(names)
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(max(6, 0.9 * len(names) + 2), 4.8))
    scale = display_scale(metric)
    data = [scale * ok.loc[ok["controller"] == n, metric].to_numpy() for n in names]
    ax.boxplot(
        data,
        tick_labels=names,
        showmeans=True,
        medianprops={"color": "black"},
        meanprops={"marker": "^", "markerfacecolor": "white", "markeredgecolor": "black"},
        flierprops={"marker": ""},  # every point is drawn on top anyway
    )
    for i, (d, name) in enumerate(zip(data, names), 1):
        x = np.full(d.size, i) + np.linspace(-0.12, 0.12, d.size)
        ax.plot(x, d, ".", color=colours[name], alpha=0.7)
        cut = scale * flagged.loc[flagged["controller"] == name, metric].to_numpy()
        if cut.size:
            ax.plot(np.full(cut.size, i), cut, "x", color="0.55", label="infeasible runs")
    ax.set_ylabel(METRICS.get(metric, metric))
    ax.set_xlabel("controller")
    ax.tick_params(axis="x", labelrotation=30 if len(names) > 6 else 0)
    ax.set_title(
        f"{metric} over {(done['controller'] == names[0]).sum() if names else 0} points "
        "per controller\n"
        "(box: quartiles, line: median, triangle: mean,\ndots: the runs"
        + (", x: infeasible runs, in no box)" if len(flagged) else ")"),
        fontsize=9,
    )
    ax.grid(True, axis="y", alpha=0.3)
    ax.grid(False, axis="x")
    return finish(fig, path)


def plot_pareto(results: pd.DataFrame, path=None):
    """Comfort (a_w) against road holding (rear tyre-load RMS), one colour and marker
    per controller; each controller's mean a large marker labelled beside it, the
    non-dominated means joined; the legend (with each force RMS) outside the data.

    Infeasible runs (diverged, or held by the saturation) are drawn as grey crosses
    and counted in no mean: their scores are no performance figure.  The front is
    over the means, not single runs, so that a run is not "non-dominated" only
    because its seed's road was smoother.
    """
    done = results[results["error"] == ""]
    ok = feasible_runs(done)
    flagged = done.drop(index=ok.index)
    names = list(dict.fromkeys(done["controller"]))
    colours = controller_colours(names)
    markers = "osD^vP*Xh<>p"
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(9.5, 5.6))
    if len(flagged):
        ax.scatter(
            flagged["tyre_load_rms_rear"],
            flagged["a_w"],
            s=22,
            color="0.55",
            marker="x",
            label=f"infeasible runs ({len(flagged)}: in no mean)",
            zorder=2,
        )
    centres = []
    for i, name in enumerate(names):
        part = ok[ok["controller"] == name]
        if part.empty:
            continue
        marker = markers[i % len(markers)]
        force = 1e-3 * float(part["actuator_rms"].mean())
        ax.scatter(
            part["tyre_load_rms_rear"],
            part["a_w"],
            s=16,
            color=colours[name],
            marker=marker,
            alpha=0.55,
            label=f"{name} (force RMS {force:.1f} kN)",
            zorder=2,
        )
        centre = (float(part["tyre_load_rms_rear"].mean()), float(part["a_w"].mean()))
        ax.scatter(*centre, s=90, color=colours[name], marker=marker, edgecolor="k", zorder=3)
        centres.append((name, centre))
    if centres:
        front = _pareto_front(np.array([c for _, c in centres]))
        ax.plot(*front.T, "k--", lw=0.8, label="non-dominated means", zorder=1)
    ax.set_xlabel("rear tyre-load RMS [of static load]")
    ax.set_ylabel("a_w [m/s²]")
    ax.set_title("comfort against road holding (lower left is better; large: each mean)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    _label_points(ax, centres)
    return finish(fig, path)


def _label_points(ax, centres, fontsize: float = 8.0) -> None:
    """Each name beside its point, joined to it by a thin line, at the first place
    around it (nearest first) where it covers no other label and no other point."""
    ax.figure.canvas.draw()  # the layout settled: data to pixels as they will be drawn
    px = ax.figure.dpi / 72.0  # pixels per point
    width = lambda text: 0.62 * fontsize * len(text) * px  # a text's rough extent
    height = 1.3 * fontsize * px
    where = [ax.transData.transform(c) for _, c in centres]
    marks = [(x - 7 * px, y - 7 * px, x + 7 * px, y + 7 * px) for x, y in where]
    directions = [(1, 0.6), (1, -0.6), (-1, 0.6), (-1, -0.6), (0.4, 1.4), (0.4, -1.4), (1, 0)]
    candidates = [(r * dx, r * dy) for r in (12, 24, 38, 54) for dx, dy in directions]
    taken: list[tuple[float, float, float, float]] = []

    def free(box, own):
        others = taken + [m for i, m in enumerate(marks) if i != own]
        return not any(
            box[0] < o[2] and o[0] < box[2] and box[1] < o[3] and o[1] < box[3] for o in others
        )

    for i, ((name, point), (x, y)) in enumerate(zip(centres, where)):
        chosen, box = candidates[0], None
        for dx, dy in candidates:
            left = x + dx * px if dx >= 0 else x + dx * px - width(name)
            trial = (left, y + dy * px - height / 2, left + width(name), y + dy * px + height / 2)
            if free(trial, i):
                chosen, box = (dx, dy), trial
                break
        dx, dy = chosen
        if box is None:  # no free place: the first, as before
            left = x + dx * px
            box = (left, y + dy * px - height / 2, left + width(name), y + dy * px + height / 2)
        taken.append(box)
        ax.annotate(
            name,
            point,
            xytext=(dx, dy),
            textcoords="offset points",
            ha="left" if dx >= 0 else "right",
            va="center",
            fontsize=fontsize,
            arrowprops={"arrowstyle": "-", "lw": 0.6, "color": "0.3", "shrinkA": 0, "shrinkB": 4},
            zorder=4,
        )


def _pareto_front(points: np.ndarray) -> np.ndarray:
    """The points no other point beats in both coordinates (lower is better), sorted."""
    pts = points[np.all(np.isfinite(points), axis=1)]
    order = pts[np.argsort(pts[:, 0])]
    front, best = [], np.inf
    for p in order:
        if p[1] < best:
            front.append(p)
            best = p[1]
    return np.array(front).reshape(-1, 2)


def _line_styles(names: list[str]) -> dict[str, tuple[object, str, str]]:
    """(colour, line style, marker) by controller: distinct for every controller.

    The colours of :func:`~suspension.plot_style.controller_colours` (the
    reference grey, 24 others), the line style and marker changing with each
    round of them: no two controllers share a line.
    """
    colours = controller_colours(names)
    variants = [("-", "o"), ("--", "s"), (":", "^"), ("-.", "D")]
    others = [n for n in names if n != "passive"]
    out = {"passive": (REFERENCE_COLOUR, "-", "o")} if "passive" in names else {}
    for i, name in enumerate(others):
        out[name] = (colours[name], *variants[(i // PALETTE_SIZE) % len(variants)])
    return out


def line_groups(names: list[str], reference: str = "passive", most: int = MAX_LINES):
    """The controllers in groups of at most ``most`` lines, ``reference`` in each.

    A family of designs (the names' part before the first "-": ``lqg``,
    ``lqg-robust``, ``lqg-scheduled``) stays together where it fits; the
    families are packed into as few groups as hold them.
    """
    room = most - 1 if reference in names else most
    families: dict[str, list[str]] = {}
    for name in names:
        if name != reference:
            families.setdefault(name.split("-")[0], []).append(name)
    groups: list[list[str]] = []
    for members in families.values():
        for k in range(0, len(members), room):
            chunk = members[k : k + room]
            fits = [g for g in groups if len(g) + len(chunk) <= room]
            if fits:
                fits[0].extend(chunk)
            else:
                groups.append(list(chunk))
    if not groups:
        groups = [[]]
    return [([reference] if reference in names else []) + g for g in groups]


def plot_sensitivity(results: pd.DataFrame, path=None, metric: str = "a_w"):
    """Mean and 95 % band of ``metric`` against every numeric swept parameter (or None).

    One row of panels per parameter and per value of the other swept
    parameters (up to four), so that a sweep over speed is not pooled across
    road classes; seeds are what the band is taken over.  The controllers are
    split over the row's panels, at most :data:`MAX_LINES` lines a panel
    (the reference in each, in grey), each with its own colour; a legend
    beside each panel, outside its data.
    """
    ok = results[results["error"] == ""]
    swept = swept_axes(ok)
    names = list(dict.fromkeys(ok["controller"]))
    groups = line_groups(names)
    panels = []
    for axis in (a for a in swept if pd.api.types.is_numeric_dtype(ok[a])):
        others = [a for a in swept if a != axis]
        parts = list(ok.groupby(others, sort=True)) if others else [((), ok)]
        if len(parts) > 4:
            parts = [((), ok)]
        for key, part in parts:
            key = key if isinstance(key, tuple) else (key,)
            where = ", ".join(f"{a} = {v}" for a, v in zip(others, key)) if key else ""
            panels.append((axis, where, part))
    if not panels:
        return None
    # a row of panels per parameter slice, one panel per group of lines; with one
    # group, the slices wrap three to a row
    cells = [(p, g) for p in range(len(panels)) for g in range(len(groups))]
    cols = len(groups) if len(groups) > 1 else min(len(panels), 3)
    rows = -(-len(cells) // cols)
    fig, grid = new_figure(
        path, nrows=rows, ncols=cols, figsize=(6.4 * cols, 3.9 * rows), squeeze=False
    )
    styles = _line_styles(names)
    scale = display_scale(metric)
    summaries = {}
    for ax, (p, g) in zip(grid.ravel(), cells):
        axis, where, part = panels[p]
        if p not in summaries:
            summary = summarize(part, by=axis)
            summaries[p] = summary[summary["metric"] == metric]
        summary = summaries[p]
        values = part[axis].to_numpy(dtype=float)
        log = values.min() > 0 and values.max() / values.min() >= 20  # a log-spaced sweep
        shown = [n for n in groups[g] if (summary["controller"] == n).any()]
        for k, name in enumerate(shown):
            lines = summary[summary["controller"] == name].sort_values(axis)
            color, line, marker = styles[name]
            # each series a little beside the others: the intervals do not hide each other
            x = _dodge(lines[axis].to_numpy(dtype=float), k, len(shown), values, log)
            mean = scale * lines["mean"].to_numpy(dtype=float)
            low = mean - scale * lines["ci_low"].to_numpy(dtype=float)
            high = scale * lines["ci_high"].to_numpy(dtype=float) - mean
            ax.errorbar(
                x,
                mean,
                yerr=np.nan_to_num(np.vstack([low, high])),
                ls=line,
                marker=marker,
                ms=5,
                color=color,
                label=name,
                lw=2.0 if name == "passive" else 1.4,
                capsize=3,
                elinewidth=0.9,
            )
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(axis_label(axis))
        ax.set_ylabel(METRICS.get(metric, metric))
        ax.set_title(f"{metric} against {axis}" + (f" ({where})" if where else ""), fontsize=9)
        ax.grid(True, which="major", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    for ax in grid.ravel()[len(cells) :]:
        ax.set_visible(False)
    if len(groups) > 1:  # the panels of a row show one slice: one scale
        for r in range(rows):
            limits = [grid[r, c].get_ylim() for c in range(cols)]
            for c in range(cols):
                grid[r, c].set_ylim(min(lo for lo, _ in limits), max(hi for _, hi in limits))
    fig.suptitle(f"mean {metric} and its 95 % interval over the seeds (bars)", fontsize=10)
    return finish(fig, path)


def _dodge(x: np.ndarray, k: int, n: int, values: np.ndarray, log: bool) -> np.ndarray:
    """``x`` moved by series ``k`` of ``n``'s share of 3 % of the axis's span (of its
    decades, on a log axis), the series centred on the true values."""
    shift = (k - (n - 1) / 2) * 0.03 / max(n, 1)
    if log:
        return x * 10 ** (shift * np.log10(values.max() / values.min()))
    return x + shift * (values.max() - values.min())


def swept_axes(results: pd.DataFrame) -> list[str]:
    """The parameters a study varies, seeds aside."""
    return [a for a in axis_columns(results) if a not in SEED_AXES and results[a].nunique() > 1]


def per_axis_summary(results: pd.DataFrame, reference: str = "passive") -> pd.DataFrame:
    """The overall summary (axis "all") and one per value of every swept parameter."""
    frames = [summarize(results, reference).assign(axis="all", value="")]
    for axis in swept_axes(results):
        part = summarize(results, reference, by=axis).rename(columns={axis: "value"})
        frames.append(part.assign(axis=axis))
    out = pd.concat(frames, ignore_index=True)
    return out[["axis", "value", *[c for c in out.columns if c not in ("axis", "value")]]]


def _value(v) -> str:
    """An axis value as a heading: six significant digits for a float (a log-spaced
    axis gives 3.1622776601683795; a payload of 11515 stays 11515), else the value."""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def axis_table(summary: pd.DataFrame, axis: str, metric: str = "a_w") -> Table:
    """``metric`` mean [95 % CI] per controller (rows) and value of ``axis`` (columns)."""
    part = summary[(summary["axis"] == axis) & (summary["metric"] == metric)]
    values = list(dict.fromkeys(part["value"]))
    unit = axis_unit(axis)
    unit = "" if unit in ("", "—") else f" {unit}"
    table = Table(
        ["controller", *(f"{axis} = {_value(v)}{unit}" for v in values)], align_first_left=True
    )
    for name, rows in part.groupby("controller", sort=False):
        by = rows.set_index("value")
        table.add([name, *(_axis_cell(by.loc[v], display_scale(metric)) for v in values)])
    return table


def _axis_cell(row: pd.Series, scale: float) -> str:
    """A cell of :func:`axis_table`: the mean [CI] of the feasible runs, and how many of
    the cell's runs were infeasible (all of them: no mean, the flag, never "nan")."""
    flagged, runs = int(row.get("infeasible_runs", 0) or 0), int(row["runs"])
    if flagged and flagged == runs:
        return f"infeasible in {flagged} of {runs} runs"
    if not np.isfinite(row["mean"]):
        return "—"
    cell = _mean_ci(row, scale)
    return f"{cell} ({flagged} of {runs} infeasible)" if flagged else cell


#: The case tables of a study with cases: column of case_summary, title, cell format.
CASE_TABLES = (
    ("a_w_change_pct", "Δa_w against passive (%, mean over the points)", "{:+.1f} %"),
    ("travel_peak_mm", "peak suspension travel (mm, either axle, worst point)", "{:.0f}"),
    ("tyre_change_pct", "tyre-load RMS against passive (%, worse axle)", "{:+.1f} %"),
    ("saturated_pct", "samples at the force limit (%, worst point)", "{:.1f}"),
)


def case_tables(cases: pd.DataFrame) -> list[tuple[str, Table]]:
    """(title, table) per :data:`CASE_TABLES` entry: cases as rows, controllers as columns.

    A controller infeasible at any point of a case shows ``infeasible (k/n)``
    in the Δa_w table, never a percentage; one whose plant was outside its
    declared range is marked ``†``.
    """
    names = list(dict.fromkeys(cases["controller"]))
    order = list(dict.fromkeys(cases[CASE_COLUMN]))
    by = cases.set_index([CASE_COLUMN, "controller"])
    out = []
    for column, title, fmt in CASE_TABLES:
        table = Table(["case", *names], align_first_left=True)
        for case in order:
            cells = [case]
            for name in names:
                if (case, name) not in by.index:
                    cells.append("")
                    continue
                r = by.loc[(case, name)]
                if column == "a_w_change_pct" and r["infeasible_runs"]:
                    cell = f"infeasible ({int(r['infeasible_runs'])}/{int(r['runs'])})"
                elif column == "a_w_change_pct" and name == "passive":
                    cell = "—"
                else:
                    cell = fmt.format(r[column]) if np.isfinite(r[column]) else "—"
                if column == "a_w_change_pct" and r["outside_range_runs"]:
                    cell += " †"
                cells.append(cell)
            table.add(cells)
        out.append((title, table))
    return out


#: Where the colour scales of the case maps end at least: the travel limit, 5 % saturation.
_CASE_SCALE_FLOOR = {"travel_peak_mm": 100.0, "saturated_pct": 5.0, "a_w_change_pct": 10.0}


def plot_cases(cases: pd.DataFrame, path=None):
    """The case tables as heat maps: one panel per quantity, cases down, controllers across."""
    names = list(dict.fromkeys(cases["controller"]))
    order = list(dict.fromkeys(cases[CASE_COLUMN]))
    by = cases.set_index([CASE_COLUMN, "controller"])
    # two panels a row: four side by side would make a strip no page can hold
    cols = 2 if len(names) > 3 else len(CASE_TABLES)
    rows = -(-len(CASE_TABLES) // cols)
    fig, axes = new_figure(
        path,
        nrows=rows,
        ncols=cols,
        figsize=(2.2 + 0.85 * len(names) * cols, rows * (1.3 + 0.3 * len(order))),
        squeeze=False,
    )
    cmaps = {"a_w_change_pct": "RdYlGn_r", "tyre_change_pct": "RdYlGn_r"}
    for ax, (column, title, fmt) in zip(axes.ravel(), CASE_TABLES):
        grid = np.array(
            [
                [by.loc[(c, n), column] if (c, n) in by.index else np.nan for n in names]
                for c in order
            ],
            dtype=float,
        )
        flagged = np.array(
            [
                [(c, n) in by.index and by.loc[(c, n), "infeasible_runs"] > 0 for n in names]
                for c in order
            ]
        )
        shown = np.where(flagged, np.nan, grid)
        finite = shown[np.isfinite(shown)]
        span = float(np.max(np.abs(finite))) if finite.size else 1.0
        # the scale of a quantity with a limit reaches the limit at least: pale is far from it
        span = max(span, _CASE_SCALE_FLOOR.get(column, 0.0), 1e-9)
        low = -span if column in cmaps else 0.0
        ax.imshow(shown, cmap=cmaps.get(column, "Blues"), vmin=low, vmax=span, aspect="auto")
        ax.grid(False)
        for i in range(len(order)):
            for j in range(len(names)):
                if flagged[i, j]:
                    text = "infeasible"
                elif np.isfinite(grid[i, j]):
                    text = fmt.format(grid[i, j]).replace(" %", "")
                else:
                    text = ""
                value = shown[i, j]
                share = (value - low) / (span - low) if np.isfinite(value) else 0.0
                # text on the dark ends of the scale in white
                dark = share > 0.8 or (column in cmaps and share < 0.2)
                color = "white" if dark else "black"
                ax.text(j, i, text, ha="center", va="center", fontsize=7, color=color)
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
        first = list(axes.ravel()).index(ax) % cols == 0
        ax.set_yticks(range(len(order)), order if first else [""] * len(order), fontsize=8)
        ax.set_title(title.replace(" (", "\n("), fontsize=9)
    return finish(fig, path)


def _report_files(out: Path) -> dict[str, Path]:
    return {
        "results": out / "results.parquet",
        "summary_csv": out / "summary.csv",
        "summary_md": out / "summary.md",
    }


def _failed(results: pd.DataFrame) -> pd.DataFrame:
    return results[results["error"] != ""] if "error" in results else results.iloc[:0]


def _failure_lines(failed: pd.DataFrame) -> list[str]:
    if not len(failed):
        return []
    lines = ["", f"{len(failed)} run(s) failed:", ""]
    return lines + [f"- {r.controller} at {r.key}: {r.error}" for r in failed.itertuples()]


def write_study_report(
    results: pd.DataFrame, out: Path, title: str = "", reference: str = "passive"
) -> dict[str, Path]:
    """summary.csv, summary.md and the pictures, beside results.parquet in ``out``.

    summary.csv holds the overall summary (``axis`` = "all") and one per value
    of every swept parameter, in display units (:func:`display_summary`:
    ``metric`` names the unit, ``travel_peak_rear_mm``); summary.md the
    overall table and, per swept parameter, a_w by value.
    """
    if CASE_COLUMN in results:
        return _write_case_report(results, out, title, reference)
    full = per_axis_summary(results, reference)
    files = _report_files(out)
    display_summary(full).to_csv(files["summary_csv"], index=False)
    overall = full[full["axis"] == "all"]
    failed = _failed(results)
    lines = [f"# {title}" if title else "# study", "", summary_table(overall, reference).markdown()]
    for axis in swept_axes(results):
        lines += [
            "",
            f"a_w (m/s²) by {axis}, mean [95 % CI]:",
            "",
            axis_table(full, axis).markdown(),
        ]
    lines += _failure_lines(failed)
    files["summary_md"].write_text("\n".join(lines) + "\n")
    if len(results) > len(failed):
        for key, plot in (
            ("distributions", plot_distributions),
            ("pareto", plot_pareto),
            ("sensitivity", plot_sensitivity),
        ):
            path = out / f"{key}.png"
            if plot(results, path) is not None:
                files[key] = path
            elif path.exists():  # an earlier run's picture this one does not draw
                path.unlink()
    return files


def _write_case_report(results: pd.DataFrame, out: Path, title: str, reference: str) -> dict:
    """The report of a study with cases: cases.csv, summary.md with the case tables, cases.png."""
    cases = case_summary(results, reference)
    files = _report_files(out)
    cases.to_csv(files["summary_csv"], index=False)
    failed = _failed(results)
    lines = [f"# {title}" if title else "# study"]
    for heading, table in case_tables(cases):
        lines += ["", f"{heading}:", "", table.markdown()]
    lines += [
        "",
        "infeasible: the loop diverged or was held by the saturation at some point of the "
        "case (no performance figure); †: the plant was outside the range the design "
        "declares.",
    ]
    lines += _failure_lines(failed)
    files["summary_md"].write_text("\n".join(lines) + "\n")
    stale = ("distributions", "pareto", "sensitivity")
    for key in stale:  # the pictures of a study without cases
        (out / f"{key}.png").unlink(missing_ok=True)
    if len(results) > len(failed):
        files["cases"] = out / "cases.png"
        plot_cases(cases, files["cases"])
    return files
