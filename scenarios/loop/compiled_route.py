"""Which route a closed loop takes: the compiled linear loop, or the controller sampled from Python.

A controller that is a discrete linear system
(:meth:`~controllers.interface.Controller.linear_form`) runs, on an engine
that compiles linear loops, as one compiled run
(:mod:`suspension.simulation.linear_loop`) whenever nothing of it needs
Python between samples.  Everything else is sampled from Python, one
``update`` per sample.  The two give the same run to round-off (tested).
"""

from __future__ import annotations

from controllers.interface import Controller


def takes_readings(controller: Controller) -> bool:
    """Whether the controller does something of its own with preview readings."""
    return type(controller).observe_road is not Controller.observe_road


def compiled_law(engine, controller: Controller, loop, actuation, grid, hold: int):
    """The law to run compiled, prepared on ``engine``; None: sample the controller.

    Compiled when the engine compiles linear loops, the run holds whole
    samples and none of its parts needs Python: no preview reader, a fixed
    latency, ``update`` and ``applied`` the ones the form describes, and, for
    a design that reports an estimate, a form that says how it reads.
    """
    if not (
        engine.compiles_linear_loops
        and (grid.size - 1) % hold == 0
        and loop.preview is None
        and not actuation.measured_latency
        and not takes_readings(controller)
        and _form_is_its_update(controller)
    ):
        return None
    law = controller.linear_form()
    if law is None:
        return None
    if not (law.estimate_names or type(controller).estimate is Controller.estimate):
        return None  # its estimation error could not be reported
    engine.prepare_linear(grid, hold, law, actuation)
    return law


def run_engine(engine, grid, hold: int, loop, force_limit: float, actuation, law):
    """(result, saturated share) of the run: compiled with a ``law``, else sampled."""
    if law is None:
        res = engine.run(grid, hold, loop, actuation=actuation)
        return res, loop.saturated / max(loop.samples, 1)
    run = engine.run_linear(
        grid,
        hold,
        law,
        force_limit,
        actuation=actuation,
        sensors=loop.sensors,
        check=None if loop.interrupt is None else loop.interrupt.check,
        who=f"controller {loop.controller.name!r}",
    )
    loop.take_estimates(run.estimates, run.result, hold)
    return run.result, run.saturated_fraction


def _form_is_its_update(controller: Controller) -> bool:
    """Whether ``linear_form`` still describes what ``update`` and ``applied`` do.

    Not when either is replaced on the object, or a subclass overrides one
    without its own ``linear_form``: the override is what the user means to run.
    """
    if any(name in vars(controller) for name in ("update", "applied")):
        return False
    mro = type(controller).__mro__

    def owner(name: str) -> type:
        return next(k for k in mro if name in vars(k))

    form = owner("linear_form")
    return issubclass(form, owner("update")) and issubclass(form, owner("applied"))
