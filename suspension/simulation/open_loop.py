"""Open-loop integration: the truck under forces known in advance.

One integrator call per smooth stretch of road, restarted consistently
where a wheel passes a kink of the profile; the forces are zero, constant
or a symbolic function of time, so the integrator sees them exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from suspension.simulation.result import SimulationResult
from suspension.simulation.sundials import PlantIntegration

#: Forces known in advance: None (zero), constant values, or a function of a CasADi symbol t.
OpenLoopForces = None | np.ndarray | Callable[[ca.SX], object]


def symbolic_forces(forces: OpenLoopForces, n_a: int, t: ca.SX) -> ca.SX:
    """The forces as an expression of ``t``, given as None, constants or a callable."""
    if forces is None:
        return ca.SX.zeros(n_a)
    if callable(forces):
        try:
            expr = ca.reshape(ca.vertcat(forces(t)), -1, 1)
        except Exception as exc:
            raise TypeError(
                "forces: a callable must accept a CasADi symbol t and return "
                f"{n_a} expressions (use casadi.sin etc.); for a numeric function, "
                "pass its values on the output intervals instead"
            ) from exc
        if expr.shape[0] != n_a:
            raise ValueError(
                f"forces(t) must give {n_a} values (one per actuator), got {expr.shape[0]}"
            )
        return ca.SX(expr)
    arr = np.asarray(forces, dtype=float).ravel()
    return ca.SX(ca.DM(arr))


class OpenLoopSimulator:
    """Integrates the truck under forces known in advance (see the module docstring)."""

    def __init__(self, plant: PlantIntegration) -> None:
        self.plant = plant

    def run(self, grid: np.ndarray, forces: OpenLoopForces, p0=None, v0=None) -> SimulationResult:
        """Integrate over ``grid`` (output times, the first the start time)."""
        plant, form = self.plant, self.plant.formulation
        n_a = plant.model.n_a
        t = ca.SX.sym("t")
        a_expr = symbolic_forces(forces, n_a, t)
        force_at = ca.Function("forces", [t], [a_expr])
        a_grid = np.array(force_at.map(grid.size)(grid.reshape(1, -1))).T.reshape(grid.size, n_a)
        t0, t_end = float(grid[0]), float(grid[-1])
        x, z0 = plant.initial_state(p0, v0, t0, a_grid[0])
        xs = np.empty((form.n_x, grid.size))
        zs = np.empty((form.n_z, grid.size))
        xs[:, 0], zs[:, 0] = x, z0
        totals: list[dict] = []
        setup = plant.build_s
        tic = time.perf_counter()
        cuts = [t0, *(b for b in plant.kink_times if t0 < b < t_end), t_end]
        dae = form.dae(plant.road_inputs(t), a_expr)
        dae["t"] = t
        for ta, tb in zip(cuts[:-1], cuts[1:]):
            idx = np.nonzero((grid > ta) & (grid <= tb))[0]
            times = grid[idx] if idx.size and grid[idx[-1]] >= tb else np.r_[grid[idx], tb]
            x, z, xdot, _ = plant.restart(x, ta, np.array(force_at(ta)).ravel())
            built = time.perf_counter()
            integrator = plant.make_integrator(dae, float(ta), times, xdot, plant.max_step)
            setup += time.perf_counter() - built
            out = plant.call(integrator, {"x0": x, "z0": z}, lambda s: s)
            totals.append(integrator.stats())
            xo = np.array(out["xf"]).reshape(form.n_x, -1)
            xs[:, idx] = xo[:, : idx.size]
            if form.n_z:
                zs[:, idx] = np.array(out["zf"]).reshape(form.n_z, -1)[:, : idx.size]
            x = xo[:, -1]
        wall = time.perf_counter() - tic - (setup - plant.build_s)
        return plant.result(grid, xs, zs, a_grid, totals, wall, setup)
