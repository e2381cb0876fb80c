import os

import pytest

from suspension import TruckModel
from suspension.roads import PaperRoad

# tests write plots to files and never need a screen
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def model() -> TruckModel:
    return TruckModel()


@pytest.fixture(scope="session")
def paper_road() -> PaperRoad:
    return PaperRoad()
