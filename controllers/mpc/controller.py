"""The MPC as a sampled controller: warm start, road preview, fallback, timing.

Each sample the previous solution is shifted by one sample as the initial
guess, the road ahead (or the present road, held) fills the stage
parameters, and the SQP (:class:`~controllers.mpc.qp.GaussNewtonSQP`) runs
one step (real-time iteration) or to convergence.  A failed or late solve
applies the shifted previous plan; when that plan is used up, the LQR of the
same ride cost takes over until a solve succeeds.  Every such step is
recorded in ``events``.
"""

from __future__ import annotations

import time

import numpy as np

from suspension import TruckModel, defaults
from suspension.linear import state_names
from suspension.roads import Road

from ..base import Controller
from ..lqr import StateFeedback, lqr_design
from .ocp import OptimalControlProblem
from .qp import GaussNewtonSQP, Iterate
from .settings import MPCSettings


class MPC(Controller):
    """Nonlinear MPC of the truck's actuator forces, with road preview.

    Parameters
    ----------
    model : TruckModel
        The plant; its actuators are the decision variables.
    road : Road or None
        The road the truck drives on; with ``preview`` the controller reads
        the road ahead of both wheels from it.  None means no road knowledge
        beyond the present (flat road ahead).
    settings : MPCSettings
        Horizon, weights, limits, solver.
    preview : bool
        Use the road ahead; without it the present road is held over the
        horizon.
    sample_time : float
        Sampling interval (s), also the collocation interval.

    Attributes
    ----------
    problem : OptimalControlProblem
        The optimal control problem solved every sample.
    sqp : GaussNewtonSQP
        Its solver.
    design : LQRDesign
        The LQR of ``settings.weights``: terminal cost and fallback.
    fallback : StateFeedback
        The LQR gain with the W_k filter state, which the MPC shares.
    iterations : list of int
        SQP steps of every solve (0 for a failed one).
    """

    name = "mpc"

    def __init__(
        self,
        model: TruckModel,
        road: Road | None = None,
        settings: MPCSettings = MPCSettings(),
        preview: bool = True,
        sample_time: float = defaults.MPC_SAMPLE_TIME,
    ) -> None:
        if not isinstance(settings, MPCSettings):
            raise TypeError(f"settings must be MPCSettings, got {type(settings).__name__}")
        super().__init__(model, state_names(model) + ["seat_acc"], sample_time)
        self.road = road
        self.settings = settings
        self.preview = bool(preview) and road is not None
        self.name = "mpc" if self.preview else "mpc-no-preview"
        self.design = lqr_design(model, settings.weights)
        self.fallback = StateFeedback(self.design, self.sample_time)
        self.problem = OptimalControlProblem(model, settings, self.sample_time, self.design)
        self.sqp = GaussNewtonSQP(self.problem)
        self.reset()

    def reset_state(self) -> None:
        self.fallback.reset()
        self.iterate = Iterate.zeros(self.problem.dims)
        self._a = np.zeros(self.model.n_a)
        self._plan: list[np.ndarray] = []
        self.iterations: list[int] = []
        self._started = False

    def _warm_start(self, xt: np.ndarray) -> None:
        """Shift the previous solution by one sample (or fill it from the stage state ``xt``)."""
        dm, it = self.problem.dims, self.iterate
        if self._started:
            # drop stage 0 and repeat the last stage
            it.W = np.r_[it.W[dm.nz :], it.W[-dm.nz :]]
            it.K = np.vstack([it.K[1:], it.K[-1:]])
        else:
            stage = np.r_[xt, np.zeros(dm.nu)]
            it.W = np.r_[np.tile(stage, dm.N), xt]
            it.K = np.tile(np.tile(xt[: dm.nx], dm.d), (dm.N, 1))
        it.W[: dm.nxt] = xt

    def _solve(self, t: float) -> str | None:
        """Solve at time ``t`` from the warm start; why it counts as failed, or None."""
        R = self.problem.road_parameters(self.road, t, self.preview)
        tic = time.perf_counter()
        reason = None
        try:
            iters = self.sqp.solve(self.iterate, R)
        except RuntimeError as exc:
            reason, iters = str(exc), 0
        elapsed = time.perf_counter() - tic
        self.solve_times.append(elapsed)
        self.iterations.append(iters)
        budget = self.settings.time_budget
        if reason is None and budget is not None and elapsed > budget:
            reason = f"solve took {elapsed * 1e3:.1f} ms > budget {budget * 1e3:.1f} ms"
        return reason

    def update(self, t, y):
        dm = self.problem.dims
        x_truck = np.asarray(y[: 2 * dm.nq], dtype=float)
        seat_acc = y[2 * dm.nq]
        self._warm_start(self.problem.stage_state(x_truck, self.fallback.filter_state, self._a))
        reason = self._solve(t)
        if reason is None:
            plan = self.iterate.forces(dm) * self.settings.weights.force_scale
            a, self._plan = plan[0], list(plan[1:])
            self._started = True
        elif self._plan:
            a = self._plan.pop(0)
            self.record(t, "shifted plan", reason)
        else:
            a = self.fallback.forces(x_truck)
            self.record(t, "LQR fallback", reason)
            self._started = False
        a = np.clip(a, -self.settings.force_limit, self.settings.force_limit)
        # the W_k filter state advances with the measured seat acceleration
        self.fallback.take_in(seat_acc)
        self._a = a
        return a

    def applied(self, forces) -> None:
        # the rate constraint and cost start from the force the plant really got
        self._a = np.asarray(forces, dtype=float).copy()

    def timing(self) -> dict[str, float]:
        """Median, 95th percentile and maximum solve time (s), solves and fallbacks."""
        base = super().timing() or {"median": 0.0, "p95": 0.0, "max": 0.0}
        return {**base, "solves": len(self.solve_times), "fallbacks": len(self.events)}
