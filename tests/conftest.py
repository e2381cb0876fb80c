"""Fixtures of the whole suite: the paper's truck and road, and the numbers in tests/data."""

import json
import os
from pathlib import Path

import pytest

from suspension import TruckModel
from suspension.roads import PaperRoad

# tests write plots to files and never need a screen
os.environ.setdefault("MPLBACKEND", "Agg")

#: The reference numbers the tests hold the toolkit to (measured, not parsed from docs).
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session", autouse=True)
def compiled_library_cache(tmp_path_factory):
    """Compiled libraries go to one temporary folder the xdist workers share, never the
    user's cache (subprocesses the tests start inherit it)."""
    from suspension.codegen.library_cache import CACHE_ENV

    folder = tmp_path_factory.getbasetemp().parent / "compiled-libraries"
    folder.mkdir(exist_ok=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(folder))
        yield folder


@pytest.fixture(scope="session")
def model() -> TruckModel:
    return TruckModel()


@pytest.fixture(scope="session")
def paper_road() -> PaperRoad:
    return PaperRoad()


@pytest.fixture(scope="session")
def reference_data():
    """``reference_data(name)``: the JSON file ``name`` of tests/data."""

    def load(name: str) -> dict:
        return json.loads((DATA / name).read_text())

    return load


def pytest_terminal_summary(terminalreporter) -> None:
    """After a whole-suite run: the long modules, a note for the reader, not a failure."""
    from test_architecture import long_modules

    long = long_modules()
    if long:
        terminalreporter.write_line("long modules (split by concept?): " + "; ".join(long))
