"""The nonlinear truck of Simeon, Grupp, Führer and Rentrop (1994) and its numerics."""

from . import defaults
from .export import export_mat, load_mat
from .fixed_step import FixedStepEngine
from .formulations import (
    FORMULATIONS,
    Formulation,
    Index1,
    Index3,
    StabilizedIndex2,
    StateSpace,
    get_formulation,
)
from .integration import IntegratorSettings, PlantIntegration, SimulationError
from .linear import linearize, modes
from .model import COORDINATE_NAMES, COORDINATES, ELEMENTS, ROAD_INPUTS, Equilibrium, TruckModel
from .parameters import TruckParameters
from .result import IntegratorStats, SimulationResult
from .ride import ISO2631Weighting, RideScorecard, scorecard
from .roads import CosineBump, FlatRoad, FourierRoad, ISO8608Road, PaperRoad, Pothole, Road
from .sampled import AdaptiveEngine, ClosedLoopEngine
from .simulation import ENGINES, Simulator, simulate

__all__ = [
    "COORDINATES",
    "COORDINATE_NAMES",
    "ELEMENTS",
    "ENGINES",
    "FORMULATIONS",
    "ROAD_INPUTS",
    "AdaptiveEngine",
    "ClosedLoopEngine",
    "CosineBump",
    "Equilibrium",
    "FixedStepEngine",
    "FlatRoad",
    "Formulation",
    "FourierRoad",
    "ISO2631Weighting",
    "ISO8608Road",
    "Index1",
    "Index3",
    "IntegratorSettings",
    "IntegratorStats",
    "PaperRoad",
    "PlantIntegration",
    "Pothole",
    "RideScorecard",
    "Road",
    "SimulationError",
    "SimulationResult",
    "Simulator",
    "StabilizedIndex2",
    "StateSpace",
    "TruckModel",
    "TruckParameters",
    "defaults",
    "export_mat",
    "get_formulation",
    "linearize",
    "load_mat",
    "modes",
    "scorecard",
    "simulate",
]
