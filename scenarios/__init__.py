"""Scenarios: what drives the truck and runs it.

::

    scenario file ──► road, truck, controllers ─┐
    (scenarios.experiments)                     ▼
    Conditions ──► design_and_run(name, …) ──► ClosedLoopResult ──► scorecard, report
                   (scenarios.loop)                │
    study file ──► Study(…).run() on Dask ─────────┘ many runs, one table
    (scenarios.study, scenarios.tune)

:mod:`scenarios.loop` is the closed loop (:func:`run_closed_loop`,
:func:`design_and_run`, :class:`Conditions`); :mod:`scenarios.experiments`
the scenario files and the experiments on them (:func:`compare`, equal
effort, the decomposition, the paper's findings); :mod:`scenarios.study`
and :mod:`scenarios.tune` many runs at once; :mod:`scenarios.cli` the
``truck-suspension`` command.
"""

from scenarios.experiments.compare import compare
from scenarios.experiments.scenario_file import Scenario, load_scenario
from scenarios.loop import (
    IDEAL,
    REALISTIC,
    ClosedLoopResult,
    Conditions,
    DesignCache,
    design_and_run,
    run_closed_loop,
)

#: Names that load the study machinery (Dask, pandas) only when asked for.
_STUDY = {
    "Study": "scenarios.study",
    "load_study": "scenarios.study",
    "summarize": "scenarios.study",
}
_TUNE = {"tune": "scenarios.tune", "load_tune": "scenarios.tune"}


def __getattr__(name: str):
    import importlib

    module = {**_STUDY, **_TUNE}.get(name)
    if module is None:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


__all__ = [
    "IDEAL",
    "REALISTIC",
    "ClosedLoopResult",
    "Conditions",
    "DesignCache",
    "Scenario",
    "Study",
    "compare",
    "design_and_run",
    "load_scenario",
    "load_study",
    "load_tune",
    "run_closed_loop",
    "summarize",
    "tune",
]
