"""Simulate the truck over a road: the one entry point to both engines.

:class:`Simulator` checks the request and hands it to the engine that fits:
:class:`~suspension.simulation.open_loop.OpenLoopSimulator` for forces known in advance
(zero, constant or a function of time), a
:class:`~suspension.simulation.engine.ClosedLoopEngine` for forces held over sample
intervals (an array of values, or a feedback decided as the run goes).
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np

from suspension import defaults
from suspension.roads import ISO8608Road, Road
from suspension.simulation.adaptive import AdaptiveEngine
from suspension.simulation.engine import ClosedLoopEngine, Feedback, one_blas_thread
from suspension.simulation.fixed_step import FixedStepEngine
from suspension.simulation.open_loop import OpenLoopForces, OpenLoopSimulator
from suspension.simulation.result import SimulationResult
from suspension.simulation.sundials import IntegratorSettings, PlantIntegration, SimulationError
from suspension.truck.formulations import Formulation
from suspension.truck.model import TruckModel

#: Closed-loop engines by name, and the plant formulation each integrates by default.
ENGINES: dict[str, type[ClosedLoopEngine]] = {
    AdaptiveEngine.name: AdaptiveEngine,
    FixedStepEngine.name: FixedStepEngine,
}
ENGINE_FORMULATIONS = {AdaptiveEngine.name: "ggl", FixedStepEngine.name: "state-space"}


def get_engine(name: str | ClosedLoopEngine, plant: PlantIntegration) -> ClosedLoopEngine:
    """A closed-loop engine by name (see :data:`ENGINES`) on ``plant``."""
    if isinstance(name, ClosedLoopEngine):
        return name
    if name not in ENGINES:
        raise ValueError(f"engine must be one of {sorted(ENGINES)}, got {name!r}")
    return ENGINES[name](plant)


__all__ = ["ENGINES", "SimulationError", "Simulator", "get_engine", "output_grid", "simulate"]


def warn_if_the_road_ends(road: Road | None, t_end: float) -> None:
    """Warn when a random road's profile ends before the run does (flat from there)."""
    if isinstance(road, ISO8608Road) and road.speed * t_end > road.length:
        warnings.warn(
            f"the {road.road_class} road is {road.length:g} m long: at {road.speed:g} m/s the "
            f"front wheel drives on flat road from t = {road.length / road.speed:g} s of the "
            f"{t_end:g} s run; give the road a length of at least {road.speed * t_end:g} m",
            RuntimeWarning,
            stacklevel=3,
        )


def warn_if_the_road_is_finer(road: Road | None, dt_out: float) -> None:
    """Warn when a wheel crosses the road's shortest feature within one output interval:
    the outputs, the scores computed from them and the fixed-step engine's steps (the
    output interval) may miss it whole (a 1 cm bump at 20 m/s scored a_w 0)."""
    if road is None:
        return
    crossing = road.feature_length() / road.speed
    if crossing < dt_out:
        warnings.warn(
            f"the road's shortest feature, {road.feature_length():.3g} m, is crossed in "
            f"{crossing:.3g} s at {road.speed:g} m/s, within one output interval "
            f"(dt_out = {dt_out:g} s): the outputs and scores may miss it, and a "
            f"fixed-step engine steps over it; give a dt_out of {crossing / 4:.2g} s or less",
            RuntimeWarning,
            stacklevel=3,
        )


def output_grid(t0: float, t_end: float, dt_out: float) -> np.ndarray:
    """Uniform output times from ``t0`` to ``t_end`` at ``dt_out`` (checked: ``dt_out``
    must divide the run, whose outputs would otherwise be stretched to another spacing)."""
    for name, value in (("t0", t0), ("t_end", t_end), ("dt_out", dt_out)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a number (s), got {value!r}")
    if not (np.isfinite(t0) and np.isfinite(t_end) and t_end > t0):
        raise ValueError(f"t_end must be a finite time > t0 = {t0}, got {t_end!r}")
    if not (np.isfinite(dt_out) and 0 < dt_out <= t_end - t0):
        raise ValueError(f"dt_out must be in (0, t_end - t0 = {t_end - t0:g}] s, got {dt_out!r}")
    n_out = int(round((t_end - t0) / dt_out))
    if abs(n_out * dt_out - (t_end - t0)) > 1e-9 * (t_end - t0):
        raise ValueError(
            f"dt_out = {dt_out:g} s does not divide t_end - t0 = {t_end - t0:g} s: the outputs "
            f"would be {(t_end - t0) / max(n_out, 1):.6g} s apart; give a dt_out that divides "
            "the run"
        )
    if n_out + 1 > defaults.MAX_OUTPUT_POINTS:
        raise ValueError(
            f"t_end - t0 = {t_end - t0:g} s at dt_out = {dt_out:g} s would make "
            f"{n_out + 1:.3g} output points, more than the "
            f"{defaults.MAX_OUTPUT_POINTS:.0e} a run may hold; shorten the run "
            "or raise dt_out"
        )
    return np.linspace(t0, t_end, max(n_out, 1) + 1)


class Simulator:
    """Integrates one formulation of a truck over one road.

    Parameters
    ----------
    model : TruckModel
        The plant.
    road : Road or None
        The road; None is a flat road.
    formulation : str or Formulation
        ``"ggl"`` (default), ``"index1"``, ``"index3"`` or ``"state-space"``.
    engine : str or ClosedLoopEngine
        Engine for sampled forces (``"adaptive"``: SUNDIALS restarted at
        every sample).
    **settings
        :class:`~suspension.simulation.sundials.IntegratorSettings`: ``rtol``,
        ``atol``, ``atol_lambda``, ``lambda_scale``, ``suppress_algebraic``,
        ``solver``, ``max_num_steps``.
    """

    def __init__(
        self,
        model: TruckModel,
        road: Road | None = None,
        formulation: str | Formulation = "ggl",
        *,
        engine: str | ClosedLoopEngine = "adaptive",
        **settings,
    ) -> None:
        self.model = model
        self.settings = IntegratorSettings(**settings)
        if isinstance(engine, ClosedLoopEngine):  # an engine brings its own plant
            plant = engine.plant
            if plant.model is not model or (road is not None and plant.road is not road):
                raise ValueError(
                    "engine: an engine instance must be built on this model "
                    "and road; pass its name instead"
                )
            self.plant = plant
        else:
            self.plant = PlantIntegration(model, road, formulation, self.settings)
        self.road = self.plant.road
        self.formulation = self.plant.formulation
        self.engine = get_engine(engine, self.plant)

    def run(
        self,
        t_end: float,
        *,
        dt_out: float = defaults.OUTPUT_INTERVAL,
        t0: float = 0.0,
        forces: OpenLoopForces = None,
        p0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
        feedback: Feedback | None = None,
        hold: int = 1,
    ) -> SimulationResult:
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
            output intervals; the forces it returns are held until the next
            call (a sampled controller with sample time ``hold · dt_out``).
            Excludes ``forces``.
        hold : int
            Output intervals per feedback sample.

        Raises
        ------
        SimulationError
            If the integrator fails; the message says at what time and why.
        """
        grid = output_grid(t0, t_end, dt_out)
        warn_if_the_road_ends(self.plant.road, t_end)
        warn_if_the_road_is_finer(self.plant.road, dt_out)
        with one_blas_thread():  # the same numbers whatever the threads BLAS is given
            return self._run(grid, forces, p0, v0, feedback, hold)

    def _run(self, grid, forces, p0, v0, feedback, hold) -> SimulationResult:
        if feedback is not None:
            if forces is not None or not callable(feedback):
                raise ValueError("give either forces or a callable feedback, not both")
            return self.engine.run(grid, hold, lambda t, p, v, u, a: feedback(t, p, v, a), p0, v0)
        held = self._held_forces(forces, grid)
        if held is not None:
            return self.engine.run(grid, 1, lambda t, p, v, u, a: held[_index(grid, t)], p0, v0)
        return OpenLoopSimulator(self.plant).run(grid, forces, p0, v0)

    def _held_forces(self, forces, grid: np.ndarray) -> np.ndarray | None:
        """Forces as an (n_intervals, n_a) array held per interval, or None if given otherwise."""
        n_a = self.model.n_a
        if forces is None or callable(forces):
            return None
        arr = np.asarray(forces, dtype=float)
        n_int = grid.size - 1
        if not ((arr.ndim == 1 and arr.size == n_a) or arr.shape == (n_int, n_a)):
            raise ValueError(
                f"forces must be None, a callable of t, {n_a} constant values, "
                f"or an array of shape ({n_int}, {n_a}) held over the output "
                f"intervals; got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError("forces must be finite")
        return arr if arr.ndim == 2 else None


def _index(grid: np.ndarray, t: float) -> int:
    """Index of the output interval starting at time t."""
    return int(np.searchsorted(grid, t + 1e-9 * (grid[1] - grid[0])) - 1)


def simulate(
    model: TruckModel,
    road: Road | None,
    t_end: float = 20.0,
    formulation: str | Formulation = "ggl",
    *,
    dt_out: float = defaults.OUTPUT_INTERVAL,
    forces: OpenLoopForces = None,
    p0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    **options,
) -> SimulationResult:
    """Simulate the truck over a road; ``options`` go to :class:`Simulator`.

    Examples
    --------
    >>> from suspension import TruckModel, simulate
    >>> from suspension.roads import PaperRoad
    >>> result = simulate(TruckModel(), PaperRoad(), t_end=2.0)
    >>> result.max_constraint_residual < 1e-6
    True

    A run no real truck could follow (a suspension travel past the 100 mm
    stops, a linear tyre pulling) warns once per finding with
    :class:`~suspension.metrics.ImplausibleResultWarning`, as the command line
    does, and lists them in ``result.implausible``.
    """
    from suspension.metrics import ImplausibleResultWarning, result_implausible

    result = Simulator(model, road, formulation, **options).run(
        t_end, dt_out=dt_out, forces=forces, p0=p0, v0=v0
    )
    result.implausible = result_implausible(result)
    for line in result.implausible:
        warnings.warn(line, ImplausibleResultWarning, stacklevel=2)
    return result
