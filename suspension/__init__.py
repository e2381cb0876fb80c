"""The nonlinear truck of Simeon, Grupp, Führer and Rentrop (1994) and its numerics."""

from .export import export_mat, load_mat
from .formulations import (FORMULATIONS, Formulation, Index1, Index3, StabilizedIndex2,
                           StateSpace, get_formulation)
from .model import (COORDINATE_NAMES, COORDINATES, ELEMENTS, ROAD_INPUTS, Equilibrium,
                    TruckModel)
from .linear import linearize, modes
from .parameters import TruckParameters
from .result import IntegratorStats, SimulationResult
from .ride import ISO2631Weighting, RideScorecard, scorecard
from .simulation import SimulationError, Simulator, simulate

__all__ = [
    "COORDINATES", "COORDINATE_NAMES", "ELEMENTS", "ROAD_INPUTS", "FORMULATIONS",
    "Equilibrium", "Formulation", "Index1", "Index3", "IntegratorStats", "SimulationError",
    "SimulationResult", "Simulator", "StabilizedIndex2", "StateSpace", "TruckModel",
    "TruckParameters", "get_formulation", "simulate", "linearize", "modes", "export_mat",
    "load_mat", "ISO2631Weighting", "RideScorecard", "scorecard",
]
