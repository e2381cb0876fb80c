"""The truck itself: parameters, equations, the symbolic model and its forms.

:mod:`~suspension.truck.parameters` (the paper's values),
:mod:`~suspension.truck.equations` (every force element and the equations of
motion, on numbers or CasADi symbols), :mod:`~suspension.truck.model`
(:class:`TruckModel`: the one symbolic model, equilibrium, wheel inputs),
:mod:`~suspension.truck.state_space` (the hinge constraint eliminated),
:mod:`~suspension.truck.formulations` (index 3, index 2 GGL, index 1, ODE),
:mod:`~suspension.truck.payload` (the load rule) and
:mod:`~suspension.truck.signals` (the catalogue of named signals).
"""
