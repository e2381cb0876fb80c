"""The MPC's optimal control problem, transcribed by Radau collocation.

Prediction model
    The state-space form of the nonlinear truck (p10 and λ eliminated, from
    the same symbolic model as the plant), augmented with the ISO 2631-1 W_k
    filter on the seat acceleration and with the previous actuator force.  The
    ODE is the plant's nonlinear model exactly, with no algebraic constraint
    to drift from and the fewest unknowns; a DAE form would add 13 algebraic
    unknowns per collocation point for no gain in fidelity.
    With ``settings.prediction == "linear"`` the same model is replaced by
    its tangent at rest (the CasADi Jacobians of that one right-hand side at
    x = 0, a = 0, road flat), everything else unchanged: the linear MPC.
    With an actuator lag (``settings.actuator_tau`` > 0) the decisions are
    the commands and the stage state also carries the actuator forces; a
    first-order lag under a held command is solved exactly,
    f(t) = c + (f_k − c) e^{−t/τ}, so the forces need no collocation states
    and the truck at every collocation point feels the force of that instant.
Transcription
    Direct collocation (Radau IIA, ``degree`` points per sample) over
    ``horizon`` samples; the road inputs at the start of every sample and at
    its collocation points are per-stage parameters (:meth:`road_parameters`).
Cost and constraints
    Gauss–Newton least squares on the W_k-weighted seat and the cabin
    acceleration, dynamic tyre loads, travel, force and force rate, each
    normalised as :func:`controllers.design.ride_cost.performance_scales` says; a terminal
    cost from the LQR Riccati solution, on the last state against the state the truck
    rests at on the last road heights (:meth:`OptimalControlProblem.terminal_state`:
    a road raised by a constant asks for no force); linear constraints on travel (soft,
    with slacks) and force rate.

Everything is written once per stage, as CasADi functions of the stage state
x̃ = (truck, filter, previous command / force_scale[, actuator force /
force_scale]), the stage input u = (command / force_scale, two travel
slacks), the collocation states K and the road r;
:attr:`OptimalControlProblem.stage` is the problem itself, for other
transcriptions; :attr:`OptimalControlProblem.linearisation` adds what a
Gauss–Newton SQP needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers.design.plant import comfort_weight
from controllers.design.ride_cost import PERFORMANCE_OUTPUTS, performance_scales
from controllers.lqr import LQRDesign, lqr_design
from controllers.mpc.settings import MPCSettings
from controllers.road_knowledge import RoadKnowledge
from suspension import TruckModel
from suspension.simulation.buffered_function import BufferedFunction
from suspension.truck.signals import signal_function

#: Outputs of :attr:`OptimalControlProblem.stage`.
STAGE_OUTPUTS = ("colloc", "x_next", "residual", "lincon", "slack_cost")
#: Outputs of :attr:`OptimalControlProblem.linearisation` (z = (x̃, u)).
LINEARISATION_OUTPUTS = (
    "colloc",
    "colloc_K",
    "colloc_z",
    "x_next",
    "x_next_K",
    "x_next_z",
    "lincon",
    "lincon_z",
    "hessian",
    "gradient",
)


@dataclass(frozen=True)
class OCPDims:
    """Sizes of the optimal control problem."""

    nq: int  # truck coordinates of the state-space form
    nw: int  # W_k filter states
    nx: int  # collocated states: truck (2 nq) and filter
    nxt: int  # stage state x̃: nx, the previous command and the actuator forces
    nu: int  # stage input u: the commands and two travel slacks
    na: int  # actuators
    ng: int  # linear constraints per stage (travel up, down, force rate, tyre unloading)
    N: int  # horizon (samples)
    d: int  # collocation points per sample
    nf: int = 0  # actuator force states in x̃ (na with an actuator lag, else 0)

    @property
    def nz(self) -> int:
        """Stage variables z = (x̃, u)."""
        return self.nxt + self.nu

    @property
    def nK(self) -> int:
        """Collocation states per stage."""
        return self.d * self.nx


@dataclass(frozen=True)
class _StageSymbols:
    """The symbols of one stage and the parts of them the expressions use."""

    xt: ca.SX  # stage state
    u: ca.SX  # stage input
    K: ca.SX  # collocation states, nx × d
    r: ca.SX  # road at the stage start and the collocation points, 4 × (d + 1)

    @classmethod
    def create(cls, dims: OCPDims) -> _StageSymbols:
        return cls(
            ca.SX.sym("xt", dims.nxt),
            ca.SX.sym("u", dims.nu),
            ca.SX.sym("K", dims.nx, dims.d),
            ca.SX.sym("r", 4, dims.d + 1),
        )


class OptimalControlProblem:
    """The MPC's optimal control problem over the horizon (see the module docstring).

    Parameters
    ----------
    model : TruckModel
        The plant; its actuators are the decision variables.
    settings : MPCSettings
        Horizon, collocation degree, weights, limits (``jit`` compiles
        :attr:`linearisation`).
    sample_time : float
        Sampling interval (s), also the collocation interval.
    design : LQRDesign, optional
        The LQR of ``settings.weights`` whose Riccati solution is the terminal
        cost; designed here if not given.

    Attributes
    ----------
    dims : OCPDims
        Sizes.
    tau : ndarray
        Stage start and collocation points, in samples (0, then ``degree`` points).
    stage : casadi.Function
        (xt, u, K, r) -> (colloc, x_next, residual, lincon, slack_cost): the
        collocation equations (= 0), the next stage state, the least-squares
        residuals, the linear constraints (travel rows ≤ 1, rate rows in
        [−1, 1]) and the slack penalty of one stage; K is the collocation
        states stacked by point.
    dynamics : casadi.Function
        (x, a, r) -> ẋ of the prediction model, a the forces / force_scale,
        r the four road inputs.
    terminal_cost : ndarray
        P of the terminal cost x̃_Nᵀ P x̃_N.
    linearisation : casadi.Function
        ``stage`` with its derivatives: the outputs :data:`LINEARISATION_OUTPUTS`
        (the Gauss–Newton Hessian JᵀJ and gradient in z = (x̃, u)).
    stage_map : BufferedFunction
        ``linearisation`` mapped over the horizon, stages as columns.
    """

    def __init__(
        self,
        model: TruckModel,
        settings: MPCSettings,
        sample_time: float,
        design: LQRDesign | None = None,
    ) -> None:
        self.model, self.settings, self.sample_time = model, settings, float(sample_time)
        self.actuator_tau = float(settings.actuator_tau)
        if design is None:
            design = lqr_design(model, settings.weights, actuator_tau=self.actuator_tau)
        self.design = design
        Wk = comfort_weight()
        self._Aw, self._Bw, self._Cw, self._Dw = (np.asarray(M) for M in (Wk.A, Wk.B, Wk.C, Wk.D))
        nq, nw, n_a = len(model.state_space_indices), self._Aw.shape[0], model.n_a
        nx = 2 * nq + nw
        nf = n_a if self.actuator_tau > 0 else 0
        self.dims = OCPDims(
            nq=nq,
            nw=nw,
            nx=nx,
            nxt=nx + n_a + nf,
            nu=n_a + 2,
            na=n_a,
            # travel up and down, force rate, and the tyre unloading where it is bounded
            ng=4 + n_a + (2 if settings.tyre_contact_margin is not None else 0),
            N=settings.horizon,
            d=settings.degree,
            nf=nf,
        )
        self._signals = signal_function(model, PERFORMANCE_OUTPUTS)
        self._scales = performance_scales(model, settings.weights)
        tau = ca.collocation_points(settings.degree, "radau")
        self.tau = np.r_[0.0, np.array(tau)]
        C, D, _ = (np.array(M) for M in ca.collocation_coeff(tau))
        self._C, self._D = C, D.ravel()
        # the lag's decay from the stage start to each collocation point and to the next stage
        self._decay = (
            np.exp(-np.r_[self.tau[1:], 1.0] * self.sample_time / self.actuator_tau) if nf else None
        )
        self._tangent = self._tangent_at_rest() if settings.prediction == "linear" else None
        self.stage, self.linearisation = self._stage_functions()
        self.dynamics = self._dynamics_function()
        self.stage_map = BufferedFunction(self.linearisation.map(settings.horizon))
        self.terminal_cost = self._terminal_cost()
        self.terminal_reference = self._terminal_reference()

    # ------------------------------------------------------------------ #
    # the model
    # ------------------------------------------------------------------ #
    def _rhs(self, xc: ca.SX, a_scaled: ca.SX, road: ca.SX) -> tuple[ca.SX, ca.SX]:
        """ẋ of the prediction model and the performance outputs (SI units)."""
        if self._tangent is None:
            return self._nonlinear_rhs(xc, a_scaled, road)
        f0, y0, A, B, E, C, D, F = self._tangent
        dx = f0 + ca.mtimes(A, xc) + ca.mtimes(B, a_scaled) + ca.mtimes(E, road)
        return dx, y0 + ca.mtimes(C, xc) + ca.mtimes(D, a_scaled) + ca.mtimes(F, road)

    def _tangent_at_rest(self) -> tuple[ca.DM, ...]:
        """The nonlinear model's values and Jacobians at rest: (f0, y0, A, B, E, C, D, F)."""
        x, a, r = ca.SX.sym("x", self.dims.nx), ca.SX.sym("a", self.dims.na), ca.SX.sym("r", 4)
        dx, y = self._nonlinear_rhs(x, a, r)
        parts = [dx, y] + [ca.jacobian(e, v) for e in (dx, y) for v in (x, a, r)]
        f = ca.Function("mpc_tangent", [x, a, r], parts)
        values = f(np.zeros(self.dims.nx), np.zeros(self.dims.na), np.zeros(4))
        return tuple(ca.DM(v) for v in values)

    def _nonlinear_rhs(self, xc: ca.SX, a_scaled: ca.SX, road: ca.SX) -> tuple[ca.SX, ca.SX]:
        """ẋ of the nonlinear truck and its performance outputs (SI units)."""
        nq, m = self.dims.nq, self.model
        q, qd, xw = xc[:nq], xc[nq : 2 * nq], xc[2 * nq :]
        a = a_scaled * self.settings.weights.force_scale
        p, v = m.full_coordinates(q, qd)
        y = self._signals(p, v, road, a)
        # the filter runs on the seat acceleration in m/s², as the controller's filter does
        dx = ca.vertcat(
            m.state_space_rhs(q, qd, road, a), ca.mtimes(self._Aw, xw) + self._Bw @ y[:1]
        )
        return dx, y

    def _dynamics_function(self) -> ca.Function:
        x = ca.SX.sym("x", self.dims.nx)
        a = ca.SX.sym("a", self.dims.na)
        r = ca.SX.sym("r", 4)
        return ca.Function(
            "mpc_dynamics", [x, a, r], [self._rhs(x, a, r)[0]], ["x", "a", "r"], ["xdot"]
        )

    # ------------------------------------------------------------------ #
    # one stage
    # ------------------------------------------------------------------ #
    def _force(self, s: _StageSymbols, point: int | None) -> ca.SX:
        """The force acting (/ force_scale) at collocation point ``point`` (None: the
        stage start; ``d``: the next stage's start): the command, or with an actuator
        lag the force relaxing from the stage's towards it."""
        dm, ak = self.dims, s.u[: self.dims.na]
        if not dm.nf:
            return ak
        f0 = s.xt[dm.nx + dm.na :]
        if point is None:
            return f0
        return ak + (f0 - ak) * self._decay[point]

    def _collocation(self, s: _StageSymbols) -> tuple[ca.SX, ca.SX]:
        """Radau collocation equations and the next stage state."""
        dm, h = self.dims, self.sample_time
        xk, ak = s.xt[: dm.nx], s.u[: dm.na]
        Z = ca.horzcat(xk, s.K)
        colloc = []
        for j in range(dm.d):
            dx, _ = self._rhs(s.K[:, j], self._force(s, j), s.r[:, j + 1])
            colloc.append(ca.mtimes(Z, self._C[:, j]) - h * dx)
        x_next = [ca.mtimes(Z, self._D), ak]
        if dm.nf:
            x_next.append(self._force(s, dm.d))
        return ca.vertcat(*colloc), ca.vertcat(*x_next)

    def _residual_and_constraints(self, s: _StageSymbols) -> tuple[ca.SX, ca.SX]:
        """Least-squares residuals and linear constraints at the stage start."""
        dm, st = self.dims, self.settings
        w, sc = st.weights.output_weights(), self._scales
        fs, h = st.weights.force_scale, self.sample_time
        xk, a_prev = s.xt[: dm.nx], s.xt[dm.nx : dm.nx + dm.na]
        ak, slack = s.u[: dm.na], s.u[dm.na :]
        _, y = self._rhs(xk, self._force(s, None), s.r[:, 0])
        wk_seat = ca.mtimes(self._Cw, xk[2 * dm.nq :]) + self._Dw @ y[:1]
        outputs = [np.sqrt(w[0]) * wk_seat / sc[0]] + [
            np.sqrt(w[i]) * y[i] / sc[i] for i in range(1, len(PERFORMANCE_OUTPUTS))
        ]
        # the force change per sample per what the rate limit allows in one sample
        resid = ca.vertcat(
            *outputs,
            np.sqrt(st.weights.effort) * ak,
            np.sqrt(st.weights.rate) * (ak - a_prev) / (h * st.rate_limit / fs),
        )
        travel, L = y[4:6], st.travel_limit  # x13, x23
        # travel beyond the slack per limit (rows ≤ 1), force rate per limit (rows in [−1, 1])
        rows = [travel / L - slack, -travel / L - slack, (ak - a_prev) * fs / (h * st.rate_limit)]
        if st.tyre_contact_margin is not None:
            # unloading −ΔF/F_static per what may go (1 − margin), beyond the axle's slack (≤ 1)
            unloading = -y[2:4] / sc[2:4]
            rows.append(unloading / (1.0 - st.tyre_contact_margin) - slack)
        return resid, ca.vertcat(*rows)

    def _stage_functions(self) -> tuple[ca.Function, ca.Function]:
        """The stage problem and its Gauss–Newton linearisation."""
        st = self.settings
        s = _StageSymbols.create(self.dims)
        colloc, x_next = self._collocation(s)
        resid, lincon = self._residual_and_constraints(s)
        slack_cost = st.slack_weight * ca.sum1(s.u[self.dims.na :])
        z, Kv = ca.vertcat(s.xt, s.u), ca.vec(s.K)
        args, names = [s.xt, s.u, Kv, s.r], ["xt", "u", "K", "r"]
        stage = ca.Function(
            "mpc_stage_problem",
            args,
            [colloc, x_next, resid, lincon, slack_cost],
            names,
            list(STAGE_OUTPUTS),
        )
        Jr = ca.jacobian(resid, z)
        outputs = [
            colloc,
            ca.jacobian(colloc, Kv),
            ca.jacobian(colloc, z),
            x_next,
            ca.jacobian(x_next, Kv),
            ca.jacobian(x_next, z),
            lincon,
            ca.jacobian(lincon, z),
            ca.mtimes(Jr.T, Jr),
            ca.mtimes(Jr.T, resid) + ca.jacobian(slack_cost, z).T,
        ]
        opts: dict = {"cse": True}
        if st.jit:
            opts.update(
                {
                    "jit": True,
                    "compiler": "shell",
                    "jit_options": {"flags": ["-O2"], "verbose": False},
                }
            )
        linearisation = ca.Function(
            "mpc_stage",
            args,
            [ca.densify(o) for o in outputs],
            names,
            list(LINEARISATION_OUTPUTS),
            opts,
        )
        return stage, linearisation

    def _terminal_cost(self) -> np.ndarray:
        """P on the truck, filter (and actuator force) states from the LQR Riccati solution."""
        dm, S = self.dims, np.asarray(self.design.S)
        n = dm.nx + dm.nf
        if S.shape != (n, n) or self.design.plant.n_actuator != dm.nf:
            raise ValueError(
                f"the LQR design has {S.shape[0]} states ({self.design.plant.n_actuator} "
                f"actuator forces), the prediction model {n} (truck, W_k filter and "
                f"{dm.nf} actuator forces, no road states)"
            )
        # the design's order is truck, actuator forces, filter; x̃'s is truck, filter,
        # previous command, forces
        nt = 2 * dm.nq
        where = np.r_[np.arange(nt), dm.nx + dm.na + np.arange(dm.nf), nt + np.arange(dm.nw)]
        P = np.zeros((dm.nxt, dm.nxt))
        # the Riccati solution prices the integral of the cost; the stage cost is a
        # sum over samples, so the cost-to-go in those units is S / h
        P[np.ix_(where, where)] = (S + S.T) / (2 * self.sample_time)
        return P

    def _terminal_reference(self) -> np.ndarray:
        """T (nxt × 2): the stage state the truck rests at on a road raised by (u_rear,
        u_front) and held, x̃ = T (u_rear, u_front) — what the terminal cost prices the
        last state against, so that a road raised by a constant (a preview sensor's
        offset) asks for no force: x̃_ss = −A⁻¹E d at rest, no force, filter at rest."""
        x, a, r = ca.SX.sym("x", self.dims.nx), ca.SX.sym("a", self.dims.na), ca.SX.sym("r", 4)
        dx, _ = self._nonlinear_rhs(x, a, r)
        jac = ca.Function("mpc_rest_jacobians", [x, a, r], [ca.jacobian(dx, x), ca.jacobian(dx, r)])
        A, E = (
            np.asarray(M) for M in jac(np.zeros(self.dims.nx), np.zeros(self.dims.na), np.zeros(4))
        )
        T = np.zeros((self.dims.nxt, 2))
        T[: self.dims.nx] = -np.linalg.solve(A, E[:, :2])
        return T

    def terminal_state(self, road: np.ndarray) -> np.ndarray:
        """The terminal cost's reference x̃ for road parameters ``road`` (their last heights)."""
        return self.terminal_reference @ np.asarray(road)[:2, -1]

    # ------------------------------------------------------------------ #
    # parameters and states
    # ------------------------------------------------------------------ #
    def road_parameters(
        self, road_knowledge: RoadKnowledge | None, t: float, preview: bool = True
    ) -> np.ndarray:
        """The road parameters r of every stage for a solve at time ``t``.

        Parameters
        ----------
        road_knowledge : RoadKnowledge or None
            What the controller knows of the road (its only source); None is a
            flat road.
        t : float
            Time of the solve (s), the start of stage 0.
        preview : bool
            Use the road ahead at every stage's start and collocation points;
            without it the present road heights are held, flat (zero rates).

        Returns
        -------
        ndarray, shape (4, horizon · (degree + 1))
            Road inputs (u_rear, u_front, u̇_rear, u̇_front), stage by stage.
        """
        dm, h = self.dims, self.sample_time
        if road_knowledge is not None and not isinstance(road_knowledge, RoadKnowledge):
            raise TypeError(
                "road_knowledge must be a RoadKnowledge or None, "
                f"got {type(road_knowledge).__name__}"
            )
        if preview:
            if road_knowledge is None:
                raise ValueError("preview needs road_knowledge (a RoadKnowledge), got None")
            times = (t + h * (np.arange(dm.N)[:, None] + self.tau[None, :])).ravel()
            return self._checked_road(road_knowledge.wheel_inputs(times), times.size).T
        now = (
            np.zeros(4)
            if road_knowledge is None
            else self._checked_road(road_knowledge.wheel_inputs(np.array([t])), 1)[0]
        )
        now = np.r_[now[:2], 0.0, 0.0]  # the present road, held flat
        return np.tile(now[:, None], (1, dm.N * (dm.d + 1)))

    @staticmethod
    def _checked_road(values, n: int) -> np.ndarray:
        """Road inputs from a road knowledge as an (n, 4) finite array, or a RuntimeError."""
        r = np.asarray(values, dtype=float)
        if r.shape != (n, 4) or not np.all(np.isfinite(r)):
            raise RuntimeError(
                f"road knowledge gave road inputs of shape {r.shape}, expected ({n}, 4) finite"
            )
        return r

    def stage_state(
        self,
        x_truck: np.ndarray,
        filter_state: np.ndarray,
        previous_force: np.ndarray,
        actuator_force: np.ndarray | None = None,
    ) -> np.ndarray:
        """The stage state x̃ from the truck state, the W_k filter state, the last
        command (N) and, with an actuator lag, the actuator forces (N) at the stage start."""
        fs = self.settings.weights.force_scale
        parts = [
            np.asarray(x_truck, dtype=float),
            np.asarray(filter_state, dtype=float),
            np.asarray(previous_force, dtype=float) / fs,
        ]
        if self.dims.nf:
            if actuator_force is None:
                raise ValueError("actuator_force is needed: the prediction has an actuator lag")
            parts.append(np.asarray(actuator_force, dtype=float) / fs)
        return np.concatenate(parts)
