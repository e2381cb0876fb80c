"""Automated tuning of a controller's ride-cost weights against small studies."""

from scenarios.tune.spec import TUNE_LIBRARY, TuneError, TuneSpec, load_tune, tune_from_dict
from scenarios.tune.tuner import TuneResult, constraint_values, plot_history, tune

__all__ = [
    "TUNE_LIBRARY",
    "TuneError",
    "TuneResult",
    "TuneSpec",
    "constraint_values",
    "load_tune",
    "plot_history",
    "tune",
    "tune_from_dict",
]
