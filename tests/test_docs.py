"""The documentation site builds with warnings as errors, and reads as it should.

The site is built once per test session (``mkdocs build --strict``: a broken
link, a missing page, a docstring griffe cannot parse, a name rendered twice are
errors), whichever test worker asks first; the others wait for it.  The
notebooks are rendered from their stored outputs, not executed.
"""

from __future__ import annotations

import fcntl
import html
import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from browser import needs_chromium, render, served

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "tests" / "artifacts"
sys.path.insert(0, str(ROOT / "docs"))
import hooks  # noqa: E402  (docs/hooks.py: which names the reference renders where)


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Path:
    """The built site, shared by the test workers of one session."""
    shared = tmp_path_factory.getbasetemp().parent
    out, lock = shared / "site", shared / "site.lock"
    with open(lock, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        if not (out / "index.html").exists():
            built = subprocess.run(
                [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                cwd=ROOT,
                capture_output=True,
                text=True,
                env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
            )
            if built.returncode != 0:
                shutil.rmtree(out, ignore_errors=True)
                problems = [line for line in built.stderr.splitlines() if "WARNING" in line]
                said = "\n".join(problems or [built.stderr])
                pytest.fail(f"mkdocs build --strict failed:\n{said}")
    return out


def test_the_site_has_every_page_of_its_navigation(site):
    import yaml

    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=yaml.BaseLoader)

    def pages(nav):
        for item in nav:
            for value in item.values():
                yield from pages(value) if isinstance(value, list) else [value]

    for page in pages(config["nav"]):
        built = site / re.sub(r"\.(md|ipynb)$", "", page).removesuffix("index") / "index.html"
        assert built.exists(), f"{page} was not built"


def _plain_words(docstring: str, count: int = 4) -> list[str]:
    """The first words of a docstring's summary as they read on the page."""
    summary = docstring.strip().split("\n\n")[0]
    summary = re.sub(r":\w+:`~?([^`]+)`", lambda m: m.group(1).split(".")[-1], summary)
    return re.findall(r"[A-Za-z]{3,}", summary.replace("``", ""))[:count]


@pytest.mark.parametrize("package", list(hooks.PACKAGES))
def test_every_public_function_and_class_is_in_the_reference_with_its_docstring(site, package):
    module = importlib.import_module(package)
    entries = {name: (kind, path) for name, kind, path in hooks.public_entries(package)}
    assert set(entries) == set(module.__all__)
    page = (site / "api" / package / "index.html").read_text()
    for name, (kind, path) in entries.items():
        obj = getattr(module, name)
        if kind == "Re-exported":
            home = (site / "api" / path / "index.html").read_text()
            assert f'href="../{path}/#' in page and name in home, name
            continue
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        doc = inspect.getdoc(obj)
        assert doc, f"{package}.{name} has no docstring"
        anchor = page.find(f'id="{path}"')
        assert anchor >= 0, f"{package}.{name} ({path}) is not in the reference"
        section = html.unescape(re.sub(r"<[^>]+>", " ", page[anchor : anchor + 20000]))
        words = _plain_words(doc)
        position = 0
        for word in words:  # the summary's words, in order, after the entry's heading
            position = section.find(word, position)
            assert position >= 0, f"{package}.{name}: its docstring ({word!r}) is not rendered"


@needs_chromium
def test_the_home_page_an_api_page_and_a_notebook_page_show_their_content(site, tmp_path):
    ARTIFACTS.mkdir(exist_ok=True)
    notebook = sorted((site / "notebooks").glob("01_*"))[0].name
    pages = {
        "home": ("", ["truck-suspension", "Getting started"]),
        "api": ("api/suspension/", ["TruckModel", "Parameters"]),
        "notebook": (f"notebooks/{notebook}/", ["p1", "mode"]),
    }
    with served(site) as base:
        for label, (path, texts) in pages.items():
            shot = tmp_path / f"docs-{label}.png"
            dom = render(base + path, shot)
            shutil.copy2(shot, ARTIFACTS / shot.name)
            assert shot.stat().st_size > 20_000, f"{label}: the screenshot is (nearly) blank"
            text = html.unescape(re.sub(r"<[^>]+>", " ", dom))
            for expected in texts:
                assert expected in text, f"{label} page: {expected!r} not shown"
            if label == "home":  # the truck's drawing is there and is a real picture
                assert re.search(r'<img[^>]+src="figures/truck.png"', dom)
                assert (site / "figures" / "truck.png").stat().st_size > 30_000
            if label == "notebook":  # the notebook's stored figures are rendered
                assert dom.count("data:image/png;base64,") >= 1, "no figure in the notebook page"


def test_the_site_states_where_each_result_comes_from(site):
    for page in (
        "results/comparison",
        "results/scenarios",
        "results/robustness",
        "results/seeds",
        "benchmarks",
    ):
        text = (site / page / "index.html").read_text()
        assert "Written by the toolkit on" in text, f"{page}: no provenance"
        assert "generate_results.py" in text
