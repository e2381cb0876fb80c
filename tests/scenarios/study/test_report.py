"""A study's report (scenarios/study/report.py): every swept parameter, a line each."""

import pandas as pd
import pytest

from scenarios.study import Study, study_from_dict
from scenarios.study.report import _line_styles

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
    by_speed = summary[(summary["axis"] == "road.speed") & (summary["metric"] == "a_w")]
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


def test_every_controller_of_a_plot_gets_its_own_line():
    # the default colour cycle repeats after ten: twelve controllers must still differ
    styles = _line_styles([f"controller-{i}" for i in range(12)])
    assert len(set(styles.values())) == 12
