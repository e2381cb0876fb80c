"""The comparison report's web page (scenarios/experiments/report_page.py) and its CSV:
the page shows every controller's row and every figure, as a browser renders it; the
CSV is in display units, each column's unit in its name."""

import csv
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import browser
import pytest

from scenarios.experiments.report_page import page
from suspension.tables import Table

ARTIFACTS = Path(__file__).resolve().parents[2] / "artifacts"
CONTROLLERS = ["passive", "skyhook", "lqr"]


class _Page(HTMLParser):
    """The scorecard's body rows (their cells), its headers, the images and any script."""

    def __init__(self):
        super().__init__()
        self.rows, self.headers, self.images, self.scripts, self.links = [], [], [], 0, []
        self._in_body = self._cell = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = tag
            (self.rows[-1] if tag == "td" else self.headers).append("")
        elif tag == "img":
            self.images.append(attrs.get("src", ""))
        elif tag == "script":
            self.scripts += 1
        elif tag == "link":
            self.links.append(attrs.get("href", ""))

    def handle_endtag(self, tag):
        if tag == "tbody":
            self._in_body = False
        elif tag in ("td", "th"):
            self._cell = False

    def handle_data(self, data):
        if self._cell == "td":
            self.rows[-1][-1] += data
        elif self._cell == "th":
            self.headers[-1] += data


def _parse(text: str) -> _Page:
    parsed = _Page()
    parsed.feed(text)
    return parsed


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A short comparison of three controllers: its report folder and its runs."""
    from scenarios.experiments.compare import compare
    from scenarios.experiments.comparison_report import write_report
    from scenarios.experiments.scenario_file import load_scenario
    from scenarios.loop import IDEAL

    plan = load_scenario("iso-c-20").plan()
    options = {**plan.run_options(), "engine": "fixed-step", "formulation": None, "skip": None}
    runs = compare(plan.road, CONTROLLERS, 0.6, conditions=IDEAL, progress=False, **options)
    out = tmp_path_factory.mktemp("report")
    files = write_report(runs, out, "iso-c-20, 0.6 s, ideal loop (a test's report)")
    return out, runs, files


def test_the_csv_is_in_display_units_named_in_its_header(report):
    """Each CSV value is the record's SI value in the unit its column names."""
    from scenarios.experiments.compare import to_records

    out, runs, _ = report
    rows = {r["controller"]: r for r in csv.DictReader((out / "scorecard.csv").open())}
    assert list(rows) == CONTROLLERS
    for record in to_records(runs):
        row = rows[record["controller"]]
        assert float(row["a_w_m_s2"]) == pytest.approx(record["a_w"], rel=1e-12)
        assert float(row["travel_peak_rear_mm"]) == pytest.approx(
            1e3 * record["travel_peak_rear"], rel=1e-12
        )
        assert float(row["actuator_rms_kN"]) == pytest.approx(
            1e-3 * record["actuator_rms"], rel=1e-12, abs=1e-15
        )
        for axle in ("rear", "front"):
            assert float(row[f"tyre_load_min_{axle}_kN"]) == pytest.approx(
                1e-3 * record[f"tyre_load_min_{axle}"], rel=1e-12
            )
        assert float(row["saturated_pct"]) == pytest.approx(100 * record["saturated_fraction"])
        bandwidth = record["actuator_bandwidth_hz"]  # None in the ideal loop
        assert row["actuator_bandwidth_Hz"] == ("" if bandwidth is None else str(bandwidth))
    header = next(csv.reader((out / "scorecard.csv").open()))
    # no SI name of a converted quantity is left beside its display column
    for si in ("a_w", "travel_peak_rear", "actuator_rms", "saturated_fraction", "vdv"):
        assert si not in header
    assert rows["skyhook"]["actuator_rms_kN"] != rows["passive"]["actuator_rms_kN"]


def test_the_markdown_and_page_tables_carry_a_unit_in_every_header(report):
    out, _, _ = report
    parsed = _parse((out / "index.html").read_text())
    assert len(parsed.headers) == 1 + 19
    assert all(re.search(r"\[[^\]]+\]$", h) for h in parsed.headers[1:]), parsed.headers
    assert "travel R [mm]" in parsed.headers and "force rms [kN]" in parsed.headers
    assert "min load F [kN]" in parsed.headers
    md_header = (out / "scorecard.md").read_text().split("\n\n")[1].splitlines()[0]
    assert md_header.split(" | ")[1:3] == ["a_w [m/s²]", "VDV [m/s^1.75]"]


@browser.needs_chromium
def test_the_page_shows_every_controller_and_every_figure_in_a_browser(
    report, tmp_path, monkeypatch
):
    """Chromium renders index.html as served: one table row per controller, and every
    <img> of the page fetched (HTTP 200) from a file of the report that is a PNG."""
    out, runs, files = report
    fetched = []

    def log(self, format, *args):  # the server's log of each request: (request, code)
        if len(args) >= 2:
            fetched.append((str(args[0]), str(args[1])))

    monkeypatch.setattr(browser._QuietHandler, "log_message", log)
    shot = tmp_path / "report_index.png"
    with browser.served(out) as url:
        dom = browser.render(url + "index.html", shot, width=1400, height=1800)
    parsed = _parse(dom)
    assert [r[0] for r in parsed.rows] == list(runs) == CONTROLLERS
    assert parsed.scripts == 0 and parsed.links == []  # self-contained
    assert sorted(parsed.images) == ["comparison.png", "scorecard.png"]
    for src in parsed.images:
        assert (out / src).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", src
        assert any(f"GET /{src} " in req and code == "200" for req, code in fetched), fetched
    assert files["page"] == out / "index.html"
    # the screenshot shows something: not one flat colour
    from matplotlib.image import imread

    pixels = imread(shot)
    assert pixels.shape[0] > 100 and pixels.std() > 0.05
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copy(shot, ARTIFACTS / shot.name)


def test_the_page_has_one_row_per_controller_and_escapes_its_text():
    table = Table(["controller", "a_w [m/s²]"], align_first_left=True)
    for name, a_w in (("passive", "0.25"), ("<mine>", "0.20")):
        table.add([name, a_w])
    text = page(table, "road <C>", ["first 0.4 s left out"], ["Incomplete: lqr"], [], ["a.png"])
    parsed = _parse(text)
    assert [r[0] for r in parsed.rows] == ["passive", "<mine>"]
    assert parsed.headers == ["controller", "a_w [m/s²]"]
    assert parsed.images == ["a.png"] and parsed.scripts == 0 and parsed.links == []
    assert "road &lt;C&gt;" in text and "Incomplete: lqr" in text


def test_the_comparison_plot_is_small_multiples_with_units_and_no_legend_on_data(report):
    """A row per controller but the reference (grey in every row), six panels a row:
    every y axis and the bottom row's x axes name a unit, no legend sits in a panel."""
    from scenarios.experiments.comparison_report import (
        plot_comparison,
        plot_scorecard_bars,
        zoom_window,
    )
    from suspension.plot_style import REFERENCE_COLOUR

    _, runs, _ = report
    fig = plot_comparison(runs)
    panels = fig.axes
    rows = len(runs) - 1  # passive is behind every row, not a row of its own
    assert len(panels) == 6 * rows
    assert all(ax.get_legend() is None for ax in panels) and fig.legends
    grid = [panels[6 * r : 6 * (r + 1)] for r in range(rows)]
    for row in grid:
        assert all("[" in ax.get_ylabel() for j, ax in enumerate(row) if j != 4)
        greys = [line for line in row[1].get_lines() if line.get_color() == REFERENCE_COLOUR]
        assert len(greys) == 1  # the passive truck, behind the controller
    assert all("[" in ax.get_xlabel() for ax in grid[-1])
    t0, t1 = zoom_window(runs)
    assert grid[0][1].get_xlim() == pytest.approx((t0, t1))
    first = runs["passive"].result
    assert first.t[0] + runs["passive"].skip <= t0 < t1 <= first.t[-1]
    bars = plot_scorecard_bars(runs)
    assert len(bars.axes) == 6
    assert all(len(ax.patches) == len(runs) for ax in bars.axes)
    assert all(ax.get_legend() is None for ax in bars.axes)


@pytest.mark.parametrize("reference", ["lqr", None])
def test_the_captions_name_the_reference_the_figures_are_drawn_against(reference):
    table = Table(["controller", "a_w [m/s²]"], align_first_left=True)
    table.add(["lqr", "0.19"])
    text = page(table, figures=["comparison.png", "scorecard.png"], reference=reference)
    assert "passive" not in text
    if reference:
        assert "lqr in grey behind it" in text and "relative to lqr." in text
    else:
        assert "grey" not in text and "relative to" not in text
