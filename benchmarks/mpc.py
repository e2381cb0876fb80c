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

do-mpc's IPOPT takes seconds per step once the bump is in the horizon: its row
alone can run for many minutes.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from controllers import MPC, MPCSettings
from controllers.base import Controller
from scenarios.closed_loop import run_closed_loop
from scenarios.roads import make_road
from suspension import TruckModel


class OptiMPC(Controller):
    """The MPC's problem transcribed with ``casadi.Opti`` and solved by IPOPT to
    convergence every sample, warm-started from the previous solution."""

    name = "opti-ipopt"

    def __init__(self, mpc: MPC) -> None:
        super().__init__(mpc.model, mpc.measurements, mpc.sample_time)
        self.mpc = mpc
        dm, st = mpc._dims, mpc.settings
        N, d, nxt, nu, nx = dm["N"], dm["d"], dm["nxt"], dm["nu"], dm["nx"]
        n_a = mpc.model.n_a
        opti = ca.Opti()
        X, U, K = opti.variable(nxt, N + 1), opti.variable(nu, N), opti.variable(d * nx, N)
        self.R, self.x0 = opti.parameter(4, N * (d + 1)), opti.parameter(nxt)
        stage = mpc.problem["stage"]
        cost = 0
        amax = st.force_limit / st.force_scale
        for k in range(N):
            col, xn, res, con, sc = stage(X[:, k], U[:, k], K[:, k],
                                          self.R[:, k * (d + 1):(k + 1) * (d + 1)])
            opti.subject_to(col == 0)
            opti.subject_to(X[:, k + 1] == xn)
            opti.subject_to(con[:4] <= 1)
            opti.subject_to(opti.bounded(-1, con[4:], 1))
            opti.subject_to(opti.bounded(-amax, U[:n_a, k], amax))
            opti.subject_to(U[n_a:, k] >= 0)
            cost += ca.sumsqr(res) + sc
        opti.subject_to(X[:, 0] == self.x0)
        opti.minimize(cost + ca.bilin(ca.DM(mpc._P), X[:, N], X[:, N]))
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-6})
        self.opti, self.X, self.U, self.K = opti, X, U, K
        self.solve_times: list[float] = []
        self.reset()

    def reset(self):
        self.mpc.reset()
        self._guess = None
        self.solve_times = []

    def update(self, t, y):
        m = self.mpc
        nq = m._dims["nq"]
        x0 = np.r_[y[:2 * nq], m._xw, m._a / m.settings.force_scale]
        self.opti.set_value(self.x0, x0)
        self.opti.set_value(self.R, m._road_parameters(t))
        if self._guess is not None:
            self.opti.set_initial(self.opti.x, self._guess)
        tic = time.perf_counter()
        sol = self.opti.solve_limited() if hasattr(self.opti, "solve_limited") else self.opti.solve()
        self.solve_times.append(time.perf_counter() - tic)
        self._guess = sol.value(self.opti.x)
        a = np.atleast_1d(sol.value(self.U[:m.model.n_a, 0])) * m.settings.force_scale
        # the W_k filter state and the previous force advance as in the MPC
        Fw = m._filter
        m._xw = np.asarray(Fw.A) @ m._xw + np.asarray(Fw.B).ravel() * y[2 * nq]
        m._a = a
        return a

    def timing(self):
        t = np.asarray(self.solve_times)
        return {"median": float(np.median(t)), "p95": float(np.percentile(t, 95)),
                "max": float(t.max())}


class DoMPC(Controller):
    """The same problem set up in do-mpc (its own collocation and IPOPT)."""

    name = "do-mpc"

    def __init__(self, mpc: MPC) -> None:
        import do_mpc

        super().__init__(mpc.model, mpc.measurements, mpc.sample_time)
        self.mpc = mpc
        dm, st = mpc._dims, mpc.settings
        N, d, nx, n_a = dm["N"], dm["d"], dm["nx"], mpc.model.n_a
        model = do_mpc.model.Model("continuous")
        x = model.set_variable("_x", "x", shape=(nx, 1))
        a = model.set_variable("_u", "a", shape=(n_a, 1))
        r = model.set_variable("_tvp", "road", shape=(4, 1))
        model.set_rhs("x", mpc.problem["dynamics"](x, a, r))
        xt = ca.vertcat(x, a)  # previous force = this force: no rate term in lterm
        u = ca.vertcat(a, ca.DM.zeros(2))
        _, _, res, con, _ = mpc.problem["stage"](xt, u, ca.DM.zeros(d * nx), ca.repmat(r, 1, d + 1))
        lterm = ca.sumsqr(res[:-n_a])
        model.set_expression("lterm", lterm)
        model.set_expression("mterm", ca.bilin(ca.DM(mpc._P[:nx, :nx]), x, x))
        model.set_expression("travel_up", con[0:2])
        model.set_expression("travel_down", con[2:4])
        model.setup()
        ctl = do_mpc.controller.MPC(model)
        ctl.settings.n_horizon = N
        ctl.settings.t_step = mpc.sample_time
        ctl.settings.state_discretization = "collocation"
        ctl.settings.collocation_type = "radau"
        ctl.settings.collocation_deg = d
        ctl.settings.collocation_ni = 1
        ctl.settings.store_full_solution = False
        ctl.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                                    "ipopt.tol": 1e-6}
        ctl.set_objective(lterm=model.aux["lterm"], mterm=model.aux["mterm"])
        # force-rate penalty (do-mpc has no hard rate limit)
        ctl.set_rterm(a=st.rate * (st.force_scale / (mpc.sample_time * st.rate_limit)) ** 2)
        amax = st.force_limit / st.force_scale
        ctl.bounds["lower", "_u", "a"] = -amax * np.ones((n_a, 1))
        ctl.bounds["upper", "_u", "a"] = amax * np.ones((n_a, 1))
        ctl.set_nl_cons("travel_up", model.aux["travel_up"], ub=1.0, soft_constraint=True,
                        penalty_term_cons=st.slack_weight)
        ctl.set_nl_cons("travel_down", model.aux["travel_down"], ub=1.0, soft_constraint=True,
                        penalty_term_cons=st.slack_weight)
        tvp = ctl.get_tvp_template()
        self._t = 0.0

        def tvp_fun(t_now):
            R = mpc._road_parameters(self._t)
            for k in range(N + 1):
                tvp["_tvp", k, "road"] = R[:, min(k, N - 1) * (d + 1)]
            return tvp

        ctl.set_tvp_fun(tvp_fun)
        ctl.setup()
        self.ctl = ctl
        self.solve_times: list[float] = []
        self.reset()

    def reset(self):
        self.mpc.reset()
        self.solve_times = []
        self._first = True

    def update(self, t, y):
        m = self.mpc
        nq = m._dims["nq"]
        x0 = np.r_[y[:2 * nq], m._xw].reshape(-1, 1)
        self._t = t
        if self._first:
            self.ctl.x0 = x0
            self.ctl.set_initial_guess()
            self._first = False
        tic = time.perf_counter()
        a = np.asarray(self.ctl.make_step(x0)).ravel() * m.settings.force_scale
        self.solve_times.append(time.perf_counter() - tic)
        Fw = m._filter
        m._xw = np.asarray(Fw.A) @ m._xw + np.asarray(Fw.B).ravel() * y[2 * nq]
        m._a = a
        return a

    timing = OptiMPC.timing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="bump")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--t-end", type=float, default=2.5,
                        help="closed-loop duration for this toolkit's MPC (s)")
    parser.add_argument("--t-end-ipopt", type=float, default=0.3,
                        help="duration for the IPOPT-based rows, which are much slower (s)")
    parser.add_argument("--no-do-mpc", action="store_true", help="skip the do-mpc row")
    args = parser.parse_args()
    model = TruckModel()
    road = make_road(args.road, args.speed)
    ours = MPC(model, road)
    h = ours.sample_time
    print(f"{road.describe()}; horizon {ours.settings.horizon} × {h:g} s "
          f"({ours.settings.horizon * h:g} s), collocation degree {ours.settings.degree}")
    print(f"{'solver':<28}{'run s':>6}{'steps':>6}{'median ms':>10}{'p95 ms':>9}{'max ms':>9}"
          f"{'× ours':>8}{'real time ×':>12}{'a_w':>8}{'fallbacks':>10}", flush=True)
    rows = [("this toolkit (RTI, HPIPM)", lambda: ours, args.t_end),
            ("this toolkit (converged)",
             lambda: MPC(model, road, MPCSettings(mode="converged")), args.t_end),
            ("casadi.Opti + IPOPT", lambda: OptiMPC(MPC(model, road)), args.t_end_ipopt),
            ("do-mpc + IPOPT", lambda: DoMPC(MPC(model, road)), args.t_end_ipopt)]
    if args.no_do_mpc:
        rows = rows[:3]
    base = None
    for label, build, t_end in rows:
        try:
            controller = build()
        except ImportError:
            print(f"{label:<28}  skipped: do-mpc is not installed (pip install do-mpc)")
            continue
        run = run_closed_loop(model, road, controller, t_end, formulation="state-space")
        timing = controller.timing()
        base = base or timing["median"]
        print(f"{label:<28}{t_end:6.2g}{len(controller.solve_times):6d}"
              f"{timing['median'] * 1e3:10.2f}{timing['p95'] * 1e3:9.2f}"
              f"{timing['max'] * 1e3:9.2f}{timing['median'] / base:8.1f}"
              f"{t_end / run.wall_s:12.2f}{run.scorecard.a_w:8.4f}{len(run.events):10d}",
              flush=True)
    print("a_w compares only between rows of equal duration.")


if __name__ == "__main__":
    main()
