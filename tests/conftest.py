import pytest

from scenarios.roads import PaperRoad
from suspension import TruckModel


@pytest.fixture(scope="session")
def model() -> TruckModel:
    return TruckModel()


@pytest.fixture(scope="session")
def paper_road() -> PaperRoad:
    return PaperRoad()
