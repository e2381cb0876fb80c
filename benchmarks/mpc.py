"""Benchmark: the toolkit's MPC against a plain Opti + IPOPT transcription and do-mpc.

All three solve the same optimal control problem every sample — the same
prediction model (the nonlinear state-space truck with the W_k filter),
horizon, sample time, collocation, cost and force limits — in closed loop on
the nonlinear truck over the same road, in one run.  Printed: per-step solve
time (median, 95th percentile, max), ratios against ours, the real-time
factor of the whole run and the W_k-weighted seat acceleration each reaches.

do-mpc is installed only for this benchmark (``pip install do-mpc``); without
it its row is skipped.  do-mpc has no hard force-rate limit; there the rate
is only penalised.

    python benchmarks/mpc.py [--road bump] [--t-end 2.5] [--t-end-ipopt 0.3] [--no-do-mpc]

The compiled rows build their C library once per machine (cached; see
:mod:`controllers.mpc.c_library`): a first run spends about 8 s on each; the
last lines say whether it was built or found in the cache.

do-mpc's IPOPT takes seconds per step once the bump is in the horizon: its row
alone can run for many minutes.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from controllers import MPC, ExactRoad, MPCSettings
from controllers.design.plant import ComfortFilter
from controllers.interface import Controller
from controllers.mpc import OptimalControlProblem
from scenarios.experiments.road_names import make_road
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel
from suspension.hardware.conditions import IDEAL


class _SameProblem(Controller):
    """A controller that solves ``mpc.problem`` by other means.

    It keeps what the MPC keeps besides its plan: the W_k filter state on the
    measured seat acceleration and the previous force, which with the truck
    state make the initial stage state, and it reads the road as the MPC does.
    """

    def __init__(self, mpc: MPC) -> None:
        super().__init__(mpc.model, mpc.measurements, mpc.sample_time)
        self.problem: OptimalControlProblem = mpc.problem
        self.settings = mpc.settings
        self.road, self.preview = mpc.road_knowledge, mpc.preview
        self.comfort_filter = ComfortFilter(self.sample_time)
        self._a = np.zeros(self.model.n_a)

    def reset_state(self) -> None:
        self.comfort_filter.reset()
        self._a = np.zeros(self.model.n_a)

    def _x_truck(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(y[: 2 * self.problem.dims.nq], dtype=float)

    def _road(self, t: float) -> np.ndarray:
        return self.problem.road_parameters(self.road, t, self.preview)

    def _applied(self, y: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Advance the filter and the previous force as the MPC does; returns ``a``."""
        self.comfort_filter.advance(y[2 * self.problem.dims.nq])
        self._a = a
        return a


class OptiMPC(_SameProblem):
    """The MPC's problem transcribed with ``casadi.Opti`` and solved by IPOPT to
    convergence every sample, warm-started from the previous solution."""

    name = "opti-ipopt"

    def __init__(self, mpc: MPC) -> None:
        super().__init__(mpc)
        p, st = self.problem, self.settings
        dm = p.dims
        N, d = dm.N, dm.d
        opti = ca.Opti()
        X, U, K = opti.variable(dm.nxt, N + 1), opti.variable(dm.nu, N), opti.variable(dm.nK, N)
        self.R, self.x0 = opti.parameter(4, N * (d + 1)), opti.parameter(dm.nxt)
        cost = 0
        amax = st.force_limit / st.weights.force_scale
        for k in range(N):
            col, xn, res, con, sc = p.stage(
                X[:, k], U[:, k], K[:, k], self.R[:, k * (d + 1) : (k + 1) * (d + 1)]
            )
            opti.subject_to(col == 0)
            opti.subject_to(X[:, k + 1] == xn)
            opti.subject_to(con[:4] <= 1)
            opti.subject_to(opti.bounded(-1, con[4:], 1))
            opti.subject_to(opti.bounded(-amax, U[: dm.na, k], amax))
            opti.subject_to(U[dm.na :, k] >= 0)
            cost += ca.sumsqr(res) + sc
        opti.subject_to(X[:, 0] == self.x0)
        opti.minimize(cost + ca.bilin(ca.DM(p.terminal_cost), X[:, N], X[:, N]))
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-6})
        self.opti, self.X, self.U, self.K = opti, X, U, K
        self.reset()

    def reset_state(self) -> None:
        super().reset_state()
        self._guess = None

    def update(self, t, y):
        x0 = self.problem.stage_state(self._x_truck(y), self.comfort_filter.state, self._a)
        self.opti.set_value(self.x0, x0)
        self.opti.set_value(self.R, self._road(t))
        if self._guess is not None:
            self.opti.set_initial(self.opti.x, self._guess)
        tic = time.perf_counter()
        sol = (
            self.opti.solve_limited() if hasattr(self.opti, "solve_limited") else self.opti.solve()
        )
        self.solve_times.append(time.perf_counter() - tic)
        self._guess = sol.value(self.opti.x)
        a = (
            np.atleast_1d(sol.value(self.U[: self.model.n_a, 0]))
            * self.settings.weights.force_scale
        )
        return self._applied(y, a)


class DoMPC(_SameProblem):
    """The same problem set up in do-mpc (its own collocation and IPOPT)."""

    name = "do-mpc"

    def __init__(self, mpc: MPC) -> None:
        import do_mpc

        super().__init__(mpc)
        st, dm = self.settings, self.problem.dims
        N, d, n_a = dm.N, dm.d, dm.na
        fs = st.weights.force_scale
        model = self._model(do_mpc)
        ctl = do_mpc.controller.MPC(model)
        ctl.settings.n_horizon = N
        ctl.settings.t_step = self.sample_time
        ctl.settings.state_discretization = "collocation"
        ctl.settings.collocation_type = "radau"
        ctl.settings.collocation_deg = d
        ctl.settings.collocation_ni = 1
        ctl.settings.store_full_solution = False
        ctl.settings.nlpsol_opts = {
            "ipopt.print_level": 0,
            "print_time": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-6,
        }
        ctl.set_objective(lterm=model.aux["lterm"], mterm=model.aux["mterm"])
        # force-rate penalty (do-mpc has no hard rate limit)
        ctl.set_rterm(a=st.weights.rate * (fs / (self.sample_time * st.rate_limit)) ** 2)
        amax = st.force_limit / fs
        ctl.bounds["lower", "_u", "a"] = -amax * np.ones((n_a, 1))
        ctl.bounds["upper", "_u", "a"] = amax * np.ones((n_a, 1))
        ctl.set_nl_cons(
            "travel_up",
            model.aux["travel_up"],
            ub=1.0,
            soft_constraint=True,
            penalty_term_cons=st.slack_weight,
        )
        ctl.set_nl_cons(
            "travel_down",
            model.aux["travel_down"],
            ub=1.0,
            soft_constraint=True,
            penalty_term_cons=st.slack_weight,
        )
        tvp = ctl.get_tvp_template()
        self._t = 0.0

        def tvp_fun(t_now):
            R = self._road(self._t)
            for k in range(N + 1):
                tvp["_tvp", k, "road"] = R[:, min(k, N - 1) * (d + 1)]
            return tvp

        ctl.set_tvp_fun(tvp_fun)
        ctl.setup()
        self.ctl = ctl
        self.reset()

    def _model(self, do_mpc):
        """The prediction model, stage cost and travel constraints as a do-mpc model."""
        p, dm = self.problem, self.problem.dims
        model = do_mpc.model.Model("continuous")
        x = model.set_variable("_x", "x", shape=(dm.nx, 1))
        a = model.set_variable("_u", "a", shape=(dm.na, 1))
        r = model.set_variable("_tvp", "road", shape=(4, 1))
        model.set_rhs("x", p.dynamics(x, a, r))
        xt = ca.vertcat(x, a)  # previous force = this force: no rate term in lterm
        u = ca.vertcat(a, ca.DM.zeros(2))
        _, _, res, con, _ = p.stage(xt, u, ca.DM.zeros(dm.nK), ca.repmat(r, 1, dm.d + 1))
        model.set_expression("lterm", ca.sumsqr(res[: -dm.na]))
        model.set_expression("mterm", ca.bilin(ca.DM(p.terminal_cost[: dm.nx, : dm.nx]), x, x))
        model.set_expression("travel_up", con[0:2])
        model.set_expression("travel_down", con[2:4])
        model.setup()
        return model

    def reset_state(self) -> None:
        super().reset_state()
        self._first = True

    def update(self, t, y):
        x0 = np.r_[self._x_truck(y), self.comfort_filter.state].reshape(-1, 1)
        self._t = t
        if self._first:
            self.ctl.x0 = x0
            self.ctl.set_initial_guess()
            self._first = False
        tic = time.perf_counter()
        a = np.asarray(self.ctl.make_step(x0)).ravel() * self.settings.weights.force_scale
        self.solve_times.append(time.perf_counter() - tic)
        return self._applied(y, a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="bump")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument(
        "--t-end", type=float, default=2.5, help="closed-loop duration for this toolkit's MPC (s)"
    )
    parser.add_argument(
        "--t-end-ipopt",
        type=float,
        default=0.3,
        help="duration for the IPOPT-based rows, which are much slower (s)",
    )
    parser.add_argument("--no-do-mpc", action="store_true", help="skip the do-mpc row")
    args = parser.parse_args()
    model = TruckModel()
    road = make_road(args.road, args.speed)
    # no deadline here: the rows compare solvers, not fallbacks under load
    ours = MPC(model, ExactRoad(road, model.wheelbase), MPCSettings(time_budget=None))
    h = ours.sample_time
    print(
        f"{road.describe()}; horizon {ours.settings.horizon} × {h:g} s "
        f"({ours.settings.horizon * h:g} s), collocation degree {ours.settings.degree}"
    )
    print(
        f"{'solver':<28}{'run s':>6}{'steps':>6}{'median ms':>10}{'p95 ms':>9}"
        f"{'p99 ms':>9}{'max ms':>9}"
        f"{'× ours':>8}{'real time ×':>12}{'a_w':>8}{'fallbacks':>10}",
        flush=True,
    )

    def mpc(**settings):
        """Our MPC with other settings, on the same road knowledge, without deadline."""
        return lambda: MPC(
            model, ExactRoad(road, model.wheelbase), MPCSettings(time_budget=None, **settings)
        )

    rows = [
        ("this toolkit (RTI, HPIPM)", lambda: ours, args.t_end),
        # compiled linearisation, elimination and QP assembly; the same interpreted HPIPM
        ("mixed RTI (C QP, HPIPM)", mpc(backend="mixed"), args.t_end),
        # the whole RTI step as compiled C, HPIPM's solve included: what make_controller uses
        ("compiled RTI (C, HPIPM)", mpc(backend="compiled"), args.t_end),
        ("this toolkit (converged)", mpc(mode="converged"), args.t_end),
        # the same problem object as ours: only its transcription and solver differ
        ("casadi.Opti + IPOPT", lambda: OptiMPC(ours), args.t_end_ipopt),
        ("do-mpc + IPOPT", lambda: DoMPC(ours), args.t_end_ipopt),
    ]
    if args.no_do_mpc:
        rows = rows[:-1]
    base, builds = None, []
    for label, build, t_end in rows:
        try:
            controller = build()
        except ImportError:
            print(f"{label:<28}  skipped: do-mpc is not installed (pip install do-mpc)")
            continue
        info = getattr(controller, "build_info", None)
        if info is not None:
            how = "from the cache" if info.cached else f"built in {info.build_s:.1f} s"
            builds.append(f"{label}: C library {how} ({info.path.name})")
        # a_w of the whole run (no lead-in skipped): the IPOPT rows are short
        run = run_closed_loop(
            model, road, controller, t_end, formulation="state-space", skip=0.0, conditions=IDEAL
        )
        timing = controller.timing()
        base = base or timing["median"]
        print(
            f"{label:<28}{t_end:6.2g}{len(controller.solve_times):6d}"
            f"{timing['median'] * 1e3:10.2f}{timing['p95'] * 1e3:9.2f}"
            f"{timing.get('p99', float('nan')) * 1e3:9.2f}"
            f"{timing['max'] * 1e3:9.2f}{timing['median'] / base:8.1f}"
            f"{t_end / run.wall_s:12.2f}{run.scorecard.a_w:8.4f}{len(run.events):10d}",
            flush=True,
        )
    print("a_w compares only between rows of equal duration.")
    print(*builds, sep="\n")


if __name__ == "__main__":
    main()
