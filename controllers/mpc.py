"""Nonlinear model predictive control on the full nonlinear truck, with road preview.

Prediction model
    The state-space form of the nonlinear truck (p10 and λ eliminated, from
    the same symbolic model as the plant), augmented with the ISO 2631-1 W_k
    filter on the seat acceleration and with the previous actuator force.  The
    ODE is the plant's nonlinear model exactly, with no algebraic constraint
    to drift from and the fewest unknowns; a DAE form would add 13 algebraic
    unknowns per collocation point for no gain in fidelity.
Transcription
    Direct collocation (Radau IIA, ``degree`` points per sample) over
    ``horizon`` samples; the road inputs at every collocation point are
    per-stage parameters taken from the road object the plant sees (preview),
    or the present road held (no preview).
Cost and constraints
    Gauss–Newton least squares on W_k-weighted seat and cabin acceleration,
    dynamic tyre loads, travel, force and force rate; a terminal cost from
    the LQR Riccati solution; hard bounds on force and force rate, soft
    bounds (slacks with an exact L1 penalty) on suspension travel.
Solution
    Each sample one Gauss–Newton SQP step (real-time iteration) or SQP steps
    to convergence, warm-started from the shifted previous solution, with a
    structure-exploiting QP solver (HPIPM's Riccati interior point by
    default).  The stage linearisation is one CasADi function, mapped over
    the horizon, optionally compiled to C (``jit``).
Failure handling
    A failed or late solve applies the shifted previous plan; when that plan
    is used up, the LQR takes over until a solve succeeds.  Every such step
    is recorded in ``events``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension import TruckModel
from suspension.linear import state_names
from suspension.ride import ISO2631Weighting
from suspension.signals import signal_function

from .base import Controller
from .lqr import LQR, RideWeights, lqr_solution


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, weights, limits and solver choices of the MPC.

    Weights act on normalised signals as in :class:`controllers.lqr.RideWeights`
    (seat and cabin acceleration per m/s², tyre load per static load, travel
    per ``travel_limit``, force and force change per ``force_scale``).
    """

    horizon: int = 25                 # samples (0.5 s at 50 Hz)
    degree: int = 2                   # collocation points per sample
    comfort: float = 10.0
    cabin: float = 0.5
    road_holding: float = 1.0
    travel: float = 1.0
    effort: float = 0.1
    rate: float = 0.01
    force_limit: float = 30e3         # N, hard (the runner's default saturation)
    rate_limit: float = 1.5e6         # N/s, hard
    travel_limit: float = 0.1         # m, soft
    slack_weight: float = 1e3         # exact L1 penalty on travel beyond the limit
    force_scale: float = 1e4
    qp_solver: str = "hpipm"          # or "osqp", "qrqp"
    mode: str = "rti"                 # or "converged"
    max_iter: int = 10                # SQP steps in converged mode
    tol: float = 1e-6                 # step size (scaled) that counts as converged
    jit: bool = False                 # compile the stage function to C
    time_budget: float | None = None  # s; a solve slower than this counts as failed

    def __post_init__(self):
        if not (isinstance(self.horizon, int) and self.horizon >= 2):
            raise ValueError(f"horizon must be an integer >= 2, got {self.horizon!r}")
        if self.degree not in (1, 2, 3, 4):
            raise ValueError(f"degree must be 1..4, got {self.degree!r}")
        for name in ("comfort", "cabin", "road_holding", "travel", "effort", "rate"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        for name in ("force_limit", "rate_limit", "travel_limit", "slack_weight", "force_scale"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.mode not in ("rti", "converged"):
            raise ValueError(f"mode must be 'rti' or 'converged', got {self.mode!r}")
        if self.qp_solver not in ("hpipm", "osqp", "qrqp"):
            raise ValueError(f"qp_solver must be 'hpipm', 'osqp' or 'qrqp', got "
                             f"{self.qp_solver!r}")


class MPC(Controller):
    """Nonlinear MPC of the truck's actuator forces (see the module docstring).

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
    solve_times : list of float
        Wall time of every solve (s).
    events : list of dict
        Samples where the plan was shifted or the LQR took over, with why.
    """

    name = "mpc"

    def __init__(self, model: TruckModel, road=None, settings: MPCSettings = MPCSettings(),
                 preview: bool = True, sample_time: float = 0.02) -> None:
        super().__init__(model, state_names(model) + ["seat_acc"], sample_time)
        self.road = road
        self.settings = settings
        self.preview = bool(preview) and road is not None
        self.name = "mpc" if self.preview else "mpc-no-preview"
        # fallback and terminal cost: the LQR on the same W_k-augmented model
        lqr_weights = RideWeights(comfort=settings.comfort, road_holding=settings.road_holding,
                                  travel=settings.travel, effort=max(settings.effort, 1e-3),
                                  travel_scale=settings.travel_limit,
                                  force_scale=settings.force_scale)
        self.fallback = LQR(model, lqr_weights, sample_time)
        self._build()
        self.reset()

    # ------------------------------------------------------------------ #
    # transcription
    # ------------------------------------------------------------------ #
    def _build(self) -> None:
        m, st = self.model, self.settings
        n_a, d, N, h = m.n_a, st.degree, st.horizon, self.sample_time
        keep = list(m.state_space_indices)
        nq = len(keep)
        Wk = ISO2631Weighting("k", band_limiting=False).state_space()
        Aw, Bw, Cw, Dw = (np.asarray(M) for M in (Wk.A, Wk.B, Wk.C, Wk.D))
        nw = Aw.shape[0]
        nx = 2 * nq + nw                   # truck and filter: collocated
        nxt = nx + n_a                     # + previous force: the stage state
        nu = n_a + 2                       # force and two travel slacks
        self._dims = dict(nq=nq, nw=nw, nx=nx, nxt=nxt, nu=nu, N=N, d=d)
        fs = st.force_scale

        signals = signal_function(m, ["seat_acc", "cabin_acc", "tyre_force_rear",
                                      "tyre_force_front", "x13", "x23"])
        x = ca.SX.sym("x", nx)
        a_s = ca.SX.sym("a", n_a)  # scaled force a / force_scale

        def dynamics(xc, a_scaled, road):
            q, qd, xw = xc[:nq], xc[nq:2 * nq], xc[2 * nq:]
            a = a_scaled * fs
            p, v = m.full_coordinates(q, qd)
            y = signals(p, v, road, a)
            dx = ca.vertcat(m.state_space_rhs(q, qd, road, a), ca.mtimes(Aw, xw) + Bw @ y[:1])
            return dx, y

        tau = ca.collocation_points(d, "radau")
        self._tau = np.r_[0.0, np.array(tau)]  # stage start and collocation points, in samples
        C, D, _ = (np.array(M) for M in ca.collocation_coeff(tau))
        D = D.ravel()
        xt = ca.SX.sym("xt", nxt)      # stage state: truck, filter, previous force
        u = ca.SX.sym("u", nu)         # stage input: force (scaled), two travel slacks
        K = ca.SX.sym("K", nx, d)      # collocation states (lifted: Newton-updated)
        r = ca.SX.sym("r", 4, d + 1)   # road at the stage start and the collocation points
        xk, a_prev = xt[:nx], xt[nx:]
        ak, slack = u[:n_a], u[n_a:]
        Z = ca.horzcat(xk, K)
        colloc = []
        for j in range(d):
            dx, _ = dynamics(K[:, j], ak, r[:, j + 1])
            colloc.append(ca.mtimes(Z, C[:, j]) - h * dx)
        colloc = ca.vertcat(*colloc)
        x_next = ca.vertcat(ca.mtimes(Z, D), ak)
        _, y = dynamics(xk, ak, r[:, 0])
        rest = m.equilibrium.rest_forces
        L = st.travel_limit
        wk_seat = ca.mtimes(Cw, xk[2 * nq:]) + Dw @ y[:1]
        resid = ca.vertcat(np.sqrt(st.comfort) * wk_seat,
                           np.sqrt(st.cabin) * y[1],
                           np.sqrt(st.road_holding) * y[2] / -rest["10"],
                           np.sqrt(st.road_holding) * y[3] / -rest["20"],
                           np.sqrt(st.travel) * y[4:6] / L,
                           np.sqrt(st.effort) * ak,
                           np.sqrt(st.rate) * (ak - a_prev) / (h * st.rate_limit / fs))
        travel = y[4:6]
        lincon = ca.vertcat(travel / L - slack, -travel / L - slack,   # ≤ 1
                            (ak - a_prev) * fs / (h * st.rate_limit))   # in [−1, 1]
        zs = ca.vertcat(xt, u)
        Kv = ca.vec(K)
        # the problem itself, for other transcriptions of the same OCP (benchmarks)
        self.problem = {
            "stage": ca.Function("mpc_stage_problem", [xt, u, Kv, r],
                                 [colloc, x_next, resid, lincon, st.slack_weight * ca.sum1(slack)],
                                 ["xt", "u", "K", "r"],
                                 ["colloc", "x_next", "residual", "lincon", "slack_cost"]),
            "dynamics": ca.Function("mpc_dynamics", [x, a_s, r[:, 0]],
                                    list(dynamics(x, a_s, r[:, 0]))[:1]),
        }
        Jr = ca.jacobian(resid, zs)
        outputs = [colloc, ca.jacobian(colloc, Kv), ca.jacobian(colloc, zs),
                   x_next, ca.jacobian(x_next, Kv), ca.jacobian(x_next, zs),
                   lincon, ca.jacobian(lincon, zs),
                   ca.mtimes(Jr.T, Jr), ca.mtimes(Jr.T, resid)
                   + ca.jacobian(st.slack_weight * ca.sum1(slack), zs).T]
        opts = {"cse": True}
        if st.jit:
            opts.update({"jit": True, "compiler": "shell",
                         "jit_options": {"flags": ["-O2"], "verbose": False}})
        self._stage = ca.Function("mpc_stage", [xt, u, Kv, r],
                                  [ca.densify(o) for o in outputs], opts)
        self._stage_map = _Buffered(self._stage.map(N))
        self._ng = lincon.shape[0]

        # terminal cost x_Nᵀ P x_N from the LQR Riccati solution (truck + filter states)
        _, S, _ = lqr_solution(self.fallback.design, self.fallback.weights)
        self._P = np.zeros((nxt, nxt))
        # the Riccati solution prices the integral of the cost; the stage cost is a
        # sum over samples, so the cost-to-go in those units is S / h
        self._P[:nx, :nx] = (np.asarray(S) + np.asarray(S).T) / (2 * h)

        # variable scaling for the QP (Jacobi, from the stage Hessian at rest), keeping
        # the −I of the dynamics rows: x = s_x ⊙ x', u = s_u ⊙ u'
        zero_r = np.zeros((4, d + 1))
        H0 = np.asarray(self._stage(np.zeros(nxt), np.zeros(nu), np.zeros(nx * d), zero_r)[8])
        diag = np.r_[np.diag(H0)[:nxt] + np.diag(self._P), np.diag(H0)[nxt:]]
        scale = np.where(diag > 1e-12, 1 / np.sqrt(np.maximum(diag, 1e-12)), 1.0)
        scale = np.clip(scale, 1e-4 * np.median(scale), 1e4 * np.median(scale))
        scale[nxt + n_a:] = 1.0  # slacks are already in units of the limit
        self._sx, self._su = scale[:nxt], scale[nxt:]

        # the OCP-structured QP: w = [x̃0 u0 x̃1 u1 … x̃N], rows [gap0 con0 gap1 con1 …]
        nz = nxt + nu
        self._nz = nz
        self._n_w = (N + 1) * nxt + N * nu
        self._n_g = N * (nxt + self._ng)
        self._H_pattern = _BlockPattern(self._n_w, self._n_w)
        self._A_pattern = _BlockPattern(self._n_g, self._n_w)
        for k in range(N):
            c0, r0 = k * nz, k * (nxt + self._ng)
            self._H_pattern.add(("H", k), c0, c0, nz, nz)
            self._A_pattern.add(("gap", k), r0, c0, nxt, nz)
            self._A_pattern.add(("I", k), r0, c0 + nz, nxt, nxt, diagonal=True)
            self._A_pattern.add(("con", k), r0 + nxt, c0, self._ng, nz)
        self._H_pattern.add(("P",), N * nz, N * nz, nxt, nxt)
        Hs, As = self._H_pattern.sparsity(), self._A_pattern.sparsity()
        lba, uba = [], []
        for k in range(N):
            lba += [np.zeros(nxt), -np.inf * np.ones(4), -np.ones(n_a)]
            uba += [np.zeros(nxt), np.ones(4), np.ones(n_a)]
        self._lba, self._uba = np.concatenate(lba), np.concatenate(uba)
        lbw, ubw = -np.inf * np.ones(self._n_w), np.inf * np.ones(self._n_w)
        amax = st.force_limit / fs
        for k in range(N):
            i = k * nz + nxt
            lbw[i:i + n_a], ubw[i:i + n_a] = -amax, amax
            lbw[i + n_a:i + nu], ubw[i + n_a:i + nu] = 0.0, np.inf
        self._lbw, self._ubw = lbw, ubw
        opts = {"error_on_fail": False}
        if st.qp_solver == "hpipm":
            opts.update({"N": N, "nx": [nxt] * (N + 1), "nu": [nu] * N + [0],
                         "ng": [self._ng] * N + [0],
                         "hpipm": {"iter_max": 50, "mode": "speed", "res_g_max": 1e-6,
                                   "res_b_max": 1e-6, "res_d_max": 1e-6, "res_m_max": 1e-6}})
        elif st.qp_solver == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7,
                                  "polish": True, "max_iter": 20000}})
        else:
            opts.update({"print_iter": False, "print_header": False})
        self._qp = ca.conic("mpc_qp_solver", st.qp_solver, {"h": Hs, "a": As}, opts)

    # ------------------------------------------------------------------ #
    # the controller
    # ------------------------------------------------------------------ #
    def reset(self) -> None:
        self.fallback.reset()
        self._W = np.zeros(self._n_w)
        self._K = np.zeros((self._dims["N"], self._dims["d"] * self._dims["nx"]))
        self._xw = np.zeros(self._dims["nw"])
        self._a = np.zeros(self.model.n_a)
        self._plan: list[np.ndarray] = []
        self.solve_times: list[float] = []
        self.iterations: list[int] = []
        self.events: list[dict] = []
        self._filter = self.fallback._filter
        self._started = False

    def _road_parameters(self, t: float) -> np.ndarray:
        dm = self._dims
        N, d, h = dm["N"], dm["d"], self.sample_time
        if self.preview:
            times = (t + h * (np.arange(N)[:, None] + self._tau[None, :])).ravel()
            return np.asarray(self.road.wheel_inputs(times)).T
        now = np.zeros(4) if self.road is None else np.asarray(self.road.wheel_inputs([t]))[0]
        now = np.r_[now[:2], 0.0, 0.0]  # the present road, held flat
        return np.tile(now[:, None], (1, N * (d + 1)))

    def _initial_guess(self, x0: np.ndarray) -> None:
        """Shift the previous solution by one sample (or fill it from x0)."""
        dm = self._dims
        nxt, nz, N, d = dm["nxt"], self._nz, dm["N"], dm["d"]
        xt = np.r_[x0, self._a / self.settings.force_scale]
        if self._started:
            # drop stage 0 and repeat the last stage
            self._W = np.r_[self._W[nz:], self._W[-nz:]]
            self._K = np.vstack([self._K[1:], self._K[-1:]])
        else:
            stage = np.r_[xt, np.zeros(dm["nu"])]
            self._W = np.r_[np.tile(stage, N), xt]
            self._K = np.tile(np.tile(x0, d), (N, 1))
        self._W[:nxt] = xt

    def _solve_qp(self, R: np.ndarray) -> int:
        """Gauss–Newton SQP steps on the lifted collocation problem; returns the count."""
        st, dm = self.settings, self._dims
        N, nxt, nz = dm["N"], dm["nxt"], self._nz
        iters = 1 if st.mode == "rti" else st.max_iter
        for it in range(iters):
            W = self._W
            Xs = np.column_stack([W[k * nz:k * nz + nxt] for k in range(N)])
            Us = np.column_stack([W[k * nz + nxt:(k + 1) * nz] for k in range(N)])
            c, cK, cz, xn, xK, xz, g, gz, Hs, gs = self._stage_map(Xs, Us, self._K.T, R)
            nc = c.shape[0]
            # eliminate the collocation states stage by stage: ΔK = k0 + S Δz
            M = cK.reshape(nc, N, nc).transpose(1, 0, 2)
            rhs = np.concatenate([c.T[:, :, None], cz.reshape(nc, N, nz).transpose(1, 0, 2)],
                                 axis=2)
            sol = -np.linalg.solve(M, rhs)
            k0, S = sol[:, :, 0], sol[:, :, 1:]
            XK = xK.reshape(nxt, N, nc).transpose(1, 0, 2)
            A_gap = xz.reshape(nxt, N, nz).transpose(1, 0, 2) + XK @ S
            x_next = np.column_stack([xn[:, k] + XK[k] @ k0[k] for k in range(N)])
            gap = x_next - np.column_stack([W[(k + 1) * nz:(k + 1) * nz + nxt]
                                            for k in range(N)])
            # scaled QP in w' with w = s ⊙ w' (rows of the dynamics divided by s_x)
            sx, sz = self._sx, np.r_[self._sx, self._su]
            blocks = {}
            for k in range(N):
                blocks[("H", k)] = sz[:, None] * Hs[:, k * nz:(k + 1) * nz] * sz[None, :]
                blocks[("gap", k)] = A_gap[k] * sz[None, :] / sx[:, None]
                blocks[("I", k)] = -np.ones(nxt)
                blocks[("con", k)] = gz[:, k * nz:(k + 1) * nz] * sz[None, :]
            blocks[("P",)] = sx[:, None] * self._P * sx[None, :]
            H = self._H_pattern.values(blocks)
            A = self._A_pattern.values(blocks)
            sw = np.r_[np.tile(sz, N), sx]
            grad = sw * np.r_[gs.T.ravel(), self._P @ W[N * nz:]]
            gap_scaled = gap / sx[:, None]
            gval = np.concatenate([np.r_[gap_scaled[:, k], g[:, k]] for k in range(N)])
            lbx, ubx = (self._lbw - W) / sw, (self._ubw - W) / sw
            lbx[:nxt] = ubx[:nxt] = 0.0  # the initial state is fixed
            # (a regular call: through the buffer interface HPIPM returned stale results)
            sol = self._qp(h=ca.DM(self._H_pattern.sparsity_, H), g=grad,
                           a=ca.DM(self._A_pattern.sparsity_, A), lba=self._lba - gval,
                           uba=self._uba - gval, lbx=lbx, ubx=ubx)
            stats = self._qp.stats()
            step = sw * np.array(sol["x"]).ravel()
            if not stats.get("success", False) or not np.all(np.isfinite(step)):
                raise RuntimeError(f"QP solver {st.qp_solver}: "
                                   f"{stats.get('return_status', 'failed')}")
            self._W = W + step
            dz = step[:N * nz].reshape(N, nz)
            self._K = self._K + k0 + np.einsum("kij,kj->ki", S, dz)
            if np.max(np.abs(step / sw)) < st.tol:
                return it + 1
        return iters

    def update(self, t, y):
        dm, n_a = self._dims, self.model.n_a
        x_truck = np.asarray(y[:2 * dm["nq"]], dtype=float)
        x0 = np.r_[x_truck, self._xw]
        self._initial_guess(x0)
        R = self._road_parameters(t)
        tic = time.perf_counter()
        reason = None
        try:
            iters = self._solve_qp(R)
        except RuntimeError as exc:
            reason, iters = str(exc), 0
        elapsed = time.perf_counter() - tic
        self.solve_times.append(elapsed)
        self.iterations.append(iters)
        budget = self.settings.time_budget
        if reason is None and budget is not None and elapsed > budget:
            reason = f"solve took {elapsed * 1e3:.1f} ms > budget {budget * 1e3:.1f} ms"
        nxt = dm["nxt"]
        fs = self.settings.force_scale
        if reason is None:
            nz = self._nz
            a = self._W[nxt:nxt + n_a] * fs
            self._plan = [self._W[k * nz + nxt:k * nz + nxt + n_a] * fs
                          for k in range(1, dm["N"])]
            self._started = True
        elif self._plan:
            a = self._plan.pop(0)
            self.events.append({"t": t, "action": "shifted plan", "reason": reason})
        else:
            a = self.fallback.update(t, np.r_[x_truck, y[2 * dm["nq"]]])
            self.events.append({"t": t, "action": "LQR fallback", "reason": reason})
            self._started = False
        a = np.clip(a, -self.settings.force_limit, self.settings.force_limit)
        # the W_k filter state advances with the measured seat acceleration
        Fw = self._filter
        self._xw = np.asarray(Fw.A) @ self._xw + np.asarray(Fw.B).ravel() * y[2 * dm["nq"]]
        self.fallback._xw = self._xw.copy()
        self._a = a
        return a

    def timing(self) -> dict[str, float]:
        """Median, 95th percentile and maximum solve time (s), and failures."""
        t = np.asarray(self.solve_times)
        if t.size == 0:
            return {"median": 0.0, "p95": 0.0, "max": 0.0, "solves": 0, "fallbacks": 0}
        return {"median": float(np.median(t)), "p95": float(np.percentile(t, 95)),
                "max": float(t.max()), "solves": int(t.size),
                "fallbacks": len(self.events)}


class _BlockPattern:
    """A sparse matrix assembled from dense (or diagonal) blocks with a fixed pattern.

    The QP solver is set up once for a sparsity pattern; every sample only
    the values change.  This keeps the map from each block's entries to the
    matrix's nonzeros (column-major, as CasADi stores them).
    """

    def __init__(self, n_rows: int, n_cols: int) -> None:
        self.shape = (n_rows, n_cols)
        self._blocks: dict = {}
        self._positions: dict = {}
        self._sparsity = None

    def add(self, key, row: int, col: int, n_rows: int, n_cols: int,
            diagonal: bool = False) -> None:
        self._blocks[key] = (row, col, n_rows, n_cols, diagonal)

    def sparsity(self) -> ca.Sparsity:
        rows, cols, owner = [], [], []
        for key, (r0, c0, nr, nc, diag) in self._blocks.items():
            if diag:
                i = np.arange(nr)
                rr, cc = r0 + i, c0 + i
            else:
                rr, cc = np.meshgrid(r0 + np.arange(nr), c0 + np.arange(nc), indexing="ij")
                rr, cc = rr.ravel(), cc.ravel()
            rows.append(rr)
            cols.append(cc)
            owner += [(key, k) for k in range(rr.size)]
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((rows, cols))  # column-major
        self._nnz = rows.size
        position = np.empty(rows.size, dtype=int)
        position[order] = np.arange(rows.size)
        start = 0
        for key, (r0, c0, nr, nc, diag) in self._blocks.items():
            n = nr if diag else nr * nc
            self._positions[key] = position[start:start + n]
            start += n
        self._sparsity = ca.Sparsity.triplet(self.shape[0], self.shape[1],
                                             rows[order].tolist(), cols[order].tolist())
        return self._sparsity

    @property
    def sparsity_(self) -> ca.Sparsity:
        return self._sparsity

    def values(self, blocks: dict) -> np.ndarray:
        """The nonzeros of the matrix with these block values (column-major)."""
        data = np.empty(self._nnz)
        for key, pos in self._positions.items():
            data[pos] = np.asarray(blocks[key]).ravel()
        return data


class _Buffered:
    """Evaluate a CasADi function through its buffer interface (no DM conversions).

    Inputs are copied into preallocated arrays; outputs come back as NumPy
    arrays reshaped column-major.  Inputs and outputs must be dense.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self._buf, self._trigger = fn.buffer()
        self._in = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._out = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._out):
            self._buf.set_res(i, memoryview(r))

    def _result(self, i: int) -> np.ndarray:
        return self._out[i].reshape(self.fn.sparsity_out(i).shape, order="F").copy()

    def __call__(self, *args) -> list[np.ndarray]:
        for i, a in enumerate(args):
            self._set(i, a)
        self._trigger()
        return [self._result(i) for i in range(len(self._out))]

    def _set(self, i: int, value) -> None:
        self._in[i][:] = np.asarray(value, dtype=float).ravel(order="F")
