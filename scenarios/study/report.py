"""A study's report folder: the summary as CSV and Markdown, and its pictures.

``distributions.png`` — each controller's a_w over the study's points (box
plot, points on top); ``pareto.png`` — a_w against rear tyre-load RMS, each
run coloured by its force RMS, the non-dominated runs joined;
``sensitivity.png`` — mean a_w with its 95 % band against every swept
parameter that is not a seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from scenarios.study.spec import CASE_COLUMN
from scenarios.study.summary import METRICS, axis_columns, case_summary, summarize
from suspension.plot_style import finish, new_figure, style_axes
from suspension.tables import Table

SEED_AXES = ("road.seed",)


def _mean_ci(row) -> str:
    """ "mean [low, high]", or the mean alone where there is no interval (one run)."""
    if np.isfinite(row["ci_low"]):
        return f"{row['mean']:.4g} [{row['ci_low']:.4g}, {row['ci_high']:.4g}]"
    return f"{row['mean']:.4g}"


def summary_table(summary: pd.DataFrame, reference: str = "passive") -> Table:
    """Per controller: every metric's mean [95 % CI], and a_w against the reference."""
    metrics = list(METRICS)
    table = Table(
        ["controller", "runs", *(METRICS[m] for m in metrics), f"Δa_w vs {reference} [95 % CI]"],
        align_first_left=True,
    )
    for name, part in summary.groupby("controller", sort=False):
        cells = [name, str(int(part["n"].iloc[0]))]
        by = part.set_index("metric")
        for m in metrics:
            cells.append(_mean_ci(by.loc[m]))
        a = by.loc["a_w"]
        rel = a.get("rel_mean", np.nan)
        flagged = int(a.get("infeasible_runs", 0) or 0)
        if flagged:  # no performance figure: the flag, never a percentage
            cells.append(f"infeasible in {flagged} of {int(a['n'])} runs")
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
    ok = results[results["error"] == ""]
    names = list(dict.fromkeys(ok["controller"]))
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(max(6, 1.3 * len(names)), 4.5))
    data = [ok.loc[ok["controller"] == n, metric].to_numpy() for n in names]
    ax.boxplot(data, tick_labels=names, showmeans=True)
    for i, d in enumerate(data, 1):
        ax.plot(np.full(d.size, i) + np.linspace(-0.12, 0.12, d.size), d, ".", alpha=0.5)
    ax.set_ylabel(METRICS.get(metric, metric))
    ax.set_title(f"{metric} over {len(data[0]) if data else 0} points per controller")
    style_axes(ax)
    return finish(fig, path)


def plot_pareto(results: pd.DataFrame, path=None):
    ok = results[results["error"] == ""]
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(7, 5))
    sc = ax.scatter(
        ok["tyre_load_rms_rear"], ok["a_w"], c=ok["actuator_rms"] / 1e3, cmap="viridis", s=18
    )
    front = _pareto_front(ok[["tyre_load_rms_rear", "a_w"]].to_numpy())
    ax.plot(*front.T, "k--", lw=0.8, label="non-dominated")
    for name, part in ok.groupby("controller", sort=False):
        ax.annotate(name, (part["tyre_load_rms_rear"].mean(), part["a_w"].mean()), fontsize=8)
    fig.colorbar(sc, ax=ax, label="force RMS [kN]")
    ax.set_xlabel("rear tyre-load RMS / static")
    ax.set_ylabel("a_w [m/s²]")
    ax.set_title("comfort against road holding")
    style_axes(ax)
    return finish(fig, path)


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


def _line_styles(names: list[str]) -> dict[str, tuple[str, str, str]]:
    """(colour, line style, marker) by controller: distinct for up to 40 controllers.

    The ten default colours, then the same colours dashed with another
    marker, and so on: the default cycle alone repeats after ten, and two
    controllers would share a line.
    """
    colors = [f"C{i}" for i in range(10)]
    variants = [("-", "o"), ("--", "s"), (":", "^"), ("-.", "D")]
    return {
        name: (colors[i % 10], *variants[(i // 10) % len(variants)]) for i, name in enumerate(names)
    }


def plot_sensitivity(results: pd.DataFrame, path=None, metric: str = "a_w"):
    """Mean and 95 % band of ``metric`` against every numeric swept parameter (or None).

    One panel per parameter and per value of the other swept parameters
    (up to four), so that a sweep over speed is not pooled across road
    classes; seeds are what the band is taken over.
    """
    ok = results[results["error"] == ""]
    swept = swept_axes(ok)
    panels = []
    for axis in (a for a in swept if pd.api.types.is_numeric_dtype(ok[a])):
        others = [a for a in swept if a != axis]
        groups = list(ok.groupby(others, sort=True)) if others else [((), ok)]
        if len(groups) > 4:
            groups = [((), ok)]
        for key, part in groups:
            key = key if isinstance(key, tuple) else (key,)
            where = ", ".join(f"{a} = {v}" for a, v in zip(others, key)) if key else ""
            panels.append((axis, where, part))
    if not panels:
        return None
    cols = min(len(panels), 3)
    rows = -(-len(panels) // cols)
    fig, grid = new_figure(
        path, nrows=rows, ncols=cols, figsize=(5.2 * cols, 4.0 * rows), squeeze=False
    )
    styles = _line_styles(list(dict.fromkeys(ok["controller"])))
    for ax, (axis, where, part) in zip(grid.ravel(), panels):
        summary = summarize(part, by=axis)
        for name, lines in summary[summary["metric"] == metric].groupby("controller", sort=False):
            lines = lines.sort_values(axis)
            color, line, marker = styles[name]
            ax.plot(lines[axis], lines["mean"], ls=line, marker=marker, color=color, label=name)
            ax.fill_between(lines[axis], lines["ci_low"], lines["ci_high"], color=color, alpha=0.15)
        ax.set_xlabel(axis)
        ax.set_ylabel(METRICS.get(metric, metric))
        ax.set_title(f"{metric} against {axis}" + (f" ({where})" if where else ""), fontsize=9)
    for ax in grid.ravel()[len(panels) :]:
        ax.set_visible(False)
    style_axes(*grid.ravel()[: len(panels)])
    return finish(fig, path)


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


def axis_table(summary: pd.DataFrame, axis: str, metric: str = "a_w") -> Table:
    """``metric`` mean [95 % CI] per controller (rows) and value of ``axis`` (columns)."""
    part = summary[(summary["axis"] == axis) & (summary["metric"] == metric)]
    values = list(dict.fromkeys(part["value"]))
    table = Table(["controller", *(f"{axis} = {v}" for v in values)], align_first_left=True)
    for name, rows in part.groupby("controller", sort=False):
        by = rows.set_index("value")
        table.add([name, *(_mean_ci(by.loc[v]) for v in values)])
    return table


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
    of every swept parameter; summary.md the overall table and, per swept
    parameter, a_w by value.
    """
    if CASE_COLUMN in results:
        return _write_case_report(results, out, title, reference)
    full = per_axis_summary(results, reference)
    files = _report_files(out)
    full.to_csv(files["summary_csv"], index=False)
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
