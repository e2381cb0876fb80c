"""The SUNDIALS layer both simulation engines share.

:class:`PlantIntegration` holds one truck, one road and one formulation and
knows how to build CasADi's IDAS/CVODES integrators for them, restart them
consistently at any state, call them with SUNDIALS' own messages captured,
turn a failure into a :class:`SimulationError` that says when and why, and
assemble a :class:`~suspension.simulation.result.SimulationResult`.
"""

from __future__ import annotations

import io
import math
import numbers
import re
import time
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.roads import FlatRoad, Road
from suspension.simulation.result import IntegratorStats, SimulationResult
from suspension.simulation.solver_messages import InterruptMark, captured_output
from suspension.truck.formulations import Formulation, get_formulation
from suspension.truck.model import TruckModel

#: Absolute tolerance of actuator forces carried as states (N).
FORCE_ATOL = 1e-3


class SimulationError(RuntimeError):
    """The integrator failed; ``t_fail`` says when (s) and ``reason`` why."""

    def __init__(
        self,
        formulation: str,
        t_fail: float | None,
        reason: str,
        step: float | None = None,
        log: str = "",
    ) -> None:
        when = f"at t = {t_fail:.6g} s" if t_fail is not None else "at an unknown time"
        h = f" (last step size h = {step:.3g} s)" if step is not None else ""
        super().__init__(f"{formulation} integration failed {when}{h}: {reason}")
        self.formulation = formulation
        self.t_fail = t_fail
        self.reason = reason
        self.step = step
        self.log = log


@dataclass(frozen=True)
class IntegratorSettings:
    """Tolerances and options of the SUNDIALS integrators.

    Attributes
    ----------
    rtol, atol : float
        Relative and absolute tolerances (p and v; the paper's stabilised run
        used 1e-4 and 1e-5).  The accelerations w of the DAE forms take ``atol``.
    atol_lambda : float
        Absolute tolerance of the scaled multipliers λ̃ (and μ).
    lambda_scale : float
        Scale s of λ̃ = s λ in the integrator (the paper: 1e-6).
    suppress_algebraic : bool or None
        Leave the algebraic unknowns (w, λ̃, μ) out of IDAS's error test;
        default (None) on for the stabilised index-2 form, as index-2 codes
        do, and off otherwise.
    solver : str or None
        ``"idas"`` or ``"cvodes"``; default IDAS for DAEs, CVODES for the ODE.
    max_num_steps : int
        Step limit per integrator call before the run is declared failed.
    """

    rtol: float = 1e-4
    atol: float = 1e-5
    atol_lambda: float = 1e-1
    lambda_scale: float = 1e-6
    suppress_algebraic: bool | None = None
    solver: str | None = None
    max_num_steps: int = 20000

    def __post_init__(self) -> None:
        for name in ("rtol", "atol", "atol_lambda"):
            val = getattr(self, name)
            if not (isinstance(val, numbers.Real) and math.isfinite(val) and 0 < val < 1e3):
                raise ValueError(f"{name} must be a finite number in (0, 1e3), got {val!r}")
        if self.rtol < MIN_RTOL:
            raise ValueError(
                f"rtol must be in [{MIN_RTOL:g}, 1e3): below {MIN_RTOL:g} double precision "
                f"cannot honour it (got {self.rtol!r}); for a tighter run lower atol too"
            )
        if self.rtol > LOOSE_RTOL:
            bounds = loose_error_bounds(self.rtol)
            dae = max(bounds[f] for f in bounds if f != "state-space")
            warnings.warn(
                f"rtol = {self.rtol:g} is loose (above {LOOSE_RTOL:g}): measured on the paper "
                f"road (10 s, against rtol 1e-10), rtol up to {self.rtol:g} put the positions "
                f"off by up to {100 * dae:.0f} % of their largest swing in the DAE forms and "
                f"{100 * bounds['state-space']:.0f} % in the state-space ODE; use 1e-3 or less",
                RuntimeWarning,
                stacklevel=3,
            )
        if self.atol > LOOSE_ATOL:
            warnings.warn(
                f"atol = {self.atol:g} is loose (above {LOOSE_ATOL:g}) for the truck's motions, "
                "a few millimetres and milliradians: measured on the paper road (4 s, "
                "state-space), atol 1e-4 put the rear tyre's dynamic load peak 24 % off and "
                "atol 1 put it 35 % off, against 0.2 % at the default 1e-5; use 1e-5 or less",
                RuntimeWarning,
                stacklevel=3,
            )
        if not (isinstance(self.max_num_steps, int) and self.max_num_steps > 0):
            raise ValueError(
                f"max_num_steps must be a positive integer, got {self.max_num_steps!r}"
            )
        if self.solver not in (None, "idas", "cvodes"):
            raise ValueError(f"solver must be 'idas' or 'cvodes', got {self.solver!r}")


#: The tightest relative tolerance: a few units of double precision's 2.2e-16.
MIN_RTOL = 1e-14
#: Above this relative tolerance a run is allowed but warned about.
LOOSE_RTOL = 1e-2
#: Above this absolute tolerance too (m, rad, m/s): the truck moves by millimetres.
LOOSE_ATOL = 3e-5
#: Measured looseness: the paper road, 10 s, atol 1e-5, each formulation at each rtol
#: against the state-space ODE at rtol 1e-10: the largest position error over the
#: output grid, as a fraction of the largest swing of any coordinate (17 mm).  None:
#: the integration failed (index 3).  Re-measured by tests/suspension/simulation.
LOOSE_RTOL_ERRORS = {
    "index3": {0.03: None, 0.1: 0.053, 0.3: 0.083, 1.0: 0.131, 3.0: 0.117, 10.0: 0.126,
               30.0: 0.133, 100.0: 0.126, 999.0: 0.132},
    "index1": {0.03: 0.018, 0.1: 0.052, 0.3: 0.098, 1.0: 0.128, 3.0: 0.134, 10.0: 0.126,
               30.0: 0.126, 100.0: 0.126, 999.0: 0.132},
    "ggl": {0.03: 0.015, 0.1: 0.036, 0.3: 0.091, 1.0: 0.129, 3.0: 0.128, 10.0: 0.136,
            30.0: 0.132, 100.0: 0.122, 999.0: 0.111},
    "state-space": {0.03: 0.93, 0.1: 5.6, 0.3: 0.101, 1.0: 0.084, 3.0: 0.096, 10.0: 0.136,
                    30.0: 0.098, 100.0: 0.099, 999.0: 0.097},
}  # fmt: skip


def loose_error_bounds(rtol: float) -> dict[str, float]:
    """The largest measured error (:data:`LOOSE_RTOL_ERRORS`) of each formulation at
    the tabulated tolerances up to the first one at or above ``rtol``."""
    out = {}
    for formulation, errors in LOOSE_RTOL_ERRORS.items():
        grid = sorted(errors)
        top = next((r for r in grid if r >= rtol), grid[-1])
        out[formulation] = max(e for r, e in errors.items() if r <= top and e is not None)
    return out


_SUNDIALS_FLAG = re.compile(r'returned "([A-Z_]+)"')
_AT_T = re.compile(r"At t\s*=\s*([-+0-9.eE]+)(?:,?\s*(?:and\s*)?h\s*=\s*([-+0-9.eE]+))?")
_MESSAGE = re.compile(r"At t\s*=.*")


def sum_stats(all_stats: list[dict]) -> dict:
    """Add up the counters of several integrator calls; keep the last step."""
    total = {k: 0 for k in ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails")}
    for st in all_stats:
        for k in total:
            total[k] += int(st.get(k, 0))
    last = all_stats[-1] if all_stats else {}
    total["hlast"] = last.get("hlast", float("nan"))
    total["qlast"] = last.get("qlast", 0)
    return total


class PlantIntegration:
    """One truck, one road, one formulation, and the SUNDIALS calls on them.

    Parameters
    ----------
    model : TruckModel
        The plant.
    road : Road or None
        The road; None is a flat road.
    formulation : str or Formulation
        ``"ggl"``, ``"index1"``, ``"index3"`` or ``"state-space"``.
    settings : IntegratorSettings
        Tolerances and solver options.
    """

    def __init__(
        self,
        model: TruckModel,
        road: Road | None,
        formulation: str | Formulation,
        settings: IntegratorSettings,
    ) -> None:
        if road is not None and not isinstance(road, Road):
            raise TypeError(
                f"road must be a suspension.roads.Road or None, got {type(road).__name__}"
            )
        self.model = model
        self.road = road if road is not None else FlatRoad()
        self.settings = settings
        self.formulation = get_formulation(formulation, model, settings.lambda_scale)
        self.solver = settings.solver or self.formulation.solver
        if self.solver == "cvodes" and self.formulation.n_z:
            raise ValueError(
                f"CVODES integrates ODEs only; formulation "
                f"{self.formulation.name!r} is a DAE, use solver='idas'"
            )
        suppress = settings.suppress_algebraic
        self.suppress_algebraic = (
            self.formulation.name == "ggl" if suppress is None else bool(suppress)
        )
        self.kink_times = self.road.kink_times(model.wheelbase)
        self.max_step = self.road.max_step()
        tic = time.perf_counter()
        self._restart_fn = self._build_restart_function()
        #: time spent building CasADi functions here (s), counted as setup by the engines
        self.build_s = time.perf_counter() - tic

    # -- the road --------------------------------------------------------------
    def road_inputs(self, t: ca.SX) -> ca.SX:
        """The wheels' road inputs as a 4×1 expression of the time symbol ``t``."""
        return ca.reshape(self.model.wheel_inputs(self.road, t), self.model.n_road, 1)

    def road_numeric(self, t: np.ndarray) -> np.ndarray:
        """The wheels' road inputs at times ``t``, shape (N, 4)."""
        t = np.atleast_1d(t)
        return np.asarray(self.model.wheel_inputs(self.road, t), dtype=float).reshape(t.size, -1)

    # -- integrators -------------------------------------------------------------
    def _options(self, n_forces: int = 0) -> dict:
        form, st = self.formulation, self.settings
        opts = {"reltol": st.rtol, "max_num_steps": st.max_num_steps}
        if self.solver == "idas":
            atol_z = np.where(form.multiplier_mask(), st.atol_lambda, st.atol)
            # actuator forces (N) carried as states come after the truck's
            atol_x = np.r_[np.full(form.n_x, st.atol), np.full(n_forces, FORCE_ATOL)]
            opts["abstolv"] = np.r_[atol_x, atol_z].tolist()
            opts["calc_ic"] = False  # initial values are made consistent here
            opts["suppress_algebraic"] = self.suppress_algebraic
        else:
            opts["abstol"] = st.atol
        return opts

    def make_integrator(
        self,
        dae: dict,
        t_start: float,
        times,
        xdot0: np.ndarray | None = None,
        max_step: float | None = None,
        n_forces: int = 0,
    ) -> ca.Function:
        """A CasADi integrator of ``dae`` from ``t_start`` with outputs at ``times``.

        ``n_forces`` actuator forces follow the truck's states in ``dae["x"]``.
        """
        opts = self._options(n_forces)
        if max_step is not None:
            opts["max_step_size"] = max_step
        if self.formulation.n_z == 0:
            dae = {k: val for k, val in dae.items() if k not in ("z", "alg")}
        elif xdot0 is not None:
            # IDAS starts from ẋ(t0); CasADi would otherwise assume 0, which is
            # inconsistent wherever the truck accelerates
            opts["init_xdot"] = [float(v) for v in xdot0]
        return ca.integrator("truck", self.solver, dae, t_start, list(times), opts)

    def _build_restart_function(self) -> ca.Function:
        """(x, t, a) -> (z, ẋ, ż): a consistent start for IDAS at any state.

        z from the index-1 system, ẋ = ode(x, z), and ż its exact time
        derivative along the solution (road accelerations included).
        """
        form = self.formulation
        t = ca.SX.sym("t")
        a = ca.SX.sym("a", self.model.n_a)
        x = ca.SX.sym("x", form.n_x)
        u = self.road_inputs(t)
        z = ca.SX(form.consistent_algebraic(x, u, a))
        dae = form.dae(u, a)
        xdot = ca.substitute(dae["ode"], ca.vertcat(dae["x"], dae["z"]), ca.vertcat(x, z))
        zdot = ca.jtimes(z, x, xdot) + ca.jacobian(z, t)
        return ca.Function("restart", [x, t, a], [z, xdot, zdot])

    def restart(self, x: np.ndarray, t: float, a: np.ndarray):
        """Project x onto the constraints and give (x, z, ẋ, ż) at time t."""
        x = self.formulation.project(np.asarray(x, dtype=float))
        z, xdot, zdot = (np.array(o).ravel() for o in self._restart_fn(x, t, a))
        return x, z, xdot, zdot

    def call(self, integrator: ca.Function, args: dict, to_time, time_scale: float = 1.0) -> dict:
        """Run ``integrator``; a failure becomes a :class:`SimulationError`.

        ``to_time`` maps the integrator's own time to the run's, and
        ``time_scale`` its step sizes (for the error).
        """
        if self.formulation.n_z == 0:
            args = {k: val for k, val in args.items() if k != "z0"}
        log = io.StringIO()
        interrupted = InterruptMark()
        try:
            with interrupted, captured_output(log):
                return integrator(**args)
        except RuntimeError as exc:
            if interrupted.seen:  # Ctrl-C inside SUNDIALS: an interrupt, not a failed solve
                raise KeyboardInterrupt from None
            raise self._failure(str(exc), log.getvalue(), to_time, time_scale) from None

    def _failure(self, error: str, log: str, to_time, time_scale: float) -> SimulationError:
        flag = _SUNDIALS_FLAG.search(error)
        messages = _MESSAGE.findall(log)
        reason = messages[-1].strip() if messages else (flag.group(1) if flag else error)
        reason = re.sub(r",\s*,", ",", reason)  # SUNDIALS leaves an empty field in some messages
        # SUNDIALS' own time and step are the integrator's: say them in the run's
        reason = _AT_T.sub(
            lambda m: (
                f"At t = {to_time(float(m.group(1))):.6g}"
                + (f" and h = {float(m.group(2)) * time_scale:.3g}" if m.group(2) else "")
            ),
            reason,
        )
        if flag and flag.group(1) not in reason:
            reason = f"{flag.group(1)}: {reason}"
        if "TOO_MUCH_WORK" in reason and self.max_step is not None:
            # the step limit met where the road caps the steps: say which cap it was
            reason += (
                f" (the road caps steps at {self.max_step:.3g} s, a quarter of a wheel's "
                f"crossing of its shortest feature, {self.road.feature_length():.3g} m; "
                f"max_num_steps = {self.settings.max_num_steps} per interval)"
            )
        t_fail = h = None
        hits = _AT_T.findall(log)
        if hits:
            t_fail = float(to_time(float(hits[-1][0])))
            h = float(hits[-1][1]) * time_scale if hits[-1][1] else None
        return SimulationError(self.formulation.name, t_fail, reason, h, log)

    # -- results -----------------------------------------------------------------
    def initial_state(self, p0, v0, t0: float, a0: np.ndarray):
        """Consistent (x0, z0) from coordinates and velocities (default: rest)."""
        m = self.model
        p0 = np.zeros(m.n_p) if p0 is None else np.asarray(p0, dtype=float)
        v0 = np.zeros(m.n_p) if v0 is None else np.asarray(v0, dtype=float)
        if (
            p0.shape != (m.n_p,)
            or v0.shape != (m.n_p,)
            or not (np.all(np.isfinite(p0)) and np.all(np.isfinite(v0)))
        ):
            raise ValueError(f"p0 and v0 must be {m.n_p} finite values each")
        P = m.parameters
        springs = {  # x13, x23 of p0 (p1..p4 are entries 0..3): the air springs' travel
            "13": (p0[2] + P.a13 * np.sin(p0[3]) - p0[0], P.l13),
            "23": (p0[2] - P.a23 * np.sin(p0[3]) - p0[1], P.l23),
        }
        for element, (x, l) in springs.items():
            if 1 + P.s * (x + l) <= 0:  # the law's pole: no integrator starts there
                raise ValueError(
                    f"p0 puts air spring {element} at x{element} = {x:.4g} m, past its "
                    f"bottoming at {-(1 / P.s + l):.4g} m, where its force law has a pole"
                )
        return self.formulation.initial_values(p0, v0, self.road_numeric(np.array([t0]))[0], a0)

    def result(
        self,
        grid,
        xs,
        zs,
        a_grid,
        totals: list[dict],
        wall: float,
        setup: float,
        road: np.ndarray | None = None,
        signals: list[np.ndarray] | None = None,
        coordinates: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> SimulationResult:
        """The :class:`SimulationResult` of states ``xs``, ``zs`` on ``grid``.

        ``road`` are the road inputs on the grid if already known, (N, 4);
        ``signals`` the state-space form's (w, λ, F, g, Gv) on it, if already
        known (``model.signals_kkt`` on every point), and ``coordinates`` its full
        coordinates and velocities, (N, 11) each.
        """
        m, form = self.model, self.formulation
        if not np.all(np.isfinite(xs)):
            bad = int(np.argmax(~np.all(np.isfinite(xs), axis=0)))
            raise SimulationError(form.name, float(grid[bad]), "the solution is not finite")
        stats = IntegratorStats.from_casadi(sum_stats(totals), wall, setup)
        if coordinates is None:
            p, v, lam = form.unpack(xs, zs)
        else:
            (p, v), lam = coordinates, None
        road = self.road_numeric(grid) if road is None else road
        n = grid.size
        args = (p.T, v.T, road.T, a_grid.T.reshape(m.n_a, n))
        if signals is not None:
            w, lam, F, g, Gv = signals
        elif lam is None:  # state space: λ from the index-1 system, exact on g = 0
            w, lam, F, g, Gv = m.evaluate_many(m.signals_kkt, *args)
        else:
            w, F, g, Gv = m.evaluate_many(m.signals, *args, np.asarray(lam).reshape(1, -1))
        st = self.settings
        return SimulationResult(
            t=grid,
            p=p,
            v=v,
            accelerations=w.T,
            lam=np.asarray(lam).ravel(),
            road=road,
            element_forces=F.T,
            actuator_forces=a_grid,
            g=g.ravel(),
            Gv=Gv.ravel(),
            stats=stats,
            formulation=form.name,
            model=m,
            road_description=self.road.describe(),
            tolerances={
                "rtol": st.rtol,
                "atol": st.atol,
                "atol_lambda": st.atol_lambda,
                "lambda_scale": form.lambda_scale,
            },
        )
