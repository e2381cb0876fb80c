"""A study's report (scenarios/study/report.py): every swept parameter, a line each."""

import numpy as np
import pandas as pd
import pytest

from scenarios.study import Study, study_from_dict
from scenarios.study.report import _line_styles, axis_label, line_groups, plot_pareto
from scenarios.study.summary import display_summary, summarize

TINY = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqr"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": {"from": 0, "to": 2}},
}


@pytest.mark.slow
def test_study_report_summarises_every_swept_parameter(tmp_path):
    from scenarios.study import write_study_report

    spec = study_from_dict(
        {
            **TINY,
            "controllers": ["passive", "skyhook"],
            "run": {"duration": 1.0},
            "axes": {"road.speed": [10.0, 20.0], "road.seed": [0, 1]},
        },
        "s",
    )
    done = Study(spec, tmp_path).run(executor="serial", progress=False)
    files = write_study_report(done.results, done.out, "s")
    summary = pd.read_csv(files["summary_csv"])
    by_speed = summary[(summary["axis"] == "road.speed") & (summary["metric"] == "a_w_m_s2")]
    assert sorted(by_speed["value"].astype(float).unique()) == [10.0, 20.0]
    # each per-speed mean is the mean of that speed's two seeds
    rows = done.results[
        (done.results["controller"] == "passive") & (done.results["road.speed"] == 20.0)
    ]
    mean20 = by_speed[
        (by_speed["controller"] == "passive") & (by_speed["value"].astype(float) == 20.0)
    ]["mean"].iloc[0]
    assert mean20 == pytest.approx(rows["a_w"].mean())
    assert "sensitivity" in files and "by road.speed" in files["summary_md"].read_text()
    # the CSV in display units: travel in mm, force in kN, the relative change in %
    overall = summarize(done.results)
    si = overall.set_index(["controller", "metric"])["mean"]
    csv_all = summary[summary["axis"] == "all"].set_index(["controller", "metric"])
    assert csv_all.loc[("skyhook", "travel_peak_rear_mm"), "mean"] == pytest.approx(
        1e3 * si[("skyhook", "travel_peak_rear")]
    )
    assert csv_all.loc[("skyhook", "actuator_rms_kN"), "mean"] == pytest.approx(
        1e-3 * si[("skyhook", "actuator_rms")]
    )
    assert "rel_mean_pct" in summary.columns and "rel_mean" not in summary.columns


def test_every_controller_of_a_plot_gets_its_own_line():
    # the default colour cycle repeats after ten: twelve controllers must still differ
    styles = _line_styles([f"controller-{i}" for i in range(12)])
    assert len(set(styles.values())) == 12


def _results(names, seeds=(0, 1, 2)):
    """Made-up results of a study over the payload: a_w, tyre load, travel, force."""
    rows = []
    for payload in (2500.0, 11515.0):
        for seed in seeds:
            for i, name in enumerate(names):
                rows.append(
                    {
                        "truck.payload": payload,
                        "road.seed": seed,
                        "controller": name,
                        "error": "",
                        "a_w": 0.3 - 0.01 * i + 0.001 * seed + 1e-6 * payload,
                        "tyre_load_rms_rear": 0.2 + 0.003 * i + 0.001 * seed,
                        "tyre_load_rms_front": 0.15,
                        "travel_peak_rear": 0.03 + 0.001 * seed,
                        "travel_peak_front": 0.02,
                        "actuator_rms": 1000.0 * i,
                    }
                )
    return pd.DataFrame(rows)


def test_a_summary_csv_is_in_display_units_the_summary_in_si():
    names = ["passive", "lqr"]
    summary = summarize(_results(names))
    shown = display_summary(summary)
    for metric, column, scale in (
        ("a_w", "a_w_m_s2", 1.0),
        ("travel_peak_rear", "travel_peak_rear_mm", 1e3),
        ("actuator_rms", "actuator_rms_kN", 1e-3),
        ("tyre_load_rms_rear", "tyre_load_rms_rear_ratio", 1.0),
    ):
        si = summary[summary["metric"] == metric].set_index("controller")
        out = shown[shown["metric"] == column].set_index("controller")
        for key in ("mean", "ci_low", "ci_high"):
            assert out.loc["lqr", key] == pytest.approx(scale * si.loc["lqr", key])
        assert out.loc["lqr", "diff_mean"] == pytest.approx(scale * si.loc["lqr", "diff_mean"])
    # the summary itself is untouched: SI, its metrics by their record names
    assert set(summary["metric"]) >= {"a_w", "travel_peak_rear"}
    assert "rel_mean" in summary and "rel_mean_pct" in shown


@pytest.mark.parametrize("count", [1, 5, 6, 7, 11, 12, 20])
def test_the_sensitivity_lines_are_split_six_a_panel_the_reference_in_each(count):
    names = ["passive"] + [f"family{i // 3}-{i}" for i in range(count - 1)]
    groups = line_groups(names)
    assert all(len(g) <= 6 and g[0] == "passive" for g in groups)
    others = [n for g in groups for n in g[1:]]
    assert sorted(others) == sorted(names[1:])  # each controller in exactly one panel
    # a family of designs (lqg, lqg-robust ...) stays in one panel, and no two panels
    # could be one
    families = {n.split("-")[0] for n in names[1:]}
    for family in families:
        assert sum(any(n.startswith(family + "-") for n in g) for g in groups) == 1
    sizes = sorted(len(g) - 1 for g in groups)
    assert len(groups) == 1 or sizes[0] + sizes[1] > 5


def test_the_sensitivity_plot_has_no_panel_with_more_than_six_lines(tmp_path):
    from scenarios.study.report import plot_sensitivity

    names = ["passive", *(f"c{i}" for i in range(11))]
    fig = plot_sensitivity(_results(names), tmp_path / "s.png")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    shown = [label for ax in panels for label in ax.get_legend_handles_labels()[1]]
    assert all(len(ax.get_legend_handles_labels()[1]) <= 6 for ax in panels)
    assert sorted(set(shown)) == sorted(names) and shown.count("passive") == len(panels)
    assert all(ax.get_xlabel() == "truck.payload [kg]" for ax in panels)
    # every series its own colour
    colours = {}
    for ax in panels:
        for line, label in zip(*ax.get_legend_handles_labels()):
            colours.setdefault(label, str(line[0].get_color()))
    assert len(set(colours.values())) == len(names)


def test_the_pareto_plot_labels_each_controller_at_its_mean():
    names = ["passive", "lqr", "hinf"]
    results = _results(names)
    fig = plot_pareto(results)
    ax = fig.axes[0]
    labels = {t.get_text(): t for t in ax.texts}
    assert set(labels) == set(names)
    for name in names:
        part = results[results["controller"] == name]
        want = (part["tyre_load_rms_rear"].mean(), part["a_w"].mean())
        assert labels[name].xy == pytest.approx(want)  # the label's line ends at its mean
    # one colour per controller, not a colour scale of the force
    faces = {
        tuple(c.get_facecolor()[0][:3].round(3)) for c in ax.collections if len(c.get_offsets())
    }
    assert len(faces) == len(names)


@pytest.mark.parametrize(
    ("axis", "label"),
    [
        ("road.speed", "road.speed [m/s]"),
        ("truck.payload", "truck.payload [kg]"),
        ("road.seed", "road.seed [—]"),
        ("conditions.latency", "conditions.latency [s]"),
        ("lqr.comfort", "lqr.comfort [—]"),
        ("plant.d13", "plant.d13 (relative error) [—]"),
        ("truck.k10", "truck.k10 [N/m]"),
    ],
)
def test_every_study_axis_is_labelled_with_its_unit(axis, label):
    assert axis_label(axis) == label


def test_the_case_summary_is_in_display_units_named_in_its_columns():
    from scenarios.study.summary import CASE_SUMMARY_COLUMNS, case_summary

    results = _results(["passive", "lqr"]).rename(columns={"truck.payload": "case"})
    results["case"] = results["case"].map({2500.0: "empty", 11515.0: "full"})
    results["saturated_fraction"] = 0.02
    cases = case_summary(results)
    assert list(cases.columns) == list(CASE_SUMMARY_COLUMNS)
    row = cases[(cases["case"] == "full") & (cases["controller"] == "lqr")].iloc[0]
    part = results[(results["case"] == "full") & (results["controller"] == "lqr")]
    assert row["a_w_m_s2"] == pytest.approx(part["a_w"].mean())
    assert row["travel_peak_mm"] == pytest.approx(1e3 * part["travel_peak_rear"].max())
    assert row["saturated_pct"] == pytest.approx(2.0)


def test_a_table_over_an_axis_is_in_display_units_as_the_summary_table():
    from scenarios.study.report import axis_table, per_axis_summary

    summary = per_axis_summary(_results(["passive", "lqr"]))
    table = axis_table(summary, "truck.payload", "travel_peak_rear")
    si = summary[(summary["axis"] == "truck.payload") & (summary["metric"] == "travel_peak_rear")]
    mean_si = si[si["controller"] == "lqr"]["mean"].iloc[0]
    row = next(r for r in table.rows if r[0] == "lqr")
    assert float(row[1].split()[0]) == pytest.approx(1e3 * mean_si, rel=1e-3)  # mm, not m


def test_no_controller_but_the_reference_is_drawn_grey():
    import numpy as np
    from matplotlib.colors import to_rgb

    from suspension.plot_style import controller_colours

    names = ["passive", *(f"design-{k}" for k in range(30))]
    colours = controller_colours(names)
    greys = [n for n, c in colours.items() if np.ptp(to_rgb(c)) < 0.05]
    assert greys == ["passive"]


def test_the_pareto_plot_keeps_infeasible_runs_out_of_the_means_and_the_front():
    names = ["passive", "lqr", "hinf"]
    results = _results(names).assign(infeasible="")
    hit = (results["controller"] == "lqr") & (results["road.seed"] == 0)
    results.loc[hit, "infeasible"] = "held by the saturation"
    results.loc[hit, "a_w"] = 0.01  # a saturated loop's score, far below the rest
    ax = plot_pareto(results).axes[0]
    labels = {t.get_text(): t for t in ax.texts}
    feasible = results[(results["controller"] == "lqr") & ~hit]
    assert labels["lqr"].xy == pytest.approx(
        (feasible["tyre_load_rms_rear"].mean(), feasible["a_w"].mean())
    )
    (front,) = [line for line in ax.lines if line.get_label() == "non-dominated means"]
    assert np.min(front.get_ydata()) > 0.2  # not the infeasible runs' 0.01
    crosses = [c for c in ax.collections if "infeasible" in str(c.get_label())]
    assert len(crosses) == 1 and len(crosses[0].get_offsets()) == hit.sum()


def test_an_axis_tables_headings_round_a_log_spaced_value():
    from scenarios.study.report import axis_table, per_axis_summary

    results = _results(["passive", "lqr"])
    results["truck.payload"] = results["truck.payload"].map({2500.0: 10**3.5, 11515.0: 11515.0})
    heading = axis_table(per_axis_summary(results), "truck.payload").headers
    assert "truck.payload = 3162.28 kg" in heading and "truck.payload = 11515 kg" in heading


def test_the_distributions_keep_infeasible_runs_out_of_the_boxes():
    from scenarios.study.report import plot_distributions

    results = _results(["passive", "lqr"]).assign(infeasible="")
    hit = (results["controller"] == "lqr") & (results["road.seed"] == 0)
    results.loc[hit, "infeasible"] = "held by the saturation"
    results.loc[hit, "a_w"] = 5.0  # a saturated loop's score, far above the rest
    ax = plot_distributions(results).axes[0]
    crosses = [line for line in ax.lines if line.get_label() == "infeasible runs"]
    assert len(crosses) == 1 and list(crosses[0].get_ydata()) == [5.0] * int(hit.sum())
    dots = [
        line for line in ax.lines if line.get_marker() == "." and np.any(line.get_xdata() > 1.5)
    ]
    assert len(dots) == 1 and np.max(dots[0].get_ydata()) < 1.0  # lqr's box: feasible only
