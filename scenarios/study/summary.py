"""What a study's results say: means, spreads, confidence intervals, paired differences.

Every controller of a study ran at the same points (the same road
realisations), so a controller's difference from the reference (passive) is
taken point by point — a paired comparison, whose confidence interval is
much narrower than the two unpaired ones would suggest.

What is random in a study is the road: where a study varies the road's seed
(:data:`REPLICATE`), the seeds are its independent replicates.  Its other axes
(a speed, a payload, a limit) are fixed conditions, so an interval rests on
one value per seed, the mean over that seed's other points: the runs at one
seed share their road, and a grid of conditions is no sample of them.  A
study without a seed axis (one road, or its axes sampled at random) has one
replicate per run.

The summaries are in SI, as the results are; :func:`display_summary` gives
the display units summary.csv holds (:mod:`suspension.tables`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from controllers import DESIGNS
from scenarios.study.spec import CASE_COLUMN
from suspension.lazy_modules import lazy_module
from suspension.tables import display_column, display_scale

#: SciPy's statistics (a quarter of a second to import), loaded when first used.
stats = lazy_module("scipy.stats")

#: Scores summarised (SI keys of the results), with their table headers: the tables
#: show them in display units (:mod:`suspension.tables`), named in the header.
METRICS = {
    "a_w": "a_w [m/s²]",
    "tyre_load_rms_rear": "tyre rms R [of static]",
    "tyre_load_rms_front": "tyre rms F [of static]",
    "travel_peak_rear": "travel R [mm]",
    "travel_peak_front": "travel F [mm]",
    "actuator_rms": "force rms [kN]",
}
CONFIDENCE = 0.95
SUMMARY_COLUMNS = (
    "controller",
    "metric",
    "runs",
    "n",
    "mean",
    "std",
    "ci_low",
    "ci_high",
    "diff_mean",
    "diff_ci_low",
    "diff_ci_high",
    "ref_mean",
    "rel_mean",
    "infeasible_runs",
)


#: A reference mean below this (in any metric's unit: m/s², m, N, or the tyre load's
#: fraction) is numerical noise: no relative change is given against it (as in compare).
NOISE = 1e-6


#: The axis whose values are a study's independent replicates: the road's seed.
REPLICATE = "road.seed"


def interval(values) -> tuple[float, float, float, float, int]:
    """(mean, standard deviation, CI low, CI high, n) with a Student-t interval."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return (np.nan,) * 4 + (0,)
    mean = float(x.mean())
    if n == 1:
        return mean, np.nan, np.nan, np.nan, 1
    sd = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * sd / np.sqrt(n)
    return mean, sd, mean - half, mean + half, n


def replicated(runs: pd.DataFrame, values: pd.Series) -> tuple[float, float, float, float, int]:
    """(mean, std, CI low, CI high, n) of ``values`` (one per row of ``runs``).

    The mean and standard deviation are those of the runs; the interval and n
    are over the replicates: one value per seed (its runs' mean) where ``runs``
    has the :data:`REPLICATE` column, else one per run.
    """
    values = pd.Series(np.asarray(values, dtype=float), index=runs.index)
    values = values[np.isfinite(values)]
    mean, sd, lo, hi, n = interval(values)
    if REPLICATE in runs and n > 0:
        per_seed = values.groupby(runs.loc[values.index, REPLICATE]).mean()
        centre, _, s_lo, s_hi, n = interval(per_seed)
        # the interval of the replicates' mean, about the runs' mean (equal where
        # every seed has as many runs)
        lo, hi = s_lo - centre + mean, s_hi - centre + mean
    return mean, sd, lo, hi, n


def own_axes(axes: list[str], controller: str) -> list[str]:
    """The axes that change a controller's run: all but the other designs' weights."""
    return [a for a in axes if a.split(".")[0] not in DESIGNS or a.split(".")[0] == controller]


def _distinct(runs: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """One row per distinct point of ``axes``: a single row when the run uses none
    (every row is then the same run)."""
    return runs.drop_duplicates(subset=axes) if axes else runs.iloc[:1]


def feasible_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs not flagged infeasible (all of them in a table without the flag)."""
    if "infeasible" not in runs:
        return runs
    return runs[runs["infeasible"].fillna("") == ""]


def axis_columns(results: pd.DataFrame) -> list[str]:
    """The point's parameter columns of a results table (a case's name among them)."""
    return [c for c in results.columns if "." in c or c == CASE_COLUMN]


def summarize(
    results: pd.DataFrame, reference: str = "passive", by: str | None = None
) -> pd.DataFrame:
    """One row per controller (and value of axis ``by``) and metric.

    Columns: runs; n, mean, std, ci_low, ci_high over the feasible runs (n
    and the interval over their replicates: see the module docstring), and —
    against ``reference`` at the same points, where both are feasible —
    diff_mean, diff_ci_low, diff_ci_high (absolute) and rel_mean (the mean
    difference over the reference's mean, per cent; NaN when that mean is below
    :data:`NOISE`); infeasible_runs, how many of the runs diverged or were held
    by the saturation: their scores are no performance figure, so no mean,
    interval or difference counts them.
    """
    ok = results[results["error"] == ""] if "error" in results else results
    # a controller whose every run failed keeps a row (runs 0): it must not vanish
    lost = [] if by is not None else list(dict.fromkeys(results["controller"]))
    lost = [
        {"controller": name, "metric": metric, "runs": 0, "n": 0, "infeasible_runs": 0}
        for name in lost
        if name not in set(ok["controller"])
        for metric in METRICS
    ]
    if ok.empty:  # every run failed: nothing to summarise
        return pd.DataFrame(lost, columns=[*([by] if by else []), *SUMMARY_COLUMNS])
    axes = axis_columns(ok)
    groups = [(None, ok)] if by is None else list(ok.groupby(by, sort=True))
    rows = []
    for value, part in groups:
        ref_axes = own_axes(axes, reference)
        ref = feasible_runs(_distinct(part[part["controller"] == reference], ref_axes))
        for name, runs in part.groupby("controller", sort=False):
            mine = own_axes(axes, name)
            # a controller that does not use an axis ran the same point at each of its
            # values: count each distinct run once
            runs = _distinct(runs, mine)
            feasible = feasible_runs(runs)
            common = [a for a in mine if a in ref_axes]
            paired = None
            if len(ref):  # the reference at the same points (at its one point, if none)
                how = {"on": common} if common else {"how": "cross"}
                paired = feasible.merge(ref, suffixes=("", "_ref"), **how)
            flagged = len(runs) - len(feasible)
            for metric in METRICS:
                mean, sd, lo, hi, n = replicated(feasible, feasible[metric])
                row = {
                    "controller": name,
                    "metric": metric,
                    "runs": len(runs),
                    "n": n,
                    "mean": mean,
                    "std": sd,
                    "ci_low": lo,
                    "ci_high": hi,
                    "infeasible_runs": flagged,
                }
                if by is not None:
                    row = {by: value, **row}
                if paired is not None and name != reference:
                    diff = paired[metric] - paired[f"{metric}_ref"]
                    d_mean, _, d_lo, d_hi, _ = replicated(paired, diff)
                    ref_mean = float(paired[f"{metric}_ref"].mean())
                    row.update(
                        diff_mean=d_mean,
                        diff_ci_low=d_lo,
                        diff_ci_high=d_hi,
                        ref_mean=ref_mean,
                        # no relative change of noise (a truck that barely moves)
                        rel_mean=100 * d_mean / ref_mean if abs(ref_mean) >= NOISE else np.nan,
                    )
                rows.append(row)
    return pd.DataFrame(rows + lost)


#: The columns of a summary in the unit of its metric (scaled to display units in CSV).
VALUE_COLUMNS = SUMMARY_COLUMNS[SUMMARY_COLUMNS.index("mean") : SUMMARY_COLUMNS.index("rel_mean")]


def display_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """A summary (SI, from :func:`summarize`) as its CSV holds it: in display units.

    Each row's values are scaled to its metric's display unit, and the metric
    is named as the scorecard CSV names that column, unit included
    (``travel_peak_rear_mm``, ``actuator_rms_kN``: see
    :mod:`suspension.tables`); ``rel_mean`` (per cent) becomes
    ``rel_mean_pct``.  The summary itself is left as it is.
    """
    out = summary.copy()
    if "metric" not in out or out.empty:
        return out.rename(columns={"rel_mean": "rel_mean_pct"})
    scale = out["metric"].map(display_scale).astype(float)
    for column in VALUE_COLUMNS:
        if column in out:
            out[column] = out[column] * scale
    out["metric"] = out["metric"].map(display_column)
    return out.rename(columns={"rel_mean": "rel_mean_pct"})


def headline(summary: pd.DataFrame, metric: str = "a_w") -> dict[str, dict[str, float]]:
    """Per controller: mean and 95 % CI of one metric (from an overall summary)."""
    part = summary[summary["metric"] == metric]
    return {
        r.controller: {"mean": r.mean, "ci_low": r.ci_low, "ci_high": r.ci_high, "n": int(r.n)}
        for r in part.itertuples()
    }


#: The columns of :func:`case_summary`.
CASE_SUMMARY_COLUMNS = (
    CASE_COLUMN,
    "controller",
    "runs",
    "a_w_m_s2",
    "a_w_change_pct",
    "travel_peak_mm",
    "tyre_change_pct",
    "saturated_pct",
    "infeasible_runs",
    "outside_range_runs",
)


def case_summary(results: pd.DataFrame, reference: str = "passive") -> pd.DataFrame:
    """One row per case and controller of a study with cases (:data:`CASE_COLUMN`).

    A table for people, in display units, each column's unit in its name (as
    in :mod:`suspension.tables`): ``a_w_m_s2`` the mean a_w over the case's
    feasible points; ``a_w_change_pct`` is the mean over the case's points of a_w against the
    reference's at the same point (per cent; NaN where a run is infeasible:
    such a run has no performance figure); ``travel_peak_mm`` the largest
    peak travel of either axle; ``tyre_change_pct`` the worse axle's mean
    tyre-load RMS against the reference's; ``saturated_pct`` the largest
    share of samples at the force limit; ``infeasible_runs`` and
    ``outside_range_runs`` how many runs diverged or were held by the
    saturation, and how many ran a plant outside the design's declared range.
    """
    ok = results[results["error"] == ""] if "error" in results else results
    if ok.empty or CASE_COLUMN not in ok:
        return pd.DataFrame(columns=CASE_SUMMARY_COLUMNS)
    seeds = [a for a in axis_columns(ok) if a != CASE_COLUMN and ok[a].nunique(dropna=False) > 1]
    on = [CASE_COLUMN, *seeds]
    ref = ok[ok["controller"] == reference].set_index(on)
    rows = []
    for (case, name), runs in ok.groupby([CASE_COLUMN, "controller"], sort=False):
        mine = runs.set_index(on)
        base = ref.reindex(mine.index)
        flags = mine["infeasible"] if "infeasible" in mine else pd.Series("", index=mine.index)
        feasible = flags.fillna("") == ""
        a_w = mine["a_w"].where(feasible)
        tyre = [
            100 * (mine[f"tyre_load_rms_{s}"].mean() / base[f"tyre_load_rms_{s}"].mean() - 1)
            for s in ("rear", "front")
        ]
        travel = np.fmax(mine["travel_peak_rear"], mine["travel_peak_front"])
        outside = mine.get("outside_design_range", pd.Series("", index=mine.index)).fillna("")
        rows.append(
            {
                CASE_COLUMN: case,
                "controller": name,
                "runs": len(mine),
                "a_w_m_s2": float(a_w.mean()),
                "a_w_change_pct": float((100 * (a_w / base["a_w"] - 1)).mean())
                if feasible.all()
                else np.nan,
                "travel_peak_mm": 1e3 * float(travel.max()),
                "tyre_change_pct": float(max(tyre)),
                "saturated_pct": 100 * float(mine["saturated_fraction"].max()),
                "infeasible_runs": int((~feasible).sum()),
                "outside_range_runs": int((outside != "").sum()),
            }
        )
    return pd.DataFrame(rows, columns=CASE_SUMMARY_COLUMNS)
