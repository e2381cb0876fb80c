"""What the MPC is asked to do: horizon, ride cost, limits and solver choices."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from controllers.design.ride_cost import RideWeights
from suspension import defaults
from suspension.validation import check_bool, check_integer, check_positive, is_number

#: The MPC's ride cost: the LQR's with a cabin and a force-rate term and a lighter
#: travel weight (the travel limit is also a soft constraint).
#: Its effort, road-holding, travel and cabin weights from ``truck-suspension tune
#: mpc-iso-c`` (realistic, ISO C at 20 m/s: force RMS ≤ 8 kN, travel ≤ 100 mm, tyre loads
#: ≤ passive + 10 %, no lift-off); the linear MPC shares them.
MPC_WEIGHTS = RideWeights(
    comfort=10.0,
    cabin=2.463,
    road_holding=4.265,
    travel=2.479,
    effort=0.6166,
    rate=0.01,
    travel_scale=0.1,
)
#: QP solvers the MPC can use (CasADi ``conic`` plugins).
QP_SOLVERS = ("hpipm", "osqp", "qrqp")
#: ``"rti"``: one SQP step per sample; ``"converged"``: SQP steps to convergence.
MODES = ("rti", "converged")
#: Prediction models: the nonlinear truck, or its linearisation at rest.
PREDICTIONS = ("nonlinear", "linear")
#: ``"python"``: NumPy elimination, HPIPM through CasADi; ``"mixed"``: the stage
#: linearisation, elimination and QP assembly as compiled C, HPIPM through CasADi
#: (:mod:`~controllers.mpc.compiled_assembly`); ``"compiled"``: the whole SQP step, QP solve
#: included, as compiled C (:mod:`~controllers.mpc.compiled_step`).
BACKENDS = ("python", "mixed", "compiled")
#: The backend :func:`~controllers.registry.make_controller` (and so ``compare`` and the
#: studies) gives the MPC.
FACTORY_BACKEND = "compiled"
#: Share of the sample time kept free of the controller update by the default
#: deadline: the budget is (1 − margin) · sample time, 16 ms at 50 Hz.
DEADLINE_MARGIN = 0.2
#: The longest horizon (samples) the MPC builds: its problem grows with every stage
#: (about 55 ms and 0.4 MB of building per stage here: 2 000 stages took 110 s and
#: 845 MB before anything ran), and 500 samples are 10 s ahead at 50 Hz.
MAX_HORIZON = 500
#: Radau collocation points per sample the transcription supports.
DEGREES = (1, 2, 3, 4)
#: What decides whether an update met its deadline: ``"modelled"``, a model of its
#: computation (a fixed cost plus a cost per SQP step), so a run depends only on its
#: inputs and seed; ``"wall-clock"``, the measured time, as on the real hardware (a
#: hardware-in-the-loop-like run, whose scores depend on the machine's load).
DEADLINE_CLOCKS = ("modelled", "wall-clock")
#: The modelled computation: estimator, warm start and road preview, and one SQP step
#: of the compiled backend (N = 25, degree 2), the medians of ``benchmarks/mpc.py`` on
#: the reference 2-core machine (s).
UPDATE_COST = 1.0e-3
SQP_STEP_COST = 2.6e-3


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, ride cost, limits and solver choices of the MPC.

    Attributes
    ----------
    horizon : int
        Samples predicted, 2 to :data:`MAX_HORIZON` (25: 0.5 s at 50 Hz).
    degree : int
        Radau collocation points per sample, 1..4.
    weights : RideWeights
        The ride cost on normalised signals (:mod:`controllers.design.ride_cost`); also the
        cost of the LQR that gives the terminal cost and the fallback.  Its
        ``rate`` weighs the force change per sample per ``rate_limit``; it must
        keep ``wk_shaping`` on (the prediction model carries the W_k filter).
    force_limit : float
        Hard bound on each force (N), > 0.
    rate_limit : float
        Hard bound on the force rate (N/s), > 0.
    travel_limit : float
        Soft bound on each suspension travel (m), > 0.
    slack_weight : float
        Exact L1 penalty on travel beyond ``travel_limit`` (per limit), > 0.
    tyre_contact_margin : float or None
        Soft bound on each axle's tyre unloading: the tyre keeps at least this
        share of its static load, in [0, 1) (default 0.1); None: no bound.  It
        shares the axle's slack with the travel bound (the larger violation
        pays).  Where the tyres never come near lifting off (ISO C) it is
        inactive; on rough roads it keeps the wheels on the road, which the
        ride cost's quadratic tyre-load term alone does not (ISO E at 20 m/s: a
        wheel off the road 13.6 % of the time instead of 18.9 %).
    qp_solver : str
        One of :data:`QP_SOLVERS`.
    equality_first : bool
        Solve each QP first without its inequalities (forces and states only,
        the slacks at zero: one Riccati pass) and keep that solution where it
        satisfies them all, as it is then the whole QP's exact solution; else
        solve the whole QP (:mod:`~controllers.mpc.equality_qp`).  Default
        True: on ISO C at 20 m/s about nine steps in ten need no more, and
        the compiled step takes about half the time.
    mode : str
        One of :data:`MODES`.
    max_iter : int
        SQP steps per sample in converged mode, >= 1.
    tol : float
        Largest scaled step that counts as converged, > 0.
    jit : bool
        Compile the stage linearisation to C.
    time_budget : float, None or "auto"
        Enforced deadline (s, > 0) of the whole controller update (estimate,
        warm start, solve): a slower update is not used; the fallback (the
        shifted plan, then the LQR) acts instead, as after a failed solve, and
        the miss is counted (``MPC.timing()["deadline_misses"]``) and logged
        as an event.  ``"auto"`` (default): the sample time less
        :data:`DEADLINE_MARGIN` of it.  None: nothing is enforced (the
        updates over the ``"auto"`` deadline are still counted), for runs
        that must not depend on the machine's load, such as ideal mode.
    deadline_clock : str
        One of :data:`DEADLINE_CLOCKS`: what decides that an update is late.
        ``"modelled"`` (default): its modelled computation time,
        ``update_cost + steps × sqp_step_cost``, against the budget — the same
        run whatever the machine's load; the measured times are still timed
        and their misses counted (``wall_clock_misses``).  ``"wall-clock"``:
        the measured time decides, as on the truck's own computer.
    update_cost, sqp_step_cost : float
        The modelled computation (s, > 0): per update, and per SQP step.
    backend : str
        One of :data:`BACKENDS`.  ``"mixed"`` and ``"compiled"`` fall back to
        ``"python"``, with a one-line warning, where no C compiler exists.
    prediction : str
        One of :data:`PREDICTIONS`: ``"nonlinear"``, the plant's own equations;
        ``"linear"``, their linearisation at rest (the same OCP, solver, cost
        and constraints otherwise: what nonlinear prediction adds).
    actuator_tau : float
        Time constant (s) of the first-order actuator lag the prediction
        carries, >= 0: the decisions are then the commands and the forces
        follow them with this lag (0: the force is the command, an ideal
        actuator).
    """

    horizon: int = 25
    degree: int = 2
    weights: RideWeights = MPC_WEIGHTS
    force_limit: float = defaults.FORCE_LIMIT
    rate_limit: float = 1.5e6
    travel_limit: float = defaults.TRAVEL_LIMIT
    slack_weight: float = 1e3
    tyre_contact_margin: float | None = 0.1
    qp_solver: str = "hpipm"
    equality_first: bool = True
    mode: str = "rti"
    max_iter: int = 10
    tol: float = 1e-6
    jit: bool = False
    time_budget: float | str | None = "auto"
    deadline_clock: str = "modelled"
    update_cost: float = UPDATE_COST
    sqp_step_cost: float = SQP_STEP_COST
    prediction: str = "nonlinear"
    backend: str = "python"
    actuator_tau: float = 0.0

    def __post_init__(self) -> None:
        check_integer("horizon", self.horizon, low=2, high=MAX_HORIZON)
        check_integer("degree", self.degree, low=DEGREES[0], high=DEGREES[-1])
        if not isinstance(self.weights, RideWeights):
            raise ValueError(f"weights must be a RideWeights, got {type(self.weights).__name__}")
        if not self.weights.wk_shaping:
            raise ValueError(
                "weights.wk_shaping must be True: the MPC's prediction model carries the W_k filter"
            )
        for name in (
            "force_limit",
            "rate_limit",
            "travel_limit",
            "slack_weight",
            "tol",
            "update_cost",
            "sqp_step_cost",
        ):
            check_positive(name, getattr(self, name))
        for name, allowed in (
            ("qp_solver", QP_SOLVERS),
            ("mode", MODES),
            ("prediction", PREDICTIONS),
            ("backend", BACKENDS),
            ("deadline_clock", DEADLINE_CLOCKS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(
                    f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}"
                )
        check_positive("actuator_tau", self.actuator_tau, "s", allow_zero=True)
        margin = self.tyre_contact_margin
        if margin is not None and not (is_number(margin) and 0 <= margin < 1):
            raise ValueError(
                f"tyre_contact_margin must be None or a number in [0, 1) (a share of the "
                f"static tyre load), got {margin!r}"
            )
        check_integer("max_iter", self.max_iter, low=1)
        check_bool("jit", self.jit)
        check_bool("equality_first", self.equality_first)
        budget = self.time_budget
        named = budget is None or (isinstance(budget, str) and budget == "auto")
        if not (named or (is_number(budget) and budget > 0)):
            raise ValueError(
                'time_budget must be None, "auto" or a finite number > 0 s, '
                f"got {self.time_budget!r}"
            )

    def deadline(self, sample_time: float) -> float | None:
        """The enforced update deadline (s) at ``sample_time``, or None for none."""
        if self.time_budget == "auto":
            return nominal_deadline(sample_time)
        return None if self.time_budget is None else float(self.time_budget)

    def modelled_time(self, steps: int) -> float:
        """The modelled computation time (s) of an update that took ``steps`` SQP steps."""
        return self.update_cost + steps * self.sqp_step_cost

    def replace(self, **changes: object) -> MPCSettings:
        """A copy with some settings changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)


def nominal_deadline(sample_time: float) -> float:
    """The sample time less :data:`DEADLINE_MARGIN` of it: what a real-time update must meet."""
    return (1.0 - DEADLINE_MARGIN) * float(sample_time)
