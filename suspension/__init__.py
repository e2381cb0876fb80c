"""The nonlinear truck of Simeon, Grupp, Führer and Rentrop (1994) and its numerics.

Where it sits in the loop::

    road (suspension.roads) ──► TruckModel (suspension.truck) ──► simulate()
                                    ▲      │                  (suspension.simulation)
      actuators, sensors,           │      └─► linearize(), modes(), export_mat()
      preview sensor ───────────────┘          (suspension.analysis)
      (suspension.hardware: Conditions, REALISTIC, IDEAL)

Scores come from :mod:`suspension.metrics` (ISO 2631-1), generated C and the
FMU from :mod:`suspension.codegen`.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _installed_version

from suspension import defaults
from suspension.analysis.linearization import linearize
from suspension.analysis.mat_export import export_mat, load_mat
from suspension.analysis.modes import modes
from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation, Actuator
from suspension.hardware.conditions import IDEAL, REALISTIC, Conditions
from suspension.hardware.design_assumptions import DesignAssumptions
from suspension.hardware.preview_sensor import PreviewSpec
from suspension.hardware.sensors import Sensor, SensorSet
from suspension.metrics import ImplausibleResultWarning, ISO2631Weighting, RideScorecard, scorecard
from suspension.roads import (
    CosineBump,
    FlatRoad,
    FourierRoad,
    ISO8608Road,
    PaperRoad,
    Pothole,
    Road,
)
from suspension.simulation.result import SimulationResult
from suspension.simulation.simulator import ENGINES, Simulator, simulate
from suspension.simulation.sundials import IntegratorSettings, SimulationError
from suspension.truck.end_stops import EndStops
from suspension.truck.formulations import FORMULATIONS, get_formulation
from suspension.truck.model import (
    COORDINATE_NAMES,
    COORDINATES,
    ELEMENTS,
    ROAD_INPUTS,
    Equilibrium,
    TruckModel,
)
from suspension.truck.parameters import TruckParameters
from suspension.truck.variation import PlantVariation

try:
    __version__ = _installed_version("truck-suspension")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+source"

__all__ = [
    "COORDINATES",
    "COORDINATE_NAMES",
    "ELEMENTS",
    "ENGINES",
    "FORMULATIONS",
    "IDEAL",
    "IDEAL_ACTUATION",
    "REALISTIC",
    "ROAD_INPUTS",
    "Actuation",
    "Actuator",
    "Conditions",
    "CosineBump",
    "DesignAssumptions",
    "EndStops",
    "Equilibrium",
    "FlatRoad",
    "FourierRoad",
    "ISO2631Weighting",
    "ISO8608Road",
    "ImplausibleResultWarning",
    "IntegratorSettings",
    "PaperRoad",
    "PlantVariation",
    "Pothole",
    "PreviewSpec",
    "RideScorecard",
    "Road",
    "Sensor",
    "SensorSet",
    "SimulationError",
    "SimulationResult",
    "Simulator",
    "TruckModel",
    "TruckParameters",
    "__version__",
    "defaults",
    "export_mat",
    "get_formulation",
    "linearize",
    "load_mat",
    "modes",
    "scorecard",
    "simulate",
]
