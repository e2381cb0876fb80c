"""The reference closed-loop engine: SUNDIALS restarted at every sample.

The integrator is restarted consistently at every controller sample and
wherever a wheel passes a kink of the road, so the sampled loop is as
accurate as the open-loop simulation.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from suspension.hardware.actuator import IDEAL_ACTUATION, Actuator
from suspension.simulation.engine import ClosedLoopEngine, CommandSchedule, check_hold
from suspension.simulation.sundials import PlantIntegration


class AdaptiveEngine(ClosedLoopEngine):
    """SUNDIALS restarted at every sample: the accurate reference engine."""

    name = "adaptive"

    def __init__(self, plant: PlantIntegration) -> None:
        super().__init__(plant)
        self._steps: dict[int, ca.Function] = {}

    def run(self, grid, hold, feedback, p0=None, v0=None, actuation=None):
        plant, form, n_a = self.plant, self.plant.formulation, self.plant.model.n_a
        check_hold(hold)
        actuation = IDEAL_ACTUATION if actuation is None else actuation
        dynamic = actuation.actuator.dynamic
        road = plant.road_numeric(grid)
        x, z0 = plant.initial_state(p0, v0, float(grid[0]), np.zeros(n_a))
        xs = np.empty((form.n_x, grid.size))
        zs = np.empty((form.n_z, grid.size))
        forces = np.zeros((grid.size, n_a))  # the force acting at each output time
        xs[:, 0], zs[:, 0] = x, z0
        totals: list[dict] = []
        tic = time.perf_counter()
        self._step_integrator(hold, actuation.actuator)
        lag = actuation.actuator if dynamic else None
        setup = plant.build_s + time.perf_counter() - tic
        schedule = CommandSchedule(grid.size - 1, n_a, actuation, float(grid[1] - grid[0]))
        f = np.zeros(n_a)  # the actuator forces (their state when dynamic)
        for k in range(0, grid.size - 1, hold):
            kb = min(k + hold, grid.size - 1)
            p, v, _ = form.unpack(x.reshape(-1, 1), zs[:, k : k + 1])
            a_now = f if dynamic else schedule.in_effect(k)
            command, compute = self._timed_forces(feedback, grid[k], p[0], v[0], road[k], a_now)
            schedule.take(k, command, compute)
            if k == 0:  # at t0 the first force is in effect: z consistent with it
                f = f if dynamic else schedule.at(0)
                zs[:, 0] = plant.restart(x, float(grid[0]), f)[1]
                forces[0] = f
            for i, j, command in schedule.pieces(k, kb):
                X, Z, F = self._advance(x, grid[i : j + 1], command, totals, f, lag)
                xs[:, i + 1 : j + 1], zs[:, i + 1 : j + 1], forces[i + 1 : j + 1] = X, Z, F.T
                x, f = xs[:, j], forces[j]
        wall = time.perf_counter() - tic - (setup - plant.build_s)
        return plant.result(grid, xs, zs, forces, totals, wall, setup, road)

    def _step_integrator(self, n_out: int = 1, actuator: Actuator | None = None) -> ca.Function:
        """Integrator over one constant-command interval, built once per ``n_out``.

        Time is normalised, t = t_start + duration · s with s ∈ [0, 1] and
        outputs at s = 1/n_out, 2/n_out, …, 1; the unknowns are deviations
        from the tangent at the start, ξ = x − x₀ − (t − t₀) ẋ₀ and
        ζ = z − z₀ − (t − t₀) ż₀, so that ξ = ζ = 0 with zero derivatives is
        a consistent start for IDAS whatever the state (CasADi fixes IDAS's
        initial derivatives when the integrator is built).  Parameters
        (t₀, duration, command, x₀, ẋ₀, z₀, ż₀[, f₀, ḟ₀]); with a dynamic
        ``actuator`` its forces f are states too, in the same deviation form.
        """
        dynamic = actuator is not None and actuator.dynamic
        key = (n_out, actuator if dynamic else None)
        if key not in self._steps:
            plant = self.plant
            form, n_a = plant.formulation, plant.model.n_a
            n_x, n_z = form.n_x, form.n_z
            n_f = n_a if dynamic else 0
            s = ca.SX.sym("s")
            par = ca.SX.sym("par", 2 + n_a + 2 * n_x + 2 * n_z + 2 * n_f)
            t_start, duration, command = par[0], par[1], par[2 : 2 + n_a]
            x0, xdot0, z0, zdot0, f0, fdot0 = ca.vertsplit(
                par[2 + n_a :], np.cumsum([0, n_x, n_x, n_z, n_z, n_f, n_f]).tolist()
            )
            tau = duration * s
            phi = ca.SX.sym("phi", n_f)
            force = f0 + tau * fdot0 + phi if dynamic else command
            dae = form.dae(plant.road_inputs(t_start + duration * s), force)
            xi, zeta = ca.SX.sym("xi", n_x), ca.SX.sym("zeta", n_z)
            ode, alg = ca.substitute(
                [dae["ode"], dae["alg"]],
                [dae["x"], dae["z"]],
                [x0 + tau * xdot0 + xi, z0 + tau * zdot0 + zeta],
            )
            ode = duration * (ode - xdot0)
            if dynamic:
                ode = ca.vertcat(ode, duration * (actuator.rate(command, force) - fdot0))
            self._steps[key] = plant.make_integrator(
                {"x": ca.vertcat(xi, phi), "z": zeta, "p": par, "t": s, "ode": ode, "alg": alg},
                0.0,
                np.linspace(0.0, 1.0, n_out + 1)[1:],
                n_forces=n_f,
            )
        return self._steps[key]

    def _advance(
        self,
        x: np.ndarray,
        times: np.ndarray,
        command: np.ndarray,
        totals: list,
        f: np.ndarray | None = None,
        lag: Actuator | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States x, algebraic unknowns z and forces at times[1:], from x at
        times[0], under a constant command; restarts where a wheel passes a
        kink of the road.  With a dynamic actuator ``lag`` its forces f (at
        times[0]) are states too; without, the force is the command.
        """
        f = None if lag is None else f
        ta, tb = float(times[0]), float(times[-1])
        cut = next((b for b in self.plant.kink_times if ta < b < tb), None)
        if cut is not None:
            if len(times) > 2:  # split the block into single intervals
                pieces = []
                for t1, t2 in zip(times[:-1], times[1:]):
                    pieces.append(self._advance(x, np.array([t1, t2]), command, totals, f, lag))
                    x, f = pieces[-1][0][:, -1], None if f is None else pieces[-1][2][:, -1]
                return tuple(np.hstack(part) for part in zip(*pieces))
            x, _, fc = self._advance(x, np.array([ta, cut]), command, totals, f, lag)
            return self._advance(x[:, -1], np.array([cut, tb]), command, totals, fc[:, -1], lag)
        step = self._step_integrator(len(times) - 1, lag)
        x, z, xdot, zdot = self.plant.restart(x, ta, command if f is None else f)
        extra = [] if f is None else [f, lag.rate(command, f)]
        out = self.plant.call(
            step,
            {
                "x0": np.zeros(x.size + (0 if f is None else f.size)),
                "z0": np.zeros_like(z),
                "p": np.concatenate([[ta, tb - ta], command, x, xdot, z, zdot, *extra]),
            },
            lambda s: ta + s * (tb - ta),
            tb - ta,
        )
        totals.append(step.stats())
        tau = times[1:] - ta
        xi = np.array(out["xf"]).reshape(-1, tau.size)
        zeta = np.array(out["zf"]).reshape(z.size, -1) if z.size else np.zeros((0, tau.size))
        X = x.reshape(-1, 1) + np.outer(xdot, tau) + xi[: x.size]
        Z = z.reshape(-1, 1) + np.outer(zdot, tau) + zeta
        if f is None:
            return X, Z, np.tile(np.reshape(command, (-1, 1)), (1, tau.size))
        return X, Z, f.reshape(-1, 1) + np.outer(extra[1], tau) + xi[x.size :]
