"""Scenarios: what drives the truck and runs it — roads by name, scenario files,
closed loops, comparisons, reports, the paper study and the command line."""

from scenarios.experiments.compare import compare
from scenarios.experiments.road_names import (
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
from scenarios.experiments.run_plan import RunPlan
from scenarios.experiments.scenario_file import Scenario, load_scenario
from scenarios.loop.runner import ClosedLoopResult, run_closed_loop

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
