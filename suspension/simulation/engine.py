"""The seam between the closed-loop runner and a plant engine.

A sampled controller decides the actuator forces every ``hold`` output
intervals from the plant's state and holds them until the next sample.
:class:`ClosedLoopEngine` is what the closed-loop runner needs of a plant
engine; :class:`CommandSchedule` holds the commands and their latency;
:class:`LinearFeedback` is a linear law an engine may run in compiled code.
The engines are :class:`~suspension.simulation.adaptive.AdaptiveEngine`
(SUNDIALS, the reference) and
:class:`~suspension.simulation.fixed_step.FixedStepEngine` (RK4, compiled).
"""

from __future__ import annotations

import bisect
import functools
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from threadpoolctl import ThreadpoolController

from suspension.hardware.actuator import Actuation
from suspension.simulation.result import SimulationResult
from suspension.simulation.sundials import PlantIntegration, SimulationError

#: ``feedback(t, p, v, u, a_prev) -> forces``: the plant's coordinates and velocities
#: and the road inputs at the sample time t, and the forces held until then; returns
#: the forces to hold next.
Feedback = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], Sequence[float]]


@dataclass(frozen=True)
class LinearFeedback:
    """A sampled controller that is a discrete linear system on its measurements.

    At sample k, with y the measured signals (:mod:`suspension.truck.signals`
    names ``measurements``, taken under the force held so far, a_prev):

        a_cmd = C x + D y,   a = clip(a_cmd, ±force_limit),
        x⁺ = A x + B y + E a + F a_prev.

    An engine that knows this form can run the whole loop in compiled code.
    A law that estimates states may say how its estimate reads at each
    sample, before its update: x̂ = G x + H y for the states
    ``estimate_names`` (what its ``estimate()`` returns), so that a compiled
    run reports the estimation error as the sampled one does.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    F: np.ndarray
    measurements: tuple[str, ...]
    estimate_names: tuple[str, ...] = ()
    G: np.ndarray | None = None
    H: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Every matrix finite and of the shape the others give (states from A, forces
        from C, measurements from ``measurements``), as float arrays."""
        ny = len(self.measurements)
        nx = np.shape(self.A)[0] if np.ndim(self.A) == 2 else -1
        n_a = np.shape(self.C)[0] if np.ndim(self.C) == 2 else -1
        sizes = f"{nx} states (A), {n_a} forces (C), {ny} measurements"
        shapes = self.shapes(nx, n_a, ny)
        if self.estimate_names or self.G is not None or self.H is not None:
            names = len(self.estimate_names)
            shapes.update({"G": (names, nx), "H": (names, ny)})
        for key, shape in shapes.items():
            try:
                m = np.asarray(getattr(self, key), dtype=float)
            except (TypeError, ValueError):
                raise ValueError(
                    f"LinearFeedback.{key} must be a matrix of numbers, got "
                    f"{type(getattr(self, key)).__name__}"
                ) from None
            if m.shape != shape:
                raise ValueError(
                    f"LinearFeedback.{key} must have shape {shape} ({sizes}), got {m.shape}"
                )
            if not np.all(np.isfinite(m)):
                raise ValueError(
                    f"LinearFeedback.{key} must be finite: {int(np.sum(~np.isfinite(m)))} of "
                    "its entries are NaN or infinite"
                )
            object.__setattr__(self, key, m)

    @staticmethod
    def shapes(nx: int, n_a: int, ny: int) -> dict[str, tuple[int, int]]:
        """The shape of A … F for ``nx`` states, ``n_a`` forces and ``ny`` measurements."""
        return {
            "A": (nx, nx),
            "B": (nx, ny),
            "C": (n_a, nx),
            "D": (n_a, ny),
            "E": (nx, n_a),
            "F": (nx, n_a),
        }

    @classmethod
    def build(
        cls,
        measurements,
        n_a: int,
        *,
        A=None,
        B=None,
        C=None,
        D=None,
        E=None,
        F=None,
        estimate: tuple[Sequence[str], np.ndarray, np.ndarray] | None = None,
    ) -> LinearFeedback:
        """The form with every matrix not given set to zeros of the right shape.

        ``estimate`` is (names, G, H), the estimate's readout (see the class).
        """
        nx = 0 if A is None else np.shape(A)[0]
        shapes = cls.shapes(nx, n_a, len(measurements))
        given = {"A": A, "B": B, "C": C, "D": D, "E": E, "F": F}
        if C is not None and np.shape(C) != shapes["C"]:  # the forces the others follow
            raise ValueError(f"LinearFeedback.C must have shape {shapes['C']}, got {np.shape(C)}")
        # the shapes and values are checked as the form is made (__post_init__)
        mats = {k: np.zeros(shape) if given[k] is None else given[k] for k, shape in shapes.items()}
        readout = {}
        if estimate is not None:
            names, G, H = estimate
            readout = {"estimate_names": tuple(names), "G": G, "H": H}
        return cls(measurements=tuple(measurements), **mats, **readout)


@dataclass
class LinearRunResult:
    """A closed loop of a :class:`LinearFeedback` run in compiled code.

    Attributes
    ----------
    result : SimulationResult
        The run.
    saturated_fraction : float
        Share of samples with a command beyond the force limit.
    estimates : dict or None
        The law's estimate of each of its ``estimate_names`` at every sample
        (None: it estimates nothing).
    """

    result: SimulationResult
    saturated_fraction: float
    estimates: dict[str, np.ndarray] | None = None


def check_hold(hold) -> int:
    """``hold`` if it is an integer >= 1, else a ValueError."""
    if not (isinstance(hold, (int, np.integer)) and hold >= 1):
        raise ValueError(f"hold must be an integer >= 1, got {hold!r}")
    return int(hold)


class CommandSchedule:
    """The command in effect on every output interval of a run.

    A command computed at the sample of output index k acts, after the
    actuation's delay d (fixed, or from the measured compute time), from
    interval k + d on until a later command takes over.  Kept as change
    points, so a sample costs the same however long the run.
    """

    def __init__(self, n_intervals: int, n_a: int, actuation: Actuation, dt_out: float) -> None:
        self.n_intervals = n_intervals
        self._actuation, self._dt = actuation, dt_out
        self._fixed = None if actuation.measured_latency else actuation.delay_intervals(dt_out)
        self._starts: list[int] = [0]
        self._commands: list[np.ndarray] = [np.zeros(n_a)]

    def take(self, k: int, command: np.ndarray, compute_time: float = 0.0) -> None:
        """The command of the sample at output index k, computed in ``compute_time`` s."""
        delay = self._fixed
        if delay is None:
            delay = self._actuation.delay_intervals(self._dt, compute_time)
        start = min(k + delay, self.n_intervals)
        # from its start on it replaces whatever was scheduled
        while self._starts and self._starts[-1] >= start:
            self._starts.pop()
            self._commands.pop()
        command = np.array(command, dtype=float)
        if self._commands and np.array_equal(self._commands[-1], command):
            return  # no change: the engines restart only where the command changes
        self._starts.append(start)
        self._commands.append(command)

    def at(self, i: int) -> np.ndarray:
        """The command acting on interval i."""
        return self._commands[bisect.bisect_right(self._starts, i) - 1].copy()

    def in_effect(self, k: int) -> np.ndarray:
        """The command acting just before output time k (zero before the first)."""
        return self.at(k - 1) if k > 0 else np.zeros_like(self._commands[0])

    def pieces(self, k: int, kb: int) -> list[tuple[int, int, np.ndarray]]:
        """Runs (i, j, command) of one command over the intervals k … kb − 1."""
        first = bisect.bisect_right(self._starts, k) - 1
        edges = [k, *(i for i in self._starts[first + 1 :] if i < kb), kb]
        index = range(first, first + len(edges) - 1)
        return [(i, j, self._commands[n].copy()) for i, j, n in zip(edges[:-1], edges[1:], index)]

    @property
    def commands(self) -> np.ndarray:
        """The command of every interval, (n_intervals, n_a)."""
        counts = np.diff(np.r_[self._starts, self.n_intervals])
        return np.repeat(np.array(self._commands), counts, axis=0)


class ControllerOutputError(SimulationError, ValueError):
    """A controller returned what are no forces (None, text, the wrong count, NaN or
    inf): the run failed at that sample, as one whose controller raised does (exit
    status 1 on the command line); a ValueError too, as it always was."""

    def __init__(self, message: str, t: float) -> None:
        super().__init__("closed loop", float(t), message)
        self.args = (message,)


def checked_forces(values, n_a: int, t: float, who: str) -> np.ndarray:
    """``values`` as n_a finite forces, or a :class:`ControllerOutputError` naming ``who``
    and the time."""
    if values is None:  # np.asarray(None, float) is one NaN: "1 force(s)" misled
        raise ControllerOutputError(f"{who} returned None at t = {t:.6g} s, not {n_a} force(s)", t)
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ControllerOutputError(
            f"{who} returned {values!r} at t = {t:.6g} s, not {n_a} numbers (forces in N)", t
        ) from None
    if a.size != n_a:
        raise ControllerOutputError(
            f"{who} returned {a.size} force(s) at t = {t:.6g} s; the truck has {n_a} actuator(s)", t
        )
    a = a.reshape(n_a)
    if not np.all(np.isfinite(a)):
        raise ControllerOutputError(f"{who} returned non-finite forces {a} at t = {t:.6g} s", t)
    return a


class ClosedLoopEngine(ABC):
    """A plant engine for sampled closed loops.

    ``run`` integrates the truck over the output ``grid``, calling
    ``feedback`` at every ``hold``-th output time and holding the forces it
    returns until the next call.
    """

    name: str = "engine"
    #: Whether :meth:`run_linear` runs a :class:`LinearFeedback` loop in compiled code.
    compiles_linear_loops: bool = False

    def __init__(self, plant: PlantIntegration) -> None:
        self.plant = plant

    def run_linear(
        self,
        grid: np.ndarray,
        hold: int,
        law: LinearFeedback,
        force_limit: float,
        p0=None,
        v0=None,
        *,
        actuation: Actuation | None = None,
        sensors=None,
        check: Callable[[], None] | None = None,
        who: str = "the linear law",
    ) -> LinearRunResult:
        """The loop of a linear controller in compiled code.

        ``actuation`` (default ideal) is how its commands reach the truck,
        ``sensors`` (a :class:`~suspension.hardware.sensors.SensorReader`,
        default exact readings) how it reads its measurements, ``check`` is
        called now and then (a Ctrl-C stops the run there), ``who`` is named in errors.
        """
        raise NotImplementedError(f"the {self.name} engine samples controllers from Python")

    def prepare_linear(
        self, grid: np.ndarray, hold: int, law: LinearFeedback, actuation: Actuation | None = None
    ) -> None:
        """Build what :meth:`run_linear` will need for this run, ahead of it (timed apart)."""
        raise NotImplementedError(f"the {self.name} engine samples controllers from Python")

    @abstractmethod
    def run(
        self,
        grid: np.ndarray,
        hold: int,
        feedback: Feedback,
        p0=None,
        v0=None,
        actuation: Actuation | None = None,
    ) -> SimulationResult:
        """The closed-loop run over ``grid`` (output times, the first the start).

        ``actuation`` (default ideal: no lag, no latency) is how the commands
        reach the truck: with a dynamic actuator its forces are plant states,
        and ``SimulationResult.actuator_forces`` are those forces, not the
        commands.
        """

    def _forces(
        self,
        feedback: Feedback,
        t: float,
        p: np.ndarray,
        v: np.ndarray,
        u: np.ndarray,
        a_prev: np.ndarray,
    ) -> np.ndarray:
        """Call ``feedback`` at coordinates p, velocities v, road u; check what it returns."""
        return checked_forces(feedback(t, p, v, u, a_prev), self.plant.model.n_a, t, "feedback")

    def _timed_forces(self, feedback, t, p, v, u, a_prev) -> tuple[np.ndarray, float]:
        """:meth:`_forces` and the wall time it took (s): the measured latency."""
        tic = time.perf_counter()
        forces = self._forces(feedback, float(t), p, v, u, a_prev)
        return forces, time.perf_counter() - tic


def one_blas_thread():
    """A context in which NumPy's BLAS runs on one thread.

    A simulated result must depend only on its inputs: a multi-threaded BLAS
    splits a sum differently with the number of threads (the main process
    gets every core, a Dask worker one), which moved a passive a_w by 5e-8.

    threadpoolctl limits only the BLAS libraries already loaded, and SciPy and
    Slycot each bring their own OpenBLAS: both are loaded first, or one loaded
    inside the context (by a design's first Riccati solve) would run on every
    core and an LQG's a_w would move by 3e-8 between a process and a worker.
    """
    return _blas_libraries().limit(limits=1, user_api="blas")


@functools.cache
def _blas_libraries() -> ThreadpoolController:
    """The loaded thread pools, found once: a search reads /proc/self/maps (3 ms a run)."""
    _load_every_blas()
    return ThreadpoolController()


@functools.cache
def _load_every_blas() -> None:
    import scipy.linalg  # noqa: F401  (SciPy's OpenBLAS)

    try:
        import slycot  # noqa: F401  (its own OpenBLAS; python-control's H∞ and Riccati)
    except ImportError:
        pass
