"""The toolkit's MPC problem transcribed for acados, and a step server over a pipe.

Run only in the acados environment (``/work/acados-venv``, see
``benchmarks/acados_peer.py``), with ``PYTHONPATH`` at the toolkit's root: the
model equations come from the toolkit's own symbolic code, built here on the
acados wheel's casadi (3.6.7; the toolkit's source builds the same functions on
it, to rounding).  ``benchmarks/acados_peer.py`` starts it; by hand::

    PYTHONPATH=/work/main /work/acados-venv/bin/python benchmarks/acados_side/peer_solver.py

The transcription (what :class:`controllers.mpc.ocp.OptimalControlProblem` poses):

* states x' = (x̃ / s_x, θ): the toolkit's stage state x̃ (truck, W_k filter,
  previous force / force_scale) in the toolkit's own QP scaling s_x, and a clock
  θ (θ̇ = 1/h, θ_k = k) that places the road inside a sample;
* controls u' = a / s_a, the forces / force_scale in the toolkit's scaling;
* dynamics: the toolkit's ``problem.dynamics`` (truck and W_k filter) with the
  road (u_rear, u_front, u̇_rear, u̇_front) interpolated in θ through the
  toolkit's road parameters at the stage start and its two Radau points (exact at
  the collocation points, where the integrator evaluates it); the previous force
  obeys ȧ_prev = 3 (a − a_prev) / h, whose 2-point Radau IIA step gives
  a_prev,k+1 = a_k exactly (the stability function (1 + z/3)/(1 − 2z/3 + z²/6)
  vanishes at z = −3): the toolkit's x̃ update as a continuous model;
* integrator: acados IRK, Gauss–Radau IIA, 2 stages, 1 step per sample: the
  toolkit's collocation; its Newton iterations converge the collocation states
  in every linearisation (the toolkit lifts them and takes one Newton step);
* cost: NONLINEAR_LS on the toolkit's residuals (``problem.stage``: W_k seat and
  cabin acceleration, tyre loads, travel, force, force rate; W = I / h, as acados
  multiplies each stage's cost, slack penalties included, by its time step h:
  ½‖r‖², Gauss–Newton Hessian), terminal LINEAR_LS ½ (x̃_N − x̃_ref)ᵀ P (x̃_N − x̃_ref)
  with the toolkit's P and x̃_ref (``terminal_state`` of the last road heights);
* constraints: forces within ±force_limit (bounds on u'), the force rate within
  ±1 per rate limit (linear C x' + D u'), the travel within ±travel_limit as a
  soft nonlinear constraint with L1 penalty ``slack_weight`` (/ h) on each side
  (the toolkit: one slack per travel for both sides, the same optimum);
* solver: SQP_RTI, Gauss–Newton, HPIPM in the toolkit's settings (mode SPEED,
  μ0 = 100, 50 iterations, residual tolerances 1e-6, cold started), the QP
  partially condensed (``--qp PARTIAL_CONDENSING_HPIPM``, condensed horizon
  ``--cond-n``) or fully condensed.

Protocol (binary, little-endian float64 on stdin/stdout): one JSON line in
(settings, the toolkit's P, x̃_ref map and scaling), ``ready <json>`` out; then
per step in: [n; x̃0 (nxt); R (4 · N (d + 1), column-major)].  n = 0: one RTI
step, answered with [a (na, N); the statistics :data:`STATS`]; n > 0: n SQP
iterations from a cold start on that problem (the converged solution, for a
check), answered with the forces of every stage (N × na), the RTI iterate left
as it was.  An empty read ends it.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import sys
import time
from pathlib import Path

import acados
import casadi as ca
import numpy as np


def _environment() -> None:
    """Point the acados template at the wheel's libraries, headers and t_renderer."""
    os.environ.setdefault("ACADOS_SOURCE_DIR", acados.DIR)
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", acados.TEMPLATE_DIR)
    os.environ.setdefault("TERA_PATH", acados.TERA_PATH)
    # libacados needs these and has no run path to find them: load them first
    for name in ("libqpOASES_e.so.3.1", "libblasfeo.so", "libhpipm.so"):
        ctypes.CDLL(os.path.join(acados.LIB_DIR, name), mode=ctypes.RTLD_GLOBAL)


_environment()
from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver  # noqa: E402

from controllers.mpc.ocp import OptimalControlProblem  # noqa: E402
from controllers.mpc.settings import MPCSettings  # noqa: E402
from suspension import TruckModel  # noqa: E402

#: Where the generated acados solvers are built (outside the repository).
BUILD_ROOT = Path(os.environ.get("ACADOS_PEER_BUILD", "/work/acados-venv/peer_build"))
#: Values returned per step after the forces.
STATS = (
    "prepare_s",
    "feedback_s",
    "prepare_cpu_s",
    "feedback_cpu_s",
    "time_tot",
    "time_lin",
    "time_sim",
    "time_qp",
    "time_qp_solver_call",
    "qp_iter",
    "status",
)


def _lagrange(tau: np.ndarray, s: ca.SX) -> list[ca.SX]:
    """The Lagrange basis polynomials through the points ``tau`` at ``s``."""
    basis = []
    for j, tj in enumerate(tau):
        b = 1
        for m, tm in enumerate(tau):
            if m != j:
                b = b * (s - tm) / (tj - tm)
        basis.append(b)
    return basis


class AcadosTranscription:
    """The toolkit's OCP as an acados OCP (see the module docstring)."""

    def __init__(self, config: dict) -> None:
        self.config = config
        settings = MPCSettings(
            time_budget=None, horizon=config["N"], degree=config["d"], tyre_contact_margin=None
        )
        h = float(config["sample_time"])
        self.problem = p = OptimalControlProblem(TruckModel(), settings, h)
        dm = self.dims = p.dims
        if dm.d != 2 or dm.nf:
            raise SystemExit(
                "the acados transcription supports degree 2 and no actuator lag "
                f"(got degree {dm.d}, {dm.nf} actuator force states)"
            )
        self.h, self.settings = h, settings
        # the toolkit's numbers, as the parent computed them (the same to rounding here)
        self.P = np.asarray(config["P"], dtype=float)
        self.T = np.asarray(config["T"], dtype=float)
        self.sx = np.asarray(config["sx"], dtype=float)
        self.sa = np.asarray(config["su"], dtype=float)[: dm.na]
        self.checks = {
            "P_rel_diff": float(np.max(np.abs(self.P - p.terminal_cost)) / np.max(np.abs(self.P))),
            "T_rel_diff": float(
                np.max(np.abs(self.T - p.terminal_reference)) / np.max(np.abs(self.T))
            ),
            "casadi": ca.__version__,
        }
        self.nx = dm.nxt + 1  # x̃ and the clock
        self.n_p = 4 * (dm.d + 1) + 1  # the stage's road parameters and its index

    def model(self) -> AcadosModel:
        p, dm, h = self.problem, self.dims, self.h
        nxt, na, nx_c = dm.nxt, dm.na, dm.nx
        xs, us = ca.SX.sym("xs", self.nx), ca.SX.sym("us", na)
        par = ca.SX.sym("p", self.n_p)
        xt = xs[:nxt] * ca.DM(self.sx)
        a = us * ca.DM(self.sa)
        theta = xs[nxt]
        roads = ca.reshape(par[: 4 * (dm.d + 1)], 4, dm.d + 1)  # column j at tau[j]
        stage_index = par[-1]
        basis = _lagrange(p.tau, theta - stage_index)
        road = sum(roads[:, j] * basis[j] for j in range(dm.d + 1))
        xdot_truck = p.dynamics(xt[:nx_c], a, road)
        a_prev = xt[nx_c : nx_c + na]
        xdot = ca.vertcat(xdot_truck, 3.0 * (a - a_prev) / h) / ca.DM(self.sx)
        xdot = ca.vertcat(xdot, 1.0 / h)
        # the residuals and linear constraints of the stage start, from the toolkit
        u_full = ca.vertcat(a, ca.DM.zeros(dm.nu - na))
        _, _, resid, lincon, _ = p.stage(xt, u_full, ca.DM.zeros(dm.nK), roads)
        model = AcadosModel()
        model.name = "truck_mpc_peer"
        model.x, model.u, model.p = xs, us, par
        xdot_sym = ca.SX.sym("xdot", self.nx)
        model.xdot = xdot_sym
        model.f_expl_expr = xdot
        model.f_impl_expr = xdot_sym - xdot
        model.cost_y_expr = resid
        model.con_h_expr = lincon[:2]  # travel / travel_limit (the slack is acados's)
        self._rate = lincon[4 : 4 + na]
        self._xs, self._us = xs, us
        return model

    def ocp(self, qp_solver: str, cond_n: int, newton_iter: int, integrator: str) -> AcadosOcp:
        dm, st = self.dims, self.settings
        ocp = AcadosOcp()
        ocp.model = model = self.model()
        N = dm.N
        ocp.dims.N = N
        ny = model.cost_y_expr.shape[0]
        ocp.cost.cost_type = "NONLINEAR_LS"
        # acados multiplies each stage's cost (slack penalties included) by its time
        # step, as for a Lagrange term; the toolkit's is a sum: divide by h
        ocp.cost.W = np.eye(ny) / self.h
        ocp.cost.yref = np.zeros(ny)
        ocp.cost.cost_type_e = "LINEAR_LS"
        Vx_e = np.zeros((dm.nxt, self.nx))
        Vx_e[:, : dm.nxt] = np.eye(dm.nxt)
        ocp.cost.Vx_e = Vx_e
        ocp.cost.W_e = self.sx[:, None] * self.P * self.sx[None, :]
        ocp.cost.yref_e = np.zeros(dm.nxt)
        amax = st.force_limit / st.weights.force_scale
        ocp.constraints.idxbu = np.arange(dm.na)
        ocp.constraints.lbu = -amax / self.sa
        ocp.constraints.ubu = amax / self.sa
        # the force rate: linear in (x', u')
        rate = ca.Function("rate", [self._xs, self._us], [self._rate])
        C = np.array(ca.evalf(ca.jacobian(self._rate, self._xs)))
        D = np.array(ca.evalf(ca.jacobian(self._rate, self._us)))
        x_test, u_test = np.random.default_rng(1).normal(size=(2, max(self.nx, dm.na)))
        linear = C @ x_test[: self.nx] + D @ u_test[: dm.na]
        assert np.allclose(np.array(rate(x_test[: self.nx], u_test[: dm.na])).ravel(), linear)
        ocp.constraints.C, ocp.constraints.D = C, D
        ocp.constraints.lg, ocp.constraints.ug = -np.ones(dm.na), np.ones(dm.na)
        ocp.constraints.lh, ocp.constraints.uh = -np.ones(2), np.ones(2)
        ocp.constraints.idxsh = np.arange(2)
        ocp.cost.zl = ocp.cost.zu = st.slack_weight / self.h * np.ones(2)
        ocp.cost.Zl = ocp.cost.Zu = np.zeros(2)
        ocp.constraints.x0 = np.zeros(self.nx)
        ocp.parameter_values = np.zeros(self.n_p)
        so = ocp.solver_options
        so.tf = N * self.h
        so.nlp_solver_type = "SQP_RTI"
        so.hessian_approx = "GAUSS_NEWTON"
        so.integrator_type = integrator
        so.collocation_type = "GAUSS_RADAU_IIA"
        so.sim_method_num_stages = dm.d
        so.sim_method_num_steps = 1
        so.sim_method_newton_iter = newton_iter
        so.qp_solver = qp_solver
        if qp_solver.startswith("PARTIAL"):
            so.qp_solver_cond_N = cond_n
        so.hpipm_mode = "SPEED"
        so.qp_solver_iter_max = 50
        so.qp_solver_warm_start = 0
        so.qp_solver_tol_stat = so.qp_solver_tol_eq = 1e-6
        so.qp_solver_tol_ineq = so.qp_solver_tol_comp = 1e-6
        so.print_level = 0
        # the tag changes with the transcription's source and its inputs
        source = Path(__file__).read_text()
        key = json.dumps(
            [
                source,
                qp_solver,
                cond_n,
                newton_iter,
                integrator,
                self.config["sx"],
                self.config["P"],
            ]
        )
        tag = hashlib.sha1(key.encode()).hexdigest()[:12]
        ocp.code_export_directory = str(BUILD_ROOT / f"code_{tag}")
        self._json = str(BUILD_ROOT / f"ocp_{tag}.json")
        return ocp

    def solver(
        self, qp_solver: str, cond_n: int, newton_iter: int, integrator: str = "IRK"
    ) -> AcadosOcpSolver:
        BUILD_ROOT.mkdir(parents=True, exist_ok=True)
        ocp = self.ocp(qp_solver, cond_n, newton_iter, integrator)
        cwd = os.getcwd()
        os.chdir(BUILD_ROOT)  # the template writes a few files beside the JSON
        try:
            tic = time.perf_counter()
            # generated and built once per transcription (the tag), then loaded
            built = any(Path(ocp.code_export_directory).glob("libacados_ocp_solver_*.so"))
            with _stdout_to_stderr():
                solver = AcadosOcpSolver(
                    ocp, json_file=self._json, build=not built, generate=not built, verbose=False
                )
            self.cached = built
            self.build_s = time.perf_counter() - tic
        finally:
            os.chdir(cwd)
        solver.options_set("qp_mu0", 100.0)
        return solver


class _stdout_to_stderr:
    """Send what the acados template prints to stderr: stdout is the protocol's."""

    def __enter__(self):
        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(2, 1)

    def __exit__(self, *exc):
        sys.stdout.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)


class PeerController:
    """acados's RTI on the toolkit's problem, warm started as the toolkit warm starts."""

    def __init__(self, tr: AcadosTranscription, solver: AcadosOcpSolver, predicted_x0: bool):
        self.tr, self.solver, self.predicted_x0 = tr, solver, predicted_x0
        self.started = False

    def _parameters(self, R: np.ndarray) -> None:
        dm, s = self.tr.dims, self.solver
        w = dm.d + 1
        for k in range(dm.N):
            s.set(k, "p", np.r_[R[:, k * w : (k + 1) * w].ravel(order="F"), float(k)])
        s.set(dm.N, "p", np.r_[R[:, -w:].ravel(order="F"), float(dm.N)])
        x_ref = self.tr.T @ R[:2, -1]
        s.set(dm.N, "yref", x_ref / self.tr.sx)

    def _warm_start(self, x0: np.ndarray) -> None:
        """Shift the last solution by one stage (the toolkit's: the last stage repeated)."""
        dm, s = self.tr.dims, self.solver
        N = dm.N
        if self.started:
            xs = [s.get(k, "x") for k in range(N + 1)]
            us = [s.get(k, "u") for k in range(N)]
            xs = xs[1:] + [xs[-1]]
            us = us[1:] + [us[-1]]
        else:
            xs, us = [x0.copy() for _ in range(N + 1)], [np.zeros(dm.na) for _ in range(N)]
        for k in range(N + 1):
            x = xs[k].copy()
            x[-1] = float(k)  # the clock
            s.set(k, "x", x)
            if k < N:
                s.set(k, "u", us[k])

    def step(self, xt0: np.ndarray, R: np.ndarray) -> np.ndarray:
        tr, s = self.tr, self.solver
        x0 = np.r_[xt0 / tr.sx, 0.0]
        self._parameters(R)
        self._warm_start(x0)
        if not self.predicted_x0:
            s.set(0, "x", x0)  # linearise at the measurement, as the toolkit does
        s.options_set("rti_phase", 1)
        cpu, tic = time.thread_time(), time.perf_counter()
        s.solve()
        prepare = time.perf_counter() - tic
        prepare_cpu = time.thread_time() - cpu
        stats_prep = [_scalar(s.get_stats(f)) for f in ("time_tot", "time_lin", "time_sim")]
        s.set(0, "lbx", x0)
        s.set(0, "ubx", x0)
        s.options_set("rti_phase", 2)
        cpu, tic = time.thread_time(), time.perf_counter()
        status = s.solve()
        feedback = time.perf_counter() - tic
        feedback_cpu = time.thread_time() - cpu
        time_tot = stats_prep[0] + _scalar(s.get_stats("time_tot"))
        time_qp = _scalar(s.get_stats("time_qp"))
        time_call = _scalar(s.get_stats("time_qp_solver_call"))
        qp_iter = _scalar(s.get_stats("qp_iter"))
        self.started = True
        a = s.get(0, "u") * tr.sa * tr.settings.weights.force_scale
        stats = [
            prepare,
            feedback,
            prepare_cpu,
            feedback_cpu,
            time_tot,
            stats_prep[1],
            stats_prep[2],
            time_qp,
            time_call,
        ]
        return np.r_[a, stats, qp_iter, float(status)]

    def converged(self, xt0: np.ndarray, R: np.ndarray, iterations: int) -> np.ndarray:
        """The forces of every stage (N × na, N) after ``iterations`` Gauss–Newton SQP
        steps from a cold start (the iterate at x̃0, no force): the converged solution of
        the OCP, for comparison with the toolkit's; the RTI iterate is put back after."""
        tr, s, N = self.tr, self.solver, self.tr.dims.N
        saved = [s.get(k, "x") for k in range(N + 1)], [s.get(k, "u") for k in range(N)]
        x0 = np.r_[xt0 / tr.sx, 0.0]
        self._parameters(R)
        started, self.started = self.started, False
        self._warm_start(x0)
        self.started = started
        s.set(0, "lbx", x0)
        s.set(0, "ubx", x0)
        s.options_set("rti_phase", 0)
        for _ in range(iterations):
            s.solve()
        plan = np.array([s.get(k, "u") for k in range(N)]) * tr.sa
        for k in range(N + 1):
            s.set(k, "x", saved[0][k])
            if k < N:
                s.set(k, "u", saved[1][k])
        return (plan * tr.settings.weights.force_scale).ravel()


def _scalar(value) -> float:
    """A statistic of acados's (a number or a one-element array) as a float."""
    return float(np.atleast_1d(np.asarray(value, dtype=float)).ravel()[-1])


def _read_exact(stream, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def main() -> None:
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    config = json.loads(stdin.readline())
    tr = AcadosTranscription(config)
    solver = tr.solver(
        config["qp_solver"], config["cond_n"], config["newton_iter"], config["integrator"]
    )
    peer = PeerController(tr, solver, config["predicted_x0"])
    dm = tr.dims
    n_in = 1 + dm.nxt + 4 * dm.N * (dm.d + 1)
    info = {
        **tr.checks,
        "build_s": tr.build_s,
        "cached": tr.cached,
        "stats": list(STATS),
        "nx": tr.nx,
    }
    stdout.write(("ready " + json.dumps(info) + "\n").encode())
    stdout.flush()
    while True:
        data = _read_exact(stdin, 8 * n_in)
        if data is None:
            break
        v = np.frombuffer(data, dtype="<f8")
        iterations, xt0 = int(v[0]), v[1 : 1 + dm.nxt].copy()
        R = v[1 + dm.nxt :].reshape(4, -1, order="F")
        out = peer.step(xt0, R) if iterations == 0 else peer.converged(xt0, R, iterations)
        stdout.write(np.asarray(out, dtype="<f8").tobytes())
        stdout.flush()


if __name__ == "__main__":
    main()
