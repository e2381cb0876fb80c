"""Scenarios: what drives the truck and runs it — roads by name, scenario files,
closed loops, comparisons, reports, the paper study and the command line."""

from .closed_loop import ClosedLoopResult, run_closed_loop
from .compare import compare
from .plan import RunPlan
from .roads import (
    ISO8608_CLASSES,
    CosineBump,
    FlatRoad,
    FourierRoad,
    ISO8608Road,
    PaperRoad,
    Pothole,
    Road,
    make_road,
)
from .scenario import Scenario, load_scenario

__all__ = [
    "ISO8608_CLASSES",
    "ClosedLoopResult",
    "CosineBump",
    "FlatRoad",
    "FourierRoad",
    "ISO8608Road",
    "PaperRoad",
    "Pothole",
    "Road",
    "RunPlan",
    "Scenario",
    "compare",
    "load_scenario",
    "make_road",
    "run_closed_loop",
]
