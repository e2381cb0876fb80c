"""Simulating the truck: the SUNDIALS layer, open loop, and the closed-loop engines.

:mod:`~suspension.simulation.simulator` (:func:`~suspension.simulate`, the one
entry point), :mod:`~suspension.simulation.sundials` (IDAS/CVODES calls and
their errors), :mod:`~suspension.simulation.open_loop` (forces known in
advance), :mod:`~suspension.simulation.engine` (the seam a closed-loop engine
implements, the command schedule), :mod:`~suspension.simulation.adaptive`
(SUNDIALS restarted every sample, the reference),
:mod:`~suspension.simulation.fixed_step` (RK4, compiled) and
:mod:`~suspension.simulation.result` (:class:`SimulationResult`).
"""
