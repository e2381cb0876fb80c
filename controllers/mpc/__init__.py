"""Nonlinear model predictive control on the full nonlinear truck, with road preview.

The package is split by responsibility:

:mod:`~controllers.mpc.settings`
    :class:`MPCSettings`: horizon, ride cost, limits, solver choices.
:mod:`~controllers.mpc.ocp`
    :class:`OptimalControlProblem`: the prediction model (the nonlinear
    state-space truck with the W_k filter and the previous force), its Radau
    collocation, the least-squares cost, constraints and the LQR terminal
    cost; the stage function and its map over the horizon.
:mod:`~controllers.mpc.sqp_step`
    :class:`GaussNewtonSQP`: scaling, bounds, the structured QP and the SQP
    steps with the collocation states eliminated stage by stage.
:mod:`~controllers.mpc.stage_qp`
    The QP of one SQP step as one CasADi graph (stage linearisation, block
    elimination of the collocation states, scaled QP assembly), for C.
:mod:`~controllers.mpc.compiled_step`
    :class:`~controllers.mpc.compiled_step.CompiledSQP` (``backend="compiled"``,
    what :func:`~controllers.registry.make_controller` uses): the whole RTI
    step, HPIPM's solve included, as one compiled C function;
    :mod:`~controllers.mpc.compiled_assembly` (``backend="mixed"``) the same graph with
    the QP solved by the interpreted HPIPM.
:mod:`~controllers.mpc.c_library`
    Generating, compiling and caching those libraries on disk.
:mod:`~controllers.mpc.controller`
    :class:`MPC`: the sampled controller (warm start, road preview, fallback
    to the LQR, timing and events).
"""

from controllers.mpc.controller import MPC
from controllers.mpc.ocp import LINEARISATION_OUTPUTS, STAGE_OUTPUTS, OCPDims, OptimalControlProblem
from controllers.mpc.qp_solve import QPFailure
from controllers.mpc.settings import (
    BACKENDS,
    DEADLINE_MARGIN,
    MODES,
    MPC_WEIGHTS,
    QP_SOLVERS,
    MPCSettings,
)
from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate

__all__ = [
    "BACKENDS",
    "DEADLINE_MARGIN",
    "LINEARISATION_OUTPUTS",
    "MODES",
    "MPC",
    "MPC_WEIGHTS",
    "QP_SOLVERS",
    "STAGE_OUTPUTS",
    "GaussNewtonSQP",
    "Iterate",
    "MPCSettings",
    "OCPDims",
    "OptimalControlProblem",
    "QPFailure",
]
