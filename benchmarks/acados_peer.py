"""Benchmark: the toolkit's compiled RTI step against acados's SQP-RTI on the same OCP.

One closed loop on the nonlinear truck (``benchmarks/mpc.py``'s: bump road at
20 m/s, 2.5 s, ideal conditions, state-space plant, no deadline), driven by the
toolkit's compiled MPC (``backend="compiled"``).  At every sample acados solves
the same problem from the same stage state: the truck state, the W_k filter
state and the previous force the toolkit's solve starts from, with the same
road preview at every stage's start and Radau points.  acados keeps its own
iterate, warm started as the toolkit's is (shifted by one sample), so both are
real-time iterations on the same state sequence and their forces can be
compared step by step; the toolkit's forces act on the truck.

Each solver runs in its own process and is timed there; the plant runs in
this one.  acados runs in its own environment (its wheel vendors a casadi that
would replace the toolkit's): ``benchmarks/acados_side/peer_solver.py``, the
transcription, fed through a pipe.  The toolkit's MPC runs, unchanged, in
``benchmarks/acados_side/toolkit_server.py``, so that neither solver shares
its process with the plant.  Ours is timed as the compiled RTI step
(``MPC.sqp.solve``: one call of the generated C, HPIPM's solve included);
acados's as its preparation (``rti_phase`` 1: integration, sensitivities,
condensing) plus its feedback (``rti_phase`` 2: the initial state embedded,
the QP solve, the update), each timed around its ``solve()``.  Neither
includes the road preview, the warm start's copies or the pipes.

Printed: step times (median, p95, p99, max) of both by the wall clock, and by
the solving thread's CPU clock (on a loaded machine the wall time also counts
the waits for a core, which hit the longer uninterrupted call harder), acados's
feedback-phase median, what acados's time is made of, the largest force
difference relative to the run's largest force, and a check that the two
transcriptions are one OCP: that sample's problem solved to convergence by both.
``--json``: the last line is ``{"ours": {...}, "acados": {...},
"force_max_rel_diff": ...}`` (wall clock; ``--clock cpu`` for CPU times).

The forces differ only where the RTI iterate is far from converged (the bump
entering the horizon): the toolkit lifts the collocation states into its
iterate and takes one Newton step on them with the SQP step, acados's IRK
integrator converges them inside every linearisation.  Converged, both give the
same plan to about 4e-6; ``--replay-check`` replays the run's problems with the
toolkit's Python RTI both ways: lifted it gives our compiled forces (to about
1e-10), non-lifted acados's (to about 1e-6).

acados's QP: ``FULL_CONDENSING_HPIPM`` by default (two forces per stage, so 50
condensed variables: the dense interior point is cheap and the feedback phase
shortest); ``--qp PARTIAL_CONDENSING_HPIPM --cond-n 25`` is HPIPM's Riccati on
the uncondensed OCP, as the toolkit's.  By default acados linearises at the
measured state, as the toolkit does; ``--predicted-x0`` prepares at the
predicted one, before the measurement, as in real-time use (the feedback
phase is then the measurement-to-force time).  ``--breakdown`` times the
parts of our step in a second loop (the ``"mixed"`` backend's pieces).
``--ours-blasfeo haswell`` runs our compiled step on the acados wheel's
BLASFEO (X64_INTEL_HASWELL) instead of the casadi wheel's (TARGET_GENERIC),
through ``LD_LIBRARY_PATH``, the toolkit unchanged.

The acados environment (made by this script if missing; about a minute)::

    /root/.pyenv/versions/3.12.1/bin/python3.12 -m venv /work/acados-venv && \\
    /work/acados-venv/bin/pip install comma-deps-acados numpy==2.4.6 scipy==1.17.1 \\
        control==0.10.2 slycot==0.7.1 matplotlib tqdm threadpoolctl

(``comma-deps-acados``: libacados, HPIPM and BLASFEO built for
X64_INTEL_HASWELL, the acados template and t_renderer, and casadi 3.6.7 for
CPython 3.12; the rest are the toolkit's own imports, which build its symbolic
model there.)  The acados solver is generated and compiled once per
transcription (about 10–20 s), into ``/work/acados-venv/peer_build``.

    python benchmarks/acados_peer.py [--t-end 2.5] [--qp FULL_CONDENSING_HPIPM]
        [--cond-n 25] [--predicted-x0] [--ours-blasfeo haswell] [--repeat 1] [--breakdown]
        [--replay-check] [--dump run.npz] [--json [--clock cpu]]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from controllers import MPC, ExactRoad, MPCSettings
from controllers.mpc.ocp import OptimalControlProblem
from controllers.mpc.sqp_step import variable_scaling
from scenarios.experiments.road_names import make_road
from scenarios.loop.runner import run_closed_loop
from suspension import TruckModel, defaults
from suspension.hardware.conditions import IDEAL

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(os.environ.get("ACADOS_VENV", "/work/acados-venv"))
PYTHON312 = "/root/.pyenv/versions/3.12.1/bin/python3.12"
PACKAGES = [
    "comma-deps-acados",
    "numpy==2.4.6",
    "scipy==1.17.1",
    "control==0.10.2",
    "slycot==0.7.1",
    "matplotlib",
    "tqdm",
    "threadpoolctl",
]
ACADOS_SERVER = Path(__file__).resolve().parent / "acados_side" / "peer_solver.py"
TOOLKIT_SERVER = Path(__file__).resolve().parent / "acados_side" / "toolkit_server.py"


def haswell_library_path(python: Path) -> str:
    """``LD_LIBRARY_PATH`` under which the toolkit's compiled step and its HPIPM run on the
    acados wheel's BLASFEO (X64_INTEL_HASWELL) instead of the casadi wheel's
    (TARGET_GENERIC).

    The compiled library finds ``libblasfeo.so.0`` through its run path, which
    ``LD_LIBRARY_PATH`` precedes: a folder outside the repository holding that
    name, linked to the acados wheel's ``libblasfeo.so``.  Nothing of the
    toolkit changes; its forces change by rounding (about 1e-10 relative).
    """
    lib = subprocess.run(
        [str(python), "-c", "import acados; print(acados.LIB_DIR)"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    folder = VENV / "blasfeo_haswell"
    folder.mkdir(exist_ok=True)
    link = folder / "libblasfeo.so.0"
    if not link.exists():
        link.symlink_to(Path(lib) / "libblasfeo.so")
    path = os.environ.get("LD_LIBRARY_PATH", "")
    return str(folder) + (":" + path if path else "")


def ensure_venv() -> Path:
    """The acados environment's python, the environment made first if it is missing."""
    python = VENV / "bin" / "python"
    if python.exists():
        return python
    if not Path(PYTHON312).exists():
        raise SystemExit(
            f"no acados environment at {VENV} and no CPython 3.12 at {PYTHON312} to make one; "
            "make it with the command in this script's docstring"
        )
    print(f"making the acados environment at {VENV} (once) ...", file=sys.stderr, flush=True)
    subprocess.run([PYTHON312, "-m", "venv", str(VENV)], check=True)
    pip = [str(VENV / "bin" / "pip"), "install", "--quiet"]
    subprocess.run([*pip, *PACKAGES], check=True)
    return python


class StepServer:
    """A solver in a subprocess: one JSON line of settings, then float64 messages."""

    def __init__(self, what: str, command: list[str], config: dict, env: dict, verbose: bool):
        self.what = what
        self.proc = subprocess.Popen(
            command,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=None if verbose else subprocess.DEVNULL,
            env=env,
            cwd=str(ROOT),
        )
        self.proc.stdin.write((json.dumps(config) + "\n").encode())
        self.proc.stdin.flush()
        line = self.proc.stdout.readline().decode()
        if not line.startswith("ready "):
            self.proc.kill()
            raise SystemExit(
                f"the {what} step server did not start (run with --verbose to see why); "
                f"it said {line!r}"
            )
        self.info = json.loads(line[len("ready ") :])

    def call(self, v: np.ndarray, n_out: int) -> np.ndarray:
        self.proc.stdin.write(np.asarray(v, dtype="<f8").tobytes())
        self.proc.stdin.flush()
        data = self.proc.stdout.read(8 * n_out)
        if len(data) != 8 * n_out:
            raise RuntimeError(f"the {self.what} step server stopped (run with --verbose)")
        return np.frombuffer(data, dtype="<f8").copy()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class AcadosPeer(StepServer):
    """acados's RTI on the toolkit's OCP (``acados_side/peer_solver.py``, acados's venv)."""

    def __init__(self, python: Path, problem: OptimalControlProblem, args) -> None:
        sx, su = variable_scaling(problem)
        self.dims = dm = problem.dims
        config = {
            "N": dm.N,
            "d": dm.d,
            "sample_time": problem.sample_time,
            "P": problem.terminal_cost.tolist(),
            "T": problem.terminal_reference.tolist(),
            "sx": sx.tolist(),
            "su": su.tolist(),
            "qp_solver": args.qp,
            "cond_n": args.cond_n,
            "newton_iter": args.newton_iter,
            "integrator": args.integrator,
            "predicted_x0": args.predicted_x0,
        }
        env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
        super().__init__("acados", [str(python), str(ACADOS_SERVER)], config, env, args.verbose)
        self.n_out = dm.na + len(self.info["stats"])

    def _message(self, iterations: int, xt: np.ndarray, R: np.ndarray) -> np.ndarray:
        return np.r_[float(iterations), xt, np.asarray(R, dtype=float).ravel(order="F")]

    def step(self, xt: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """acados's RTI step from stage state ``xt``: (forces, statistics)."""
        out = self.call(self._message(0, xt, R), self.n_out)
        return out[: self.dims.na], out[self.dims.na :]

    def converged(self, xt: np.ndarray, R: np.ndarray, iterations: int = 50) -> np.ndarray:
        """acados's SQP to convergence from a cold start: the forces of every stage."""
        out = self.call(self._message(iterations, xt, R), self.dims.N * self.dims.na)
        return out.reshape(self.dims.N, self.dims.na)


class ToolkitPeer(StepServer):
    """The toolkit's compiled MPC (``acados_side/toolkit_server.py``, this venv)."""

    def __init__(self, problem: OptimalControlProblem, args, library_path: str | None) -> None:
        self.dims = problem.dims
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        if library_path:
            env["LD_LIBRARY_PATH"] = library_path
        config = {"road": args.road, "speed": args.speed}
        command = [sys.executable, str(TOOLKIT_SERVER)]
        super().__init__("toolkit", command, config, env, args.verbose)
        self.ny = int(self.info["ny"])

    def _message(self, kind: int, t: float = 0.0, y=None, forces=None) -> np.ndarray:
        y = np.zeros(self.ny) if y is None else np.asarray(y, dtype=float)
        forces = np.zeros(self.dims.na) if forces is None else np.asarray(forces, dtype=float)
        return np.r_[float(kind), t, y, forces]

    def update(self, t: float, y) -> dict:
        dm = self.dims
        n_r = 4 * dm.N * (dm.d + 1)
        out = self.call(self._message(0, t, y), dm.na + 4 + dm.nxt + n_r)
        a, (wall, cpu, took, events) = out[: dm.na], out[dm.na : dm.na + 4]
        xt = out[dm.na + 4 : dm.na + 4 + dm.nxt]
        R = out[dm.na + 4 + dm.nxt :].reshape(4, -1, order="F")
        return {
            "a": a,
            "wall": wall,
            "cpu": cpu,
            "update": took,
            "events": events,
            "xt": xt,
            "R": R,
        }

    def applied(self, forces) -> None:
        self.call(self._message(1, forces=forces), 1)

    def reset(self) -> None:
        self.call(self._message(2), 1)


class PairedMPC(MPC):
    """The closed loop's controller: the toolkit's MPC in its server, acados beside it.

    An MPC of the same settings (with the Python backend: nothing is solved here)
    for what the closed loop reads of its controller; every update goes to the
    toolkit's server, whose stage state and road preview then go to acados's.
    The toolkit's forces act on the truck.
    """

    def __init__(self, model, road_knowledge, settings, ours: ToolkitPeer, acados: AcadosPeer):
        self.ours, self.acados = None, None
        super().__init__(model, road_knowledge, settings.replace(backend="python"))
        self.ours, self.acados = ours, acados

    def reset_state(self) -> None:
        super().reset_state()
        self.records: list[dict] = []
        if self.ours is not None:
            self.ours.reset()

    def update(self, t, y):
        ours = self.ours.update(t, y)
        forces, stats = self.acados.step(ours["xt"], ours["R"])
        self.records.append({**ours, "acados_forces": forces, "acados_stats": stats})
        return ours["a"]

    def applied(self, forces) -> None:
        self.ours.applied(forces)


class BreakdownSQP:
    """The toolkit's ``"mixed"`` backend (the same QP assembly as compiled C, HPIPM through
    CasADi) with its parts timed (CPU) and HPIPM's iterations counted: what the
    compiled step's time is made of, which its one C call does not show."""

    def __init__(self, mixed) -> None:
        self.m = mixed
        self.settings, self.dims, self.info = mixed.settings, mixed.dims, mixed.info
        self.counts = mixed.counts
        self.assemble_s, self.qp_s, self.update_s, self.iterations = [], [], [], []
        self.kept: list[bool] = []

    def solve(self, it, R) -> int:
        from controllers.mpc.sqp_step import take_steps

        return take_steps(self.step, self.settings, it, R)

    def step(self, it, R) -> float:
        import casadi as ca

        from controllers.mpc.compiled_assembly import assembled
        from controllers.mpc.compiled_step import QP_INPUTS
        from controllers.mpc.stage_qp import pack, unpack

        m = self.m
        t0 = time.thread_time()
        v = ca.DM(pack(it, R, np.empty(m.assemble.nnz_in(0))))
        out = m.assemble.call([v])
        t1 = time.thread_time()
        kept = m.counts.equality
        x = m.solve_qp(*assembled(out))
        t2 = time.thread_time()
        # the whole QP's interior-point iterations; 0 where the QP without the
        # inequalities gave the step (one Riccati pass)
        whole = m.counts.equality == kept
        (nxt,) = m.update.call([v, x, *out[len(QP_INPUTS) : len(QP_INPUTS) + 2]])
        step = unpack(nxt.full().ravel(), it, "QP solver")
        t3 = time.thread_time()
        self.assemble_s.append(t1 - t0)
        self.qp_s.append(t2 - t1)
        self.update_s.append(t3 - t2)
        self.iterations.append(m.solvers.whole.stats().get("iter_count", np.nan) if whole else 0)
        self.kept.append(not whole)
        return step


def breakdown(args) -> dict:
    """One closed loop of the toolkit's mixed backend, its parts timed (see BreakdownSQP)."""
    model = TruckModel()
    road = make_road(args.road, args.speed)
    # no tyre-unloading bound: the acados transcription has the travel and rate bounds only
    settings = MPCSettings(time_budget=None, backend="mixed", tyre_contact_margin=None)
    mpc = MPC(model, ExactRoad(road, model.wheelbase), settings)
    if mpc.backend != "mixed":
        raise SystemExit(f"the toolkit's mixed backend is not available ({mpc.backend})")
    mpc.sqp = b = BreakdownSQP(mpc.sqp)
    run_closed_loop(
        model, road, mpc, args.t_end, formulation="state-space", skip=0.0, conditions=IDEAL
    )
    it = np.asarray(b.iterations, dtype=float)
    qp, kept = np.asarray(b.qp_s), np.asarray(b.kept)
    whole = it > 0
    return {
        "assembly_median_s": float(np.median(b.assemble_s)),
        "hpipm_median_s": float(np.median(qp)),
        "update_median_s": float(np.median(b.update_s)),
        "equality_share": float(np.mean(kept)),
        "equality_median_s": float(np.median(qp[kept])) if kept.any() else math.nan,
        "iterations_median": float(np.median(it[whole])) if whole.any() else math.nan,
        "iterations_max": float(np.max(it)),
        "hpipm_per_iteration_s": (
            float(np.median(qp[whole] / it[whole])) if whole.any() else math.nan
        ),
    }


def converged_check(acados: AcadosPeer, mpc: MPC, xt: np.ndarray, R: np.ndarray) -> float:
    """Both SQPs to convergence from a cold start on one sample's problem: the largest
    difference of their planned forces relative to the largest (the same OCP gives the
    same solution, whatever each RTI did on the way)."""
    from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate

    settings = mpc.settings.replace(mode="converged", max_iter=50, tol=1e-10, backend="python")
    problem = OptimalControlProblem(mpc.model, settings, mpc.sample_time, mpc.design)
    dm = problem.dims
    it = Iterate.zeros(dm)
    it.W = np.r_[np.tile(np.r_[xt, np.zeros(dm.nu)], dm.N), xt]
    it.K = np.tile(np.tile(xt[: dm.nx], dm.d), (dm.N, 1))
    GaussNewtonSQP(problem).solve(it, R)
    ours = it.forces(dm) * settings.weights.force_scale
    theirs = acados.converged(xt, R)
    return float(np.max(np.abs(theirs - ours)) / np.max(np.abs(ours)))


def replay(problem: OptimalControlProblem, problems: list, lifted: bool) -> np.ndarray:
    """The toolkit's Python RTI (``GaussNewtonSQP.step``) over a run's problems (stage
    state, road), warm started as the MPC warm starts; its forces, one row a sample.

    ``lifted``: as the toolkit (the collocation states are part of the iterate,
    moved by one Newton step with each SQP step).  Otherwise they are converged
    (Newton on the collocation equations) at the iterate before each step, as an
    integrator does inside each linearisation — acados's IRK, non-lifted.
    """
    from controllers.mpc.sqp_step import GaussNewtonSQP, Iterate

    dm = problem.dims
    N, nz, nxt = dm.N, dm.nz, dm.nxt
    sqp = GaussNewtonSQP(problem)
    it, forces = Iterate.zeros(dm), []
    for k, (xt, R) in enumerate(problems):
        if k:
            it.W = np.r_[it.W[nz:], it.W[-nz:]]
            it.K = np.vstack([it.K[1:], it.K[-1:]])
        else:
            it.W = np.r_[np.tile(np.r_[xt, np.zeros(dm.nu)], N), xt]
            it.K = np.tile(np.tile(xt[: dm.nx], dm.d), (N, 1))
        it.W[:nxt] = xt
        if not lifted:
            Xs = np.column_stack([it.W[j * nz : j * nz + nxt] for j in range(N)])
            Us = np.column_stack([it.W[j * nz + nxt : (j + 1) * nz] for j in range(N)])
            for _ in range(8):
                c, cK = problem.stage_map(Xs, Us, it.K.T, R)[:2]
                nc = c.shape[0]
                M = np.asarray(cK).reshape(nc, N, nc).transpose(1, 0, 2)
                it.K = it.K - np.linalg.solve(M, np.asarray(c).T[:, :, None])[:, :, 0]
        sqp.step(it, R)
        forces.append(it.W[nxt : nxt + dm.na] * problem.settings.weights.force_scale)
    return np.array(forces)


def _stats(t: np.ndarray) -> dict[str, float]:
    t = np.asarray(t, dtype=float)
    return {
        "median_s": float(np.median(t)),
        "p95_s": float(np.percentile(t, 95)),
        "p99_s": float(np.percentile(t, 99)),
        "max_s": float(t.max()),
    }


def run_once(python: Path, args, library_path: str | None) -> dict:
    """One closed loop with both solvers; the numbers of :func:`main`'s table."""
    model = TruckModel()
    road = make_road(args.road, args.speed)
    # no tyre-unloading bound: the acados transcription has the travel and rate bounds only
    settings = MPCSettings(time_budget=None, backend="compiled", tyre_contact_margin=None)
    problem = OptimalControlProblem(model, settings, defaults.MPC_SAMPLE_TIME)
    ours = ToolkitPeer(problem, args, library_path)
    acados = AcadosPeer(python, problem, args)
    try:
        mpc = PairedMPC(model, ExactRoad(road, model.wheelbase), settings, ours, acados)
        run = run_closed_loop(
            model, road, mpc, args.t_end, formulation="state-space", skip=0.0, conditions=IDEAL
        )
        rec = mpc.records
        ours_f = np.array([r["a"] for r in rec])
        peer_f = np.array([r["acados_forces"] for r in rec])
        diff = np.abs(peer_f - ours_f)
        worst = int(np.argmax(diff.max(axis=1)))
        converged = converged_check(acados, mpc, rec[worst]["xt"], rec[worst]["R"])
        replayed = {}
        if args.replay_check:
            problems = [(r["xt"], r["R"]) for r in rec]
            for lifted in (True, False):
                replayed[lifted] = replay(problem, problems, lifted)
    finally:
        ours.close()
        acados.close()
    S = np.array([r["acados_stats"] for r in rec])
    col = {n: S[:, i] for i, n in enumerate(acados.info["stats"])}
    ours_wall = np.array([r["wall"] for r in rec])
    ours_cpu = np.array([r["cpu"] for r in rec])
    ours_update = np.array([r["update"] for r in rec])
    scale = np.max(np.abs(ours_f))
    acados_step = col["prepare_s"] + col["feedback_s"]
    acados_cpu = col["prepare_cpu_s"] + col["feedback_cpu_s"]
    if args.dump:
        np.savez(
            args.dump,
            ours_forces=ours_f,
            acados_forces=peer_f,
            ours_step_s=ours_wall,
            ours_step_cpu_s=ours_cpu,
            ours_update_s=ours_update,
            **col,
        )
    after = diff[worst + 5 :]
    replay_check = None
    if replayed:
        replay_check = {
            "lifted_vs_ours": float(np.abs(replayed[True] - ours_f).max() / scale),
            "nonlifted_vs_acados": float(np.abs(replayed[False] - peer_f).max() / scale),
            "nonlifted_vs_ours": float(np.abs(replayed[False] - ours_f).max() / scale),
        }
    return {
        "road": road.describe(),
        "steps": len(rec),
        "ours": {**_stats(ours_wall), "feedback_median_s": None},
        "ours_cpu": {**_stats(ours_cpu), "feedback_median_s": None},
        "ours_update": _stats(ours_update),
        "acados": {**_stats(acados_step), "feedback_median_s": float(np.median(col["feedback_s"]))},
        "acados_cpu": {
            **_stats(acados_cpu),
            "feedback_median_s": float(np.median(col["feedback_cpu_s"])),
        },
        "acados_phases": {
            "prepare_median_s": float(np.median(col["prepare_cpu_s"])),
            "feedback_median_s": float(np.median(col["feedback_cpu_s"])),
            "internal_time_tot_median_s": float(np.median(col["time_tot"])),
            "time_lin_median_s": float(np.median(col["time_lin"])),
            "time_sim_median_s": float(np.median(col["time_sim"])),
            "time_qp_median_s": float(np.median(col["time_qp"])),
            "time_qp_solver_call_median_s": float(np.median(col["time_qp_solver_call"])),
            "qp_iter_median": float(np.median(col["qp_iter"])),
            "qp_iter_max": float(np.max(col["qp_iter"])),
            "nonzero_status": int(np.count_nonzero(col["status"])),
        },
        "force_max_rel_diff": float(diff.max() / scale),
        "force_max_abs_diff_N": float(diff.max()),
        "force_peak_N": float(scale),
        "force_rms_rel_diff": float(np.sqrt(np.mean(diff**2)) / scale),
        "worst_step": worst,
        "converged_plan_rel_diff": converged,
        "force_max_rel_diff_after_transient": float(after.max() / scale) if after.size else None,
        "replay_check": replay_check,
        "a_w": float(run.scorecard.a_w),
        "fallbacks": int(rec[-1]["events"]),
        "build": {
            "ours": ours.info["library"] + (" (cached)" if ours.info["cached"] else ""),
            "acados": (
                "cached"
                if acados.info.get("cached")
                else f"built in {acados.info['build_s']:.1f} s"
            ),
            "acados_casadi": acados.info["casadi"],
            "ours_blasfeo": ours.info["blasfeo"],
            "P_rel_diff_across_casadi": acados.info["P_rel_diff"],
        },
    }


def _row(label: str, s: dict) -> str:
    fb = s.get("feedback_median_s")
    fb_text = f"{fb * 1e3:12.3f}" if fb is not None else f"{'—':>12}"
    return (
        f"{label:<30}{s['median_s'] * 1e3:10.3f}{s['p95_s'] * 1e3:9.3f}"
        f"{s['p99_s'] * 1e3:9.3f}{s['max_s'] * 1e3:9.3f}{fb_text}"
    )


def report(result: dict, qp: str, cond_n: int) -> None:
    print(
        f"{result['road']}; {result['steps']} steps; acados {qp}"
        + (f" (cond_N {cond_n})" if qp.startswith("PARTIAL") else "")
    )
    head = f"{'median ms':>10}{'p95 ms':>9}{'p99 ms':>9}{'max ms':>9}{'feedback ms':>12}"
    print(f"{'step':<30}{head}")
    print(_row("ours: compiled RTI step", result["ours"]))
    print(_row("acados: prepare + feedback", result["acados"]))
    print(_row("ours: whole MPC update", result["ours_update"]))
    print(_row("ours: RTI step, CPU time", result["ours_cpu"]))
    print(_row("acados: RTI step, CPU time", result["acados_cpu"]))
    ph = result["acados_phases"]
    print(
        f"acados medians (CPU time): prepare {ph['prepare_median_s'] * 1e3:.3f} ms "
        f"(integration + sensitivities {ph['time_sim_median_s'] * 1e3:.3f} ms of "
        f"linearisation {ph['time_lin_median_s'] * 1e3:.3f} ms), "
        f"feedback {ph['feedback_median_s'] * 1e3:.3f} ms (QP {ph['time_qp_median_s'] * 1e3:.3f}"
        f" ms, HPIPM call {ph['time_qp_solver_call_median_s'] * 1e3:.3f} ms, "
        f"{ph['qp_iter_median']:.0f} iterations, max {ph['qp_iter_max']:.0f}); "
        f"acados's own time_tot {ph['internal_time_tot_median_s'] * 1e3:.3f} ms; "
        f"nonzero status {ph['nonzero_status']}"
    )
    print(
        f"forces: max |Δ| {result['force_max_abs_diff_N']:.3g} N of peak "
        f"{result['force_peak_N']:.4g} N: {result['force_max_rel_diff']:.3g} relative "
        f"(RMS {result['force_rms_rel_diff']:.3g}), largest at step {result['worst_step']}; "
        f"toolkit fallbacks {result['fallbacks']}; a_w {result['a_w']:.4f}"
    )
    after = result["force_max_rel_diff_after_transient"]
    print(
        f"that step's problem solved to convergence by both (cold start, Gauss-Newton SQP): "
        f"plans differ by {result['converged_plan_rel_diff']:.2g} relative; from 5 steps "
        "after it on, the RTI forces differ by " + ("—" if after is None else f"{after:.2g}")
    )
    rc = result["replay_check"]
    if rc:
        print(
            "the run's problems replayed by the toolkit's Python RTI: lifted (the toolkit's "
            f"method) vs our compiled forces {rc['lifted_vs_ours']:.2g}; with the collocation "
            f"states converged before each step (acados's IRK) vs acados's forces "
            f"{rc['nonlifted_vs_acados']:.2g}, vs ours {rc['nonlifted_vs_ours']:.2g} (relative "
            "to the peak force)"
        )
    b = result["build"]
    print(
        f"builds: ours {b['ours']} on BLASFEO {b['ours_blasfeo']}, acados {b['acados']} "
        f"(casadi {b['acados_casadi']}; "
        f"terminal cost across casadi versions {b['P_rel_diff_across_casadi']:.1e} relative)",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="bump")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--t-end", type=float, default=2.5, help="closed-loop duration (s)")
    parser.add_argument(
        "--qp",
        default="FULL_CONDENSING_HPIPM",
        choices=["FULL_CONDENSING_HPIPM", "PARTIAL_CONDENSING_HPIPM"],
    )
    parser.add_argument(
        "--cond-n", type=int, default=25, help="partial condensing horizon (25: none, Riccati)"
    )
    parser.add_argument(
        "--newton-iter", type=int, default=3, help="acados IRK Newton iterations per sample"
    )
    parser.add_argument(
        "--integrator",
        default="IRK",
        choices=["IRK", "LIFTED_IRK"],
        help="acados integrator (both Gauss-Radau IIA, 2 stages)",
    )
    parser.add_argument(
        "--predicted-x0",
        action="store_true",
        help="acados prepares at the predicted initial state (real-time use) instead of the "
        "measured one (the toolkit's linearisation point)",
    )
    parser.add_argument("--repeat", type=int, default=1, help="closed loops run; the last reported")
    parser.add_argument("--json", action="store_true", help="last line: the JSON summary")
    parser.add_argument(
        "--clock",
        default="wall",
        choices=["wall", "cpu"],
        help="the JSON's times: wall clock (default) or the solving thread's CPU time",
    )
    parser.add_argument(
        "--ours-blasfeo",
        default="generic",
        choices=["generic", "haswell"],
        help="the BLASFEO our compiled step runs on: the casadi wheel's (TARGET_GENERIC) or "
        "the acados wheel's (X64_INTEL_HASWELL, found first through LD_LIBRARY_PATH)",
    )
    parser.add_argument(
        "--breakdown",
        action="store_true",
        help="also time the parts of our step (a second loop, the mixed backend)",
    )
    parser.add_argument(
        "--replay-check",
        action="store_true",
        help="replay the run's problems with the toolkit's Python RTI, lifted and not: "
        "which of the two methods each solver's forces follow",
    )
    parser.add_argument("--dump", help="save the per-step forces and times to this .npz")
    parser.add_argument("--verbose", action="store_true", help="show the acados side's stderr")
    args = parser.parse_args()
    python = ensure_venv()
    library_path = haswell_library_path(python) if args.ours_blasfeo == "haswell" else None
    results = []
    for i in range(args.repeat):
        if args.repeat > 1:
            print(f"run {i + 1} of {args.repeat}")
        results.append(run_once(python, args, library_path))
        report(results[-1], args.qp, args.cond_n)
    result = results[-1]
    if len(results) > 1:
        for key, label in (("", "wall"), ("_cpu", "CPU")):
            spread = []
            for who in ("ours", "acados"):
                med = [r[who + key]["median_s"] * 1e3 for r in results]
                p99 = [r[who + key]["p99_s"] * 1e3 for r in results]
                spread.append(
                    f"{who} median {min(med):.2f}–{max(med):.2f} ms, "
                    f"p99 {min(p99):.2f}–{max(p99):.2f} ms"
                )
            print(f"spread over {len(results)} runs ({label}): " + "; ".join(spread))
    if args.breakdown:
        b = breakdown(args)
        print(
            "ours, by parts (the mixed backend, CPU medians): linearisation + elimination + "
            f"QP assembly (C) {b['assembly_median_s'] * 1e3:.3f} ms, QP (through CasADi) "
            f"{b['hpipm_median_s'] * 1e3:.3f} ms; the QP without its inequalities kept in "
            f"{100 * b['equality_share']:.0f} % of the steps ({b['equality_median_s'] * 1e3:.3f} "
            f"ms), else the whole QP by HPIPM, {b['iterations_median']:.0f} iterations (max "
            f"{b['iterations_max']:.0f}; {b['hpipm_per_iteration_s'] * 1e3:.3f} ms an "
            f"iteration); step update {b['update_median_s'] * 1e3:.3f} ms",
            flush=True,
        )
    if args.json:
        keys = ("median_s", "p95_s", "p99_s", "max_s", "feedback_median_s")
        suffix = "" if args.clock == "wall" else "_cpu"
        summary = {
            "ours": {k: result["ours" + suffix][k] for k in keys},
            "acados": {k: result["acados" + suffix][k] for k in keys},
            "force_max_rel_diff": result["force_max_rel_diff"],
        }
        print(json.dumps(summary))


if __name__ == "__main__":
    main()
