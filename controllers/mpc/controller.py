"""The MPC as a sampled controller: warm start, road preview, fallback, timing.

Each sample the previous solution is shifted by one sample as the initial
guess, the road ahead (or the present road, held) fills the stage
parameters, and the SQP (:class:`~controllers.mpc.sqp_step.GaussNewtonSQP`) runs
one step (real-time iteration) or to convergence.  A failed or late solve
applies the shifted previous plan; when that plan is used up, the LQR of the
same ride cost takes over until a solve succeeds.  Every such step is
recorded in ``events``.  The whole update (estimate, warm start, solve) is
timed (``solve_times``) and counted in ``deadline_misses`` when it overruns
the sample time less a margin.  That deadline is enforced by default
(``settings.time_budget="auto"``): a late update is treated as a failed
solve, so the truck gets the fallback's force, as a real-time controller
would apply it when its solver overran.  Whether an update is late is
decided by a model of its computation (a cost per SQP step,
``settings.deadline_clock="modelled"``), so a run is the same on an idle or
a loaded machine; the measured times are reported beside it, and
``deadline_clock="wall-clock"`` lets them decide, for hardware-like runs.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from controllers.commands_in_flight import CommandsInFlight
from controllers.estimation.ekf import ExtendedKalmanFilter
from controllers.interface import Controller
from controllers.lqr import StateFeedback, lqr_design
from controllers.mpc.ocp import OptimalControlProblem
from controllers.mpc.settings import MPCSettings, nominal_deadline
from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate
from controllers.road_knowledge import RoadKnowledge
from suspension import TruckModel, defaults
from suspension.analysis.linearization import state_names
from suspension.codegen.compiler import CompilationFailed, CompilerNotFound
from suspension.validation import check_number


class MPC(Controller):
    """Nonlinear MPC of the truck's actuator forces, with road preview.

    Parameters
    ----------
    model : TruckModel
        The plant; its actuators are the decision variables.
    road_knowledge : RoadKnowledge or None
        What it knows of the road (:class:`~controllers.road_knowledge.ExactRoad`
        in ideal mode, :class:`~controllers.road_knowledge.MeasuredRoad` from
        the preview sensor otherwise); with ``preview`` it reads the road
        ahead of both wheels from it.  None: no road knowledge (flat road).
    settings : MPCSettings
        Horizon, weights, limits, solver.
    preview : bool
        Use the road ahead; without it the present road is held over the
        horizon.
    sample_time : float
        Sampling interval (s), also the collocation interval.
    estimator : ExtendedKalmanFilter or None
        Estimate the state from the filter's sensors; None reads the exact
        state (ideal mode).
    latency : float
        Delay (s) from the sample to the force taking effect, >= 0 and of any
        length (a sample or more: the commands sent and not yet acting are
        kept): the solve starts from the estimate predicted across it, under
        the commands that act until then.

    Notes
    -----
    With ``settings.actuator_tau`` > 0 the prediction, the terminal cost
    and the fallback carry the actuator lag: the decisions are commands, and
    the actuator forces the solve starts from are the estimator's (or, with
    the exact state, the lag run on the commands sent).

    Attributes
    ----------
    problem : OptimalControlProblem
        The optimal control problem solved every sample.
    sqp : GaussNewtonSQP, MixedSQP or CompiledSQP
        Its solver (``MixedSQP`` with ``settings.backend == "mixed"``,
        ``CompiledSQP`` with ``"compiled"``).
    backend : str
        The backend in use: ``"mixed"``, ``"compiled"``, or ``"python"`` (asked
        for, or no C compiler).
    build_info : BuildInfo or None
        How the compiled library was obtained (path, cached, build time).
    deadline : float or None
        The enforced update deadline (s); None when ``settings.time_budget`` is None.
    deadline_clock : str
        ``settings.deadline_clock``: modelled or wall-clock.
    nominal_deadline : float
        The deadline misses are counted against: the enforced one, else the
        sample time less the margin.
    deadline_misses : int
        Updates of this run that overran ``nominal_deadline`` by the clock
        that decides (``settings.deadline_clock``).
    wall_clock_misses : int
        Updates of this run whose measured time overran ``nominal_deadline``.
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
        road_knowledge: RoadKnowledge | None = None,
        settings: MPCSettings = MPCSettings(),
        preview: bool = True,
        sample_time: float = defaults.MPC_SAMPLE_TIME,
        estimator: ExtendedKalmanFilter | None = None,
        latency: float = 0.0,
    ) -> None:
        if not isinstance(settings, MPCSettings):
            raise TypeError(f"settings must be MPCSettings, got {type(settings).__name__}")
        if road_knowledge is not None and not isinstance(road_knowledge, RoadKnowledge):
            raise TypeError(
                "road_knowledge must be a RoadKnowledge (a preview sensor's MeasuredRoad, "
                f"or ExactRoad in ideal mode), got {type(road_knowledge).__name__}"
            )
        check_number("latency", latency, "s", low=0.0)
        if estimator is not None and "seat_acc" not in estimator.sensors:
            raise ValueError("the estimator's sensors must include 'seat_acc' (the W_k filter)")
        names = estimator.sensors if estimator is not None else state_names(model) + ["seat_acc"]
        super().__init__(model, names, sample_time)
        self.road_knowledge = road_knowledge
        self.estimator = estimator
        self.estimator_name = None if estimator is None else estimator.name
        self.latency = float(latency)
        self._flight = CommandsInFlight(self.latency, sample_time, model.n_a)
        self.settings = settings
        self.preview = bool(preview) and road_knowledge is not None
        prefix = "linear-mpc" if settings.prediction == "linear" else "mpc"
        self.name = prefix if self.preview else f"{prefix}-no-preview"
        if estimator is not None and estimator.actuator_tau != settings.actuator_tau:
            raise ValueError(
                f"the estimator's actuator_tau ({estimator.actuator_tau:g} s) must be the "
                f"prediction's (settings.actuator_tau = {settings.actuator_tau:g} s)"
            )
        self.design = lqr_design(model, settings.weights, actuator_tau=settings.actuator_tau)
        self.fallback = StateFeedback(self.design, self.sample_time)
        self.problem = OptimalControlProblem(model, settings, self.sample_time, self.design)
        self.deadline = settings.deadline(self.sample_time)
        self.deadline_clock = settings.deadline_clock  # what decides that an update is late
        if self.deadline is not None and self.deadline > self.sample_time:
            raise ValueError(
                f"time_budget must be at most the sample time ({self.sample_time:g} s): an "
                f"update that takes longer misses the next sample; got {self.deadline:g} s"
            )
        # what misses are counted against, enforced or not
        self.nominal_deadline = self.deadline or nominal_deadline(self.sample_time)
        self.sqp = GaussNewtonSQP(self.problem)
        self.backend, self.build_info = "python", None
        if settings.backend != "python":
            self._use_compiled(settings.backend)
        self._warm_up()
        self.reset()

    def _warm_up(self) -> None:
        """One untimed solve at rest: first-call costs (allocation) are not a deadline miss."""
        if self.estimator is not None:
            self.estimator.prepare(self._flight.rest)
        dm = self.problem.dims
        try:
            self.sqp.solve(Iterate.zeros(dm), np.zeros((4, dm.N * (dm.d + 1))))
        except RuntimeError:
            pass  # a real failure shows, and falls back, in the first update

    def _use_compiled(self, backend: str) -> None:
        """Swap in the ``backend``'s compiled SQP; where it cannot be built, say why in one line."""
        # codegen machinery only when asked for
        from controllers.mpc.c_library import CacheUnavailable

        if backend == "mixed":
            from controllers.mpc.compiled_assembly import MixedSQP as Compiled
        else:
            from controllers.mpc.compiled_step import CompiledSQP as Compiled
        definition = self.model.definition
        # the problem is made from the truck, the settings and the sample time alone
        key = None if definition is None else (definition, self.settings, self.sample_time)
        try:
            self.sqp = Compiled(self.sqp) if backend == "mixed" else Compiled(self.sqp, key=key)
        except (CompilerNotFound, CompilationFailed, CacheUnavailable) as exc:
            message = str(exc.args[0]) if exc.args else ""
            reason = f"{type(exc).__name__}: {(message.splitlines() or [''])[0]}"
            warnings.warn(f"MPC: {reason}; using the Python path", stacklevel=3)
            return
        self.backend, self.build_info = backend, self.sqp.info
        if backend == "compiled" and self.estimator is not None:
            # its prediction and measurement too (the VM's EKF was a fifth of an update)
            self.estimator.compile(self._flight.rest)

    def reset_state(self) -> None:
        if self.estimator is not None:
            self.estimator.reset()
        self.fallback.reset()
        self.iterate = Iterate.zeros(self.problem.dims)
        self._a = np.zeros(self.model.n_a)
        self._force = np.zeros(self.model.n_a)  # the actuator forces now (lag, exact state)
        self._flight.reset()
        self._plan: list[np.ndarray] = []
        self.iterations: list[int] = []
        self.qp_times: list[float] = []
        self.deadline_misses = 0
        self.wall_clock_misses = 0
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

    def _solve(self, t: float, start: float) -> str | None:
        """Solve at time ``t`` from the warm start; why it counts as failed, or None.

        ``start`` is when the update began (``time.perf_counter``): the deadline
        holds for the whole update.
        """
        R = self.problem.road_parameters(self.road_knowledge, t, self.preview)
        tic = time.perf_counter()
        reason = None
        try:
            iters = self.sqp.solve(self.iterate, R)
        except RuntimeError as exc:
            reason, iters = str(exc), 0
        now = time.perf_counter()
        self.qp_times.append(now - tic)
        self.iterations.append(iters)
        took = self._spent(now - start, iters)
        if self.deadline is not None and took > self.deadline and reason is None:
            how = "took" if self.settings.deadline_clock == "wall-clock" else "modelled at"
            reason = f"deadline: update {how} {took * 1e3:.1f} ms > {self.deadline * 1e3:.1f} ms"
        return reason

    def _spent(self, measured: float, steps: int) -> float:
        """The update's time by the deciding clock: measured, or modelled from its steps."""
        if self.settings.deadline_clock == "wall-clock":
            return measured
        return self.settings.modelled_time(steps)

    def _road_after(self, t: float):
        """The road inputs at times after ``t`` (rows), as the road knowledge has them."""
        if self.road_knowledge is None:
            return lambda offsets: np.zeros((len(offsets), self.model.n_road))
        return lambda offsets: self.road_knowledge.wheel_inputs(t + np.asarray(offsets))

    def _state(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(truck state the solve starts from, the actuator forces then (N, empty without
        a lag), measured seat acceleration)."""
        dm = self.problem.dims
        if self.estimator is None:
            force = self._force
            for command, duration, _ in self._flight.until_acting():
                force = self._lagged(force, command, duration)
            return np.asarray(y[: 2 * dm.nq], dtype=float), force[: dm.nf], float(y[2 * dm.nq])
        road = self._road = self._road_after(t)  # also the road of the estimator's prediction
        x = self.estimator.correct(y, self._flight.acting, road(np.zeros(1))[0])
        if self.latency > 0:  # where the truck will be when this sample's force acts
            x = self.estimator.ahead_through(self._flight.until_acting(), road)
        nt = self.estimator.n_truck
        seat_acc = float(y[self.measurements.index("seat_acc")])
        return x[:nt], x[nt : nt + dm.nf], seat_acc

    def _lagged(self, force: np.ndarray, command: np.ndarray, duration: float) -> np.ndarray:
        """The actuator forces ``duration`` s on, under a held ``command`` (the lag alone)."""
        tau = self.settings.actuator_tau
        if tau <= 0:
            return np.asarray(command, dtype=float)
        return command + (force - command) * np.exp(-duration / tau)

    def _fallback_forces(self, x_truck: np.ndarray, force: np.ndarray) -> np.ndarray:
        """The LQR's forces, on the actuator forces too where it carries the lag."""
        return self.fallback.forces(np.r_[x_truck, force / self.settings.weights.force_scale])

    def update(self, t, y):
        start = time.perf_counter()
        x_truck, force, seat_acc = self._state(t, np.asarray(y, dtype=float))
        xt = self.problem.stage_state(x_truck, self.fallback.filter_state, self._a, force)
        self._warm_start(xt)
        reason = self._solve(t + self.latency, start)
        if reason is None:
            plan = self.iterate.forces(self.problem.dims) * self.settings.weights.force_scale
            a, self._plan = plan[0], list(plan[1:])
            self._started = True
        elif self._plan:
            a = self._plan.pop(0)
            self.record(t, "shifted plan", reason)
        else:
            a = self._fallback_forces(x_truck, force)
            self.record(t, "LQR fallback", reason)
            self._started = False
        a = np.clip(a, -self.settings.force_limit, self.settings.force_limit)
        # the W_k filter state advances with the measured seat acceleration
        self.fallback.take_in(seat_acc)
        took = time.perf_counter() - start
        self.solve_times.append(took)
        # counted on the whole update (a solve just in time can still be late)
        self.wall_clock_misses += int(took > self.nominal_deadline)
        spent = self._spent(took, self.iterations[-1])
        self.deadline_misses += int(spent > self.nominal_deadline)
        return a

    def applied(self, forces) -> None:
        # the rate constraint and cost start from the force the plant really got
        forces = np.asarray(forces, dtype=float).copy()
        # over this sample: the acting command for the rest of the latency, then the next
        now, after = self._flight.over_this_sample(forces)
        rest = self._flight.rest
        if self.estimator is not None:
            self.estimator.predict_split(now, after, rest, self._road)
        else:
            then = self._lagged(self._force, now, rest)
            self._force = self._lagged(then, after, self.sample_time - rest)
        self._flight.send(forces)
        self._a = forces

    def estimate(self) -> dict[str, float] | None:
        return None if self.estimator is None else self.estimator.estimate()

    def timing(self) -> dict[str, float]:
        """Whole-update wall times (s): median, p95, p99, max; solves, fallbacks, misses,
        and the QPs solved and how many of them by the QP without its inequalities alone."""
        t = np.asarray(self.solve_times)
        stats = {"median": 0.0, "p95": 0.0, "p99": 0.0, "max": 0.0}
        if t.size:
            stats = {
                "median": float(np.median(t)),
                "p95": float(np.percentile(t, 95)),
                "p99": float(np.percentile(t, 99)),
                "max": float(t.max()),
            }
        return {
            **stats,
            "solves": len(self.solve_times),
            "fallbacks": len(self.events),
            "deadline_misses": self.deadline_misses,
            "wall_clock_misses": self.wall_clock_misses,
            "qps": self.sqp.counts.qps,
            "equality_qps": self.sqp.counts.equality,
        }
