"""Integrate any formulation of the truck over a road with CasADi's SUNDIALS.

IDAS integrates the DAE forms and CVODES (or IDAS) the state-space ODE.  The
road enters as a symbolic function of time, so the integrator sees the exact
u(t) and u̇(t); actuator forces are either a symbolic function of time or
held piecewise constant over the output intervals.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
import time
from typing import Callable, Protocol, Sequence

import casadi as ca
import numpy as np

from .formulations import Formulation, get_formulation
from .model import TruckModel
from .result import IntegratorStats, SimulationResult


class RoadInput(Protocol):
    """What the simulator needs of a road (see ``scenarios.roads.Road``)."""

    def wheel_inputs(self, t):  # SX -> SX(4), array (N,) -> array (N, 4)
        ...


class SimulationError(RuntimeError):
    """The integrator failed; ``t_fail`` says when (s) and ``reason`` why."""

    def __init__(self, formulation: str, t_fail: float | None, reason: str,
                 step: float | None = None, log: str = "") -> None:
        when = f"at t = {t_fail:.6g} s" if t_fail is not None else "at an unknown time"
        h = f" (last step size h = {step:.3g} s)" if step is not None else ""
        super().__init__(f"{formulation} integration failed {when}{h}: {reason}")
        self.formulation = formulation
        self.t_fail = t_fail
        self.reason = reason
        self.step = step
        self.log = log


_SUNDIALS_FLAG = re.compile(r'returned "([A-Z_]+)"')
_AT_T = re.compile(r"At t\s*=\s*([-+0-9.eE]+)(?:,?\s*(?:and\s*)?h\s*=\s*([-+0-9.eE]+))?")
_MESSAGE = re.compile(r"At t\s*=.*")

def _sum_stats(all_stats: list[dict]) -> dict:
    """Add up the counters of several integrator calls; keep the last step."""
    total = {k: 0 for k in ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters",
                            "nncfails")}
    for st in all_stats:
        for k in total:
            total[k] += int(st.get(k, 0))
    last = all_stats[-1] if all_stats else {}
    total["hlast"] = last.get("hlast", float("nan"))
    total["qlast"] = last.get("qlast", 0)
    return total


Feedback = Callable[[float, np.ndarray, np.ndarray, np.ndarray], Sequence[float]]
ForceSpec = None | Sequence[float] | np.ndarray | Callable[[ca.SX], object]


@contextlib.contextmanager
def _captured_output(log: io.StringIO):
    """Collect what SUNDIALS prints (C stderr/stdout) and CasADi prints (Python stdout).

    The integrator's own messages say at what time and step size it failed;
    they are kept for the error instead of being sprayed over the terminal.
    """
    saved = []
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(tmp.fileno(), fd)
                except OSError:  # no such descriptor (embedded interpreters)
                    pass
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                yield
        finally:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            tmp.seek(0)
            log.write(tmp.read().decode(errors="replace"))


class Simulator:
    """Integrates one formulation of a truck over one road.

    Parameters
    ----------
    model : TruckModel
        The plant.
    road : RoadInput or None
        The road; None is a flat road.
    formulation : str or Formulation
        ``"ggl"`` (default), ``"index1"``, ``"index3"`` or ``"state-space"``.
    rtol, atol : float
        Relative and absolute tolerances (p and v; the paper's stabilised run
        used 1e-4 and 1e-5).
    atol_lambda : float
        Absolute tolerance of the scaled multipliers λ̃ (and μ); the
        accelerations w of the DAE forms take ``atol``.
    lambda_scale : float
        Scale s of λ̃ = s λ in the integrator (the paper: 1e-6).
    suppress_algebraic : bool or None
        Leave the algebraic unknowns (w, λ̃, μ) out of IDAS's error test;
        default on for the stabilised index-2 form (as index-2 codes do) and
        off otherwise.
    solver : str or None
        ``"idas"`` or ``"cvodes"``; default IDAS for DAEs, CVODES for the ODE.
    max_num_steps : int
        Step limit per output interval before the run is declared failed.
    """

    def __init__(self, model: TruckModel, road: RoadInput | None = None,
                 formulation: str | Formulation = "ggl", *, rtol: float = 1e-4,
                 atol: float = 1e-5, atol_lambda: float = 1e-1, lambda_scale: float = 1e-6,
                 suppress_algebraic: bool | None = None, solver: str | None = None,
                 max_num_steps: int = 20000) -> None:
        self.model = model
        self.road = road
        self.formulation = get_formulation(formulation, model, lambda_scale)
        for name, val in (("rtol", rtol), ("atol", atol), ("atol_lambda", atol_lambda)):
            if not (np.isfinite(val) and 0 < val < 1e3):
                raise ValueError(f"{name} must be a finite number in (0, 1e3), got {val!r}")
        if not (isinstance(max_num_steps, int) and max_num_steps > 0):
            raise ValueError(f"max_num_steps must be a positive integer, got {max_num_steps!r}")
        self.rtol, self.atol, self.atol_lambda = float(rtol), float(atol), float(atol_lambda)
        self.solver = solver or self.formulation.solver
        if self.solver not in ("idas", "cvodes"):
            raise ValueError(f"solver must be 'idas' or 'cvodes', got {self.solver!r}")
        if self.solver == "cvodes" and self.formulation.n_z:
            raise ValueError(f"CVODES integrates ODEs only; formulation "
                             f"{self.formulation.name!r} is a DAE, use solver='idas'")
        if suppress_algebraic is None:
            suppress_algebraic = self.formulation.name == "ggl"
        self.suppress_algebraic = bool(suppress_algebraic)
        self.max_num_steps = max_num_steps

    # ------------------------------------------------------------------
    def _road_inputs(self, t: ca.SX) -> ca.SX:
        if self.road is None:
            return ca.SX.zeros(self.model.n_road)
        return ca.reshape(self.road.wheel_inputs(t), self.model.n_road, 1)

    def _road_numeric(self, t: np.ndarray) -> np.ndarray:
        if self.road is None:
            return np.zeros((t.size, self.model.n_road))
        return np.asarray(self.road.wheel_inputs(t), dtype=float).reshape(t.size, -1)

    def _forces(self, forces: ForceSpec, t: ca.SX, grid: np.ndarray):
        """(symbolic forces, values held per output interval, function of t): one is used."""
        n_a = self.model.n_a
        if forces is None:
            return ca.SX.zeros(n_a), None, None
        if callable(forces):
            try:
                expr = ca.reshape(ca.vertcat(forces(t)), -1, 1)
            except Exception as exc:
                raise TypeError(
                    "forces: a callable must accept a CasADi symbol t and return "
                    f"{n_a} expressions (use casadi.sin etc.); for a numeric function, "
                    "pass its values on the output intervals instead") from exc
            if expr.shape[0] != n_a:
                raise ValueError(f"forces(t) must give {n_a} values (one per actuator "
                                 f"{self.model.actuators}), got {expr.shape[0]}")
            return ca.SX(expr), None, ca.Function("forces", [t], [expr])
        arr = np.asarray(forces, dtype=float)
        if arr.ndim == 1 and arr.size == n_a:
            if not np.all(np.isfinite(arr)):
                raise ValueError("forces must be finite")
            return ca.SX(ca.DM(arr)), None, None
        n_int = grid.size - 1
        if arr.ndim == 2 and arr.shape == (n_int, n_a):
            if not np.all(np.isfinite(arr)):
                raise ValueError("forces must be finite")
            return None, arr, None
        raise ValueError(f"forces must be None, a callable of t, {n_a} constant values, or an "
                         f"array of shape ({n_int}, {n_a}) held over the output intervals; "
                         f"got shape {arr.shape}")

    def run(self, t_end: float, *, dt_out: float = 0.01, t0: float = 0.0,
            forces: ForceSpec = None, p0: np.ndarray | None = None,
            v0: np.ndarray | None = None, feedback: Feedback | None = None,
            hold: int = 1) -> SimulationResult:
        """Integrate from ``t0`` to ``t_end`` and return the time histories.

        Parameters
        ----------
        t_end : float
            Final time (s), > t0.
        dt_out : float
            Output interval (s); the integrator chooses its own steps.
        t0 : float
            Initial time (s).
        forces : None, array or callable
            Actuator forces (N): None (zero), constant values, an array of
            shape (n_intervals, n_actuators) held on each output interval, or
            a callable of a CasADi symbol t.
        p0, v0 : arrays of 11, optional
            Initial coordinates and velocities (default the equilibrium, 0);
            p10 and v10 are adjusted to satisfy the constraints.
        feedback : callable, optional
            ``feedback(t, p, v, a_prev) -> forces``, called every ``hold``
            output intervals with the plant's coordinates and velocities; the
            forces it returns are held until the next call (a sampled
            controller with sample time ``hold · dt_out``).  Excludes ``forces``.
        hold : int
            Output intervals per feedback sample.

        Raises
        ------
        SimulationError
            If the integrator fails; the message says at what time and why.
        """
        m, form = self.model, self.formulation
        if not (np.isfinite(t0) and np.isfinite(t_end) and t_end > t0):
            raise ValueError(f"t_end must be a finite time > t0 = {t0}, got {t_end!r}")
        if not (np.isfinite(dt_out) and 0 < dt_out <= t_end - t0):
            raise ValueError(f"dt_out must be in (0, t_end - t0 = {t_end - t0:g}] s, "
                             f"got {dt_out!r}")
        n_out = int(round((t_end - t0) / dt_out))
        grid = np.linspace(t0, t_end, max(n_out, 1) + 1)
        if not (isinstance(hold, (int, np.integer)) and hold >= 1):
            raise ValueError(f"hold must be an integer >= 1, got {hold!r}")
        if feedback is not None and (forces is not None or not callable(feedback)):
            raise ValueError("give either forces or a callable feedback, not both")
        t = ca.SX.sym("t")
        a_expr, a_values, a_fun = self._forces(forces, t, grid)
        if feedback is not None:
            a_values = np.full((grid.size - 1, m.n_a), np.nan)  # filled as the run goes
        p0 = np.zeros(m.n_p) if p0 is None else np.asarray(p0, dtype=float)
        v0 = np.zeros(m.n_p) if v0 is None else np.asarray(v0, dtype=float)
        if p0.shape != (m.n_p,) or v0.shape != (m.n_p,) or not (
                np.all(np.isfinite(p0)) and np.all(np.isfinite(v0))):
            raise ValueError(f"p0 and v0 must be {m.n_p} finite values each")
        a_grid = self._actuator_history(grid, forces, a_values, a_fun)
        x0, z0 = form.initial_values(p0, v0, self._road_numeric(grid[:1])[0], a_grid[0])

        xs = np.empty((form.n_x, grid.size))
        zs = np.empty((form.n_z, grid.size))
        xs[:, 0], zs[:, 0] = x0, z0
        totals: list[dict] = []
        tic = time.perf_counter()
        self._restart_function()
        if a_values is not None:
            self._step_integrator(hold)
        setup = time.perf_counter() - tic
        if a_values is None:
            # one integrator call per smooth stretch of road, restarted at the kinks
            cuts = [t0, *(b for b in self._breakpoints() if t0 < b < t_end), t_end]
            dae = form.dae(self._road_inputs(t), a_expr)
            dae["t"] = t
            x = x0
            for ta, tb in zip(cuts[:-1], cuts[1:]):
                idx = np.nonzero((grid > ta) & (grid <= tb))[0]
                times = grid[idx] if idx.size and grid[idx[-1]] >= tb else np.r_[grid[idx], tb]
                x, z, xdot, _ = self._restart(x, ta, self._force_at(ta, forces, a_fun))
                built = time.perf_counter()
                integrator = self._make_integrator(dae, float(ta), times, xdot,
                                                   self._max_step())
                setup += time.perf_counter() - built
                out = self._call(integrator, {"x0": x, "z0": z}, lambda s: s)
                totals.append(integrator.stats())
                xo = np.array(out["xf"]).reshape(form.n_x, -1)
                xs[:, idx] = xo[:, :idx.size]
                if form.n_z:
                    zs[:, idx] = np.array(out["zf"]).reshape(form.n_z, -1)[:, :idx.size]
                x = xo[:, -1]
        else:
            x = x0
            a_prev = np.zeros(m.n_a)
            for k in range(0, grid.size - 1, hold):
                kb = min(k + hold, grid.size - 1)
                if feedback is not None:
                    p, v, _ = form.unpack(x.reshape(-1, 1), zs[:, k:k + 1])
                    a_now = np.asarray(feedback(float(grid[k]), p[0], v[0], a_prev),
                                       dtype=float).reshape(m.n_a)
                    if not np.all(np.isfinite(a_now)):
                        raise SimulationError(form.name, float(grid[k]),
                                              f"feedback returned non-finite forces {a_now}")
                    a_values[k:kb] = a_now
                    a_prev = a_now
                xs[:, k + 1:kb + 1], zs[:, k + 1:kb + 1] = self._advance(
                    x, grid[k:kb + 1], a_values[k], totals)
                x = xs[:, kb]
            if feedback is not None:
                a_grid = np.vstack([a_values[:1], a_values])
        wall = time.perf_counter() - tic - setup
        if not np.all(np.isfinite(xs)):
            bad = int(np.argmax(~np.all(np.isfinite(xs), axis=0)))
            raise SimulationError(form.name, float(grid[bad]), "the solution is not finite")
        stats = IntegratorStats.from_casadi(_sum_stats(totals), wall, setup)
        return self._result(grid, xs, zs, a_grid, stats)

    # ------------------------------------------------------------------
    def _breakpoints(self) -> list[float]:
        """Times at which a wheel passes a kink of the road (restart points)."""
        if self.road is None or not hasattr(self.road, "breakpoints"):
            return []
        v, tau = self.road.speed, self.road.delay
        return sorted({x / v + lag for x in self.road.breakpoints() for lag in (0.0, tau)})

    def _max_step(self) -> float | None:
        """A quarter of the time a wheel takes to cross the road's shortest feature,
        so that no bump is stepped over (None when the road has none)."""
        feature = getattr(self.road, "feature_length", lambda: np.inf)()
        return feature / self.road.speed / 4 if np.isfinite(feature) else None

    def _options(self) -> dict:
        form = self.formulation
        opts = {"reltol": self.rtol, "max_num_steps": self.max_num_steps}
        if self.solver == "idas":
            atol_z = np.where(form.multiplier_mask(), self.atol_lambda, self.atol)
            opts["abstolv"] = np.r_[np.full(form.n_x, self.atol), atol_z].tolist()
            opts["calc_ic"] = False  # initial values are made consistent here
            opts["suppress_algebraic"] = self.suppress_algebraic
        else:
            opts["abstol"] = self.atol
        return opts

    def _make_integrator(self, dae: dict, t_start: float, times,
                         xdot0: np.ndarray | None = None,
                         max_step: float | None = None) -> ca.Function:
        opts = self._options()
        if max_step is not None:
            opts["max_step_size"] = max_step
        if self.formulation.n_z == 0:
            dae = {k: val for k, val in dae.items() if k not in ("z", "alg")}
        elif xdot0 is not None:
            # IDAS starts from ẋ(t0); CasADi would otherwise assume 0, which is
            # inconsistent wherever the truck accelerates
            opts["init_xdot"] = [float(v) for v in xdot0]
        return ca.integrator("truck", self.solver, dae, t_start, list(times), opts)

    def _restart_function(self) -> ca.Function:
        """(x, t, a) -> (z, ẋ, ż): a consistent start for IDAS at any state.

        z from the index-1 system, ẋ = ode(x, z), and ż its exact time
        derivative along the solution (road accelerations included).
        """
        if getattr(self, "_restart_fn", None) is None:
            form = self.formulation
            t = ca.SX.sym("t")
            a = ca.SX.sym("a", self.model.n_a)
            x = ca.SX.sym("x", form.n_x)
            u = self._road_inputs(t)
            z = ca.SX(form.consistent_algebraic(x, u, a))
            dae = form.dae(u, a)
            xdot = ca.substitute(dae["ode"], ca.vertcat(dae["x"], dae["z"]), ca.vertcat(x, z))
            zdot = ca.jtimes(z, x, xdot) + ca.jacobian(z, t)
            self._restart_fn = ca.Function("restart", [x, t, a], [z, xdot, zdot])
        return self._restart_fn

    def _step_integrator(self, n_out: int = 1) -> ca.Function:
        """Integrator over one held-force interval, built once per ``n_out``.

        Time is normalised, t = t_start + duration · s with s ∈ [0, 1] and
        outputs at s = 1/n_out, 2/n_out, …, 1; the unknowns are deviations
        from the tangent at the start, ξ = x − x₀ − (t − t₀) ẋ₀ and
        ζ = z − z₀ − (t − t₀) ż₀, so that ξ = ζ = 0 with zero derivatives is
        a consistent start for IDAS whatever the state (CasADi fixes IDAS's
        initial derivatives when the integrator is built).  Parameters
        (t₀, duration, forces, x₀, ẋ₀, z₀, ż₀).
        """
        cache = self.__dict__.setdefault("_steps", {})
        if n_out not in cache:
            form, n_a = self.formulation, self.model.n_a
            n_x, n_z = form.n_x, form.n_z
            s = ca.SX.sym("s")
            par = ca.SX.sym("par", 2 + n_a + 2 * n_x + 2 * n_z)
            t_start, duration, a = par[0], par[1], par[2:2 + n_a]
            x0, xdot0, z0, zdot0 = ca.vertsplit(par[2 + n_a:],
                                                np.cumsum([0, n_x, n_x, n_z, n_z]).tolist())
            dae = form.dae(self._road_inputs(t_start + duration * s), a)
            xi, zeta = ca.SX.sym("xi", n_x), ca.SX.sym("zeta", n_z)
            tau = duration * s
            ode, alg = ca.substitute([dae["ode"], dae["alg"]], [dae["x"], dae["z"]],
                                     [x0 + tau * xdot0 + xi, z0 + tau * zdot0 + zeta])
            cache[n_out] = self._make_integrator(
                {"x": xi, "z": zeta, "p": par, "t": s, "ode": duration * (ode - xdot0),
                 "alg": alg}, 0.0, np.linspace(0.0, 1.0, n_out + 1)[1:])
        return cache[n_out]

    def _advance(self, x: np.ndarray, times: np.ndarray, a: np.ndarray,
                 totals: list) -> tuple[np.ndarray, np.ndarray]:
        """States x and algebraic unknowns z at times[1:], from x at times[0],
        under constant forces a; restarts where a wheel passes a kink of the road.
        """
        ta, tb = float(times[0]), float(times[-1])
        cut = next((b for b in self._breakpoints() if ta < b < tb), None)
        if cut is not None:
            if len(times) > 2:  # split the block into single intervals
                pieces = []
                for t1, t2 in zip(times[:-1], times[1:]):
                    pieces.append(self._advance(x, np.array([t1, t2]), a, totals))
                    x = pieces[-1][0][:, -1]
                return tuple(np.hstack(part) for part in zip(*pieces))
            x = self._advance(x, np.array([ta, cut]), a, totals)[0][:, -1]
            return self._advance(x, np.array([cut, tb]), a, totals)
        step = self._step_integrator(len(times) - 1)
        x, z, xdot, zdot = self._restart(x, ta, a)
        out = self._call(step, {"x0": np.zeros_like(x), "z0": np.zeros_like(z),
                                "p": np.r_[ta, tb - ta, a, x, xdot, z, zdot]},
                         lambda s: ta + s * (tb - ta))
        totals.append(step.stats())
        tau = (times[1:] - ta)
        xi = np.array(out["xf"]).reshape(x.size, -1)
        zeta = np.array(out["zf"]).reshape(z.size, -1) if z.size else np.zeros((0, tau.size))
        return (x.reshape(-1, 1) + np.outer(xdot, tau) + xi,
                z.reshape(-1, 1) + np.outer(zdot, tau) + zeta)

    def _force_at(self, t: float, forces: ForceSpec, a_fun) -> np.ndarray:
        """Actuator forces at time t for forces given as None, constants or a function."""
        if a_fun is not None:
            return np.array(a_fun(t)).ravel()
        if forces is None:
            return np.zeros(self.model.n_a)
        return np.asarray(forces, dtype=float).ravel()

    def _restart(self, x: np.ndarray, t: float, a: np.ndarray):
        """Project x onto the constraints and give (x, z, ẋ, ż) at time t."""
        x = self.formulation.project(np.asarray(x, dtype=float))
        z, xdot, zdot = (np.array(o).ravel() for o in self._restart_function()(x, t, a))
        return x, z, xdot, zdot

    def _call(self, integrator: ca.Function, args: dict, to_time) -> dict:
        if self.formulation.n_z == 0:
            args = {k: val for k, val in args.items() if k != "z0"}
        log = io.StringIO()
        try:
            with _captured_output(log):
                return integrator(**args)
        except RuntimeError as exc:
            raise self._failure(str(exc), log.getvalue(), to_time) from None

    # ------------------------------------------------------------------
    def _actuator_history(self, grid, forces, a_values, a_fun) -> np.ndarray:
        n_a = self.model.n_a
        if a_fun is not None:
            return np.array(a_fun.map(grid.size)(grid.reshape(1, -1))).T.reshape(grid.size, n_a)
        if a_values is not None:
            # the value in force on (t_{k-1}, t_k]; at t0 the first interval's value
            return np.vstack([a_values[:1], a_values])
        if forces is None:
            return np.zeros((grid.size, n_a))
        return np.tile(np.asarray(forces, dtype=float), (grid.size, 1))

    def _failure(self, error: str, log: str, to_time) -> SimulationError:
        flag = _SUNDIALS_FLAG.search(error)
        messages = _MESSAGE.findall(log)
        reason = messages[-1].strip() if messages else (flag.group(1) if flag else error)
        if flag and flag.group(1) not in reason:
            reason = f"{flag.group(1)}: {reason}"
        t_fail = h = None
        hits = _AT_T.findall(log)
        if hits:
            t_fail = float(to_time(float(hits[-1][0])))
            h = float(hits[-1][1]) if hits[-1][1] else None
        return SimulationError(self.formulation.name, t_fail, reason, h, log)

    def _result(self, grid, xs, zs, a_grid, stats) -> SimulationResult:
        m, form = self.model, self.formulation
        p, v, lam = form.unpack(xs, zs)
        road = self._road_numeric(grid)
        n = grid.size
        args = (p.T, v.T, road.T, a_grid.T.reshape(m.n_a, n))
        if lam is None:  # state space: λ from the index-1 system, exact on g = 0
            w, lam, F, g, Gv = m.evaluate_many(m.signals_kkt, *args)
        else:
            w, F, g, Gv = m.evaluate_many(m.signals, *args, np.asarray(lam).reshape(1, -1))
        return SimulationResult(
            t=grid, p=p, v=v, accelerations=w.T, lam=np.asarray(lam).ravel(),
            road=road, element_forces=F.T, actuator_forces=a_grid, g=g.ravel(),
            Gv=Gv.ravel(), stats=stats, formulation=form.name, model=m,
            road_description=self.road.describe() if hasattr(self.road, "describe") else "flat",
            tolerances={"rtol": self.rtol, "atol": self.atol, "atol_lambda": self.atol_lambda,
                        "lambda_scale": form.lambda_scale})


def simulate(model: TruckModel, road: RoadInput | None, t_end: float = 20.0,
             formulation: str | Formulation = "ggl", *, dt_out: float = 0.01,
             forces: ForceSpec = None, p0: np.ndarray | None = None,
             v0: np.ndarray | None = None, **options) -> SimulationResult:
    """Simulate the truck over a road; ``options`` go to :class:`Simulator`.

    Examples
    --------
    >>> from suspension import TruckModel, simulate
    >>> from scenarios.roads import PaperRoad
    >>> result = simulate(TruckModel(), PaperRoad(), t_end=2.0)
    >>> result.max_constraint_residual < 1e-6
    True
    """
    return Simulator(model, road, formulation, **options).run(
        t_end, dt_out=dt_out, forces=forces, p0=p0, v0=v0)
