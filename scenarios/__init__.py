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

from typing import TYPE_CHECKING

# Every name loads its module when first asked for: ``import scenarios`` (and the
# command line, which starts under it) costs nothing until something is used, and a
# Ctrl-C while Python loads the scientific stack reaches the command's own handler.
_LAZY = {
    "compare": "scenarios.experiments.compare",
    "Scenario": "scenarios.experiments.scenario_file",
    "load_scenario": "scenarios.experiments.scenario_file",
    "histories_table": "scenarios.experiments.run_histories",
    "write_histories": "scenarios.experiments.run_histories",
    **dict.fromkeys(
        (
            "IDEAL",
            "REALISTIC",
            "ClosedLoopResult",
            "Conditions",
            "DesignCache",
            "design_and_run",
            "run_closed_loop",
        ),
        "scenarios.loop",
    ),
    # the study machinery (Dask, pandas, Optuna)
    **dict.fromkeys(("Study", "load_study", "summarize"), "scenarios.study"),
    **dict.fromkeys(("tune", "load_tune"), "scenarios.tune"),
}

if TYPE_CHECKING:  # what the names are, for type checkers and editors
    from scenarios.experiments.compare import compare
    from scenarios.experiments.run_histories import histories_table, write_histories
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
    from scenarios.study import Study, load_study, summarize
    from scenarios.tune import load_tune, tune


def __getattr__(name: str):
    import importlib

    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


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
    "histories_table",
    "load_scenario",
    "load_study",
    "load_tune",
    "run_closed_loop",
    "summarize",
    "tune",
    "write_histories",
]
