"""The closed loop: one controller against the full nonlinear truck, under conditions.

::

    Conditions (sensors, preview sensor, actuation, tyre law, sample rate)
        │
        ├─► make_controller(name, truck, road, conditions)   design
        │                         │
        └─► run_closed_loop(truck, road, controller, t_end, conditions=…)
                 truck ─► sensors ─► controller ─► latency ─► actuator ─► truck

:func:`design_and_run` does both for one design; :class:`DesignCache` lets
many runs share a build.  :func:`run_closed_loop` refuses a controller
designed for other conditions.  :data:`REALISTIC` is the default
everywhere; :data:`IDEAL` is asked for by name.
"""

from scenarios.loop.design_and_run import DesignCache, design_and_run
from scenarios.loop.interrupts import InterruptGuard
from scenarios.loop.runner import ClosedLoopResult, plant_for, run_closed_loop
from scenarios.loop.settings import SETTINGS, apply_settings
from suspension.hardware.conditions import IDEAL, MODES, REALISTIC, Conditions, conditions_for

__all__ = [
    "IDEAL",
    "MODES",
    "REALISTIC",
    "SETTINGS",
    "ClosedLoopResult",
    "Conditions",
    "DesignCache",
    "InterruptGuard",
    "apply_settings",
    "conditions_for",
    "design_and_run",
    "plant_for",
    "run_closed_loop",
]
