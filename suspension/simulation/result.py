"""The outcome of one simulation run: time histories, residuals and statistics."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from suspension.output_files import check_output_file, check_plot_file, whole_file
from suspension.tables import si_display
from suspension.truck.model import (
    COORDINATE_NAMES,
    COORDINATES,
    ELEMENTS,
    ROAD_INPUTS,
    STOP_ELEMENTS,
    TruckModel,
)
from suspension.truck.signals import ROAD_MEANING, signal_function


@dataclass
class IntegratorStats:
    """Work the integrator did (as SUNDIALS counts it) and the wall time.

    ``jac_evals`` counts the setups of the Newton iteration matrix: CasADi
    hands SUNDIALS an exact Jacobian, evaluated once per setup.  ``wall_s``
    is the time spent integrating (restarts and consistent re-initialisation
    included); ``setup_s`` the time to build the integrators.
    """

    steps: int
    rhs_evals: int
    jac_evals: int
    error_test_failures: int
    nonlinear_iterations: int
    nonlinear_convergence_failures: int
    last_step: float
    last_order: int
    wall_s: float
    setup_s: float = 0.0

    @classmethod
    def from_casadi(
        cls, stats: dict[str, Any], wall_s: float, setup_s: float = 0.0
    ) -> IntegratorStats:
        return cls(
            steps=int(stats["nsteps"]),
            rhs_evals=int(stats["nfevals"]),
            jac_evals=int(stats["nlinsetups"]),
            error_test_failures=int(stats["netfails"]),
            nonlinear_iterations=int(stats["nniters"]),
            nonlinear_convergence_failures=int(stats["nncfails"]),
            last_step=float(stats["hlast"]),
            last_order=int(stats["qlast"]),
            wall_s=float(wall_s),
            setup_s=float(setup_s),
        )

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


@dataclass
class SimulationResult:
    """Time histories of a run on the nonlinear truck.

    Attributes
    ----------
    t : (N,) array
        Output times (s).
    p, v, accelerations : (N, 11) arrays
        Coordinates, velocities and accelerations v̇ (SI units, rad for angles).
    lam : (N,) array
        Constraint force λ of the load hinge (N).
    road : (N, 4) array
        Road inputs (u_rear, u_front, u_rear_dot, u_front_dot).
    element_forces : (N, 10) array
        Passive force of every element, in the order of
        :data:`~suspension.truck.model.ELEMENTS` (N); end stops, if the model
        has them, are not in it (the signals ``stop13`` and ``stop23``).
    actuator_forces : (N, n_a) array
        Actuator force in parallel with each of ``model.actuators`` (N).
    g, Gv : (N,) arrays
        Position and velocity constraint residuals.
    stats : IntegratorStats
        Steps, evaluations, failures and wall time.
    formulation : str
        Name of the formulation integrated.
    implausible : list of str
        What in the run no real truck could do (:func:`suspension.metrics.implausible`),
        filled by :func:`~suspension.simulation.simulate`, which also warns of each
        (:class:`~suspension.metrics.ImplausibleResultWarning`); empty: nothing.
    """

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    accelerations: np.ndarray
    lam: np.ndarray
    road: np.ndarray
    element_forces: np.ndarray
    actuator_forces: np.ndarray
    g: np.ndarray
    Gv: np.ndarray
    stats: IntegratorStats
    formulation: str
    model: TruckModel = field(repr=False)
    road_description: str = ""
    tolerances: dict[str, float] = field(default_factory=dict)
    implausible: list[str] = field(default_factory=list)

    _signal_cache: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False)

    # -- signals by name -----------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        """The time history of one signal by name, e.g. ``result["x13"]``.

        Any name of the signal catalogue (:mod:`suspension.truck.signals`:
        ``"seat_acc"``, ``"x13"``, ``"tyre_force_rear"``, ``"p9"``, ``"v3"``,
        ``"F37"``, ...) or ``"t"``, ``"lambda"``, ``"g"``, ``"Gv"``.
        Accelerations are the run's own; each signal is computed once.
        """
        if not isinstance(name, str):
            raise TypeError(f"signal name must be a string, got {name!r}")
        extra = {"t": self.t, "lambda": self.lam, "g": self.g, "Gv": self.Gv}
        if name in extra:
            return extra[name]
        if name not in self._signal_cache:
            self.signals([name])
        return self._signal_cache[name]

    def signals(self, names: Sequence[str]) -> np.ndarray:
        """Several signals at once, as columns of an (N, len(names)) array."""
        missing = [n for n in dict.fromkeys(names) if n not in self._signal_cache]
        if missing:
            m = self.model
            fn = signal_function(m, missing, given_accelerations=True)
            values = m.evaluate_many(
                fn, self.p.T, self.v.T, self.road.T, self.actuator_forces.T, self.accelerations.T
            )[0]
            for i, n in enumerate(missing):
                self._signal_cache[n] = values[i].copy()
        return np.column_stack([self._signal_cache[n] for n in names])

    def force(self, element: str) -> np.ndarray:
        """Passive force history of one element, e.g. ``"13"`` (N)."""
        return self[f"F{element}"]

    @property
    def seat_acceleration(self) -> np.ndarray:
        """Vertical acceleration of the driver seat, v̇9 (m/s²)."""
        return self["seat_acc"]

    @property
    def tyre_loads(self) -> np.ndarray:
        """Vertical load of the rear and front tyre on the road, −F10 and −F20 (N)."""
        return self.signals(["tyre_load_rear", "tyre_load_front"])

    @property
    def dynamic_tyre_loads(self) -> np.ndarray:
        """Tyre loads minus their static values (N), columns rear, front."""
        return self.signals(["tyre_force_rear", "tyre_force_front"])

    @property
    def max_constraint_residual(self) -> float:
        """max |g(p(t))| over the output times (m)."""
        return float(np.max(np.abs(self.g)))

    def ride_summary(self) -> dict[str, float]:
        """Peak and RMS seat acceleration and peak dynamic tyre loads."""
        acc = self.seat_acceleration
        dyn = self.dynamic_tyre_loads
        return {
            "seat_acc_peak": float(np.max(np.abs(acc))),
            "seat_acc_rms": float(np.sqrt(np.mean(acc**2))),
            "tyre_load_dyn_peak_rear": float(np.max(np.abs(dyn[:, 0]))),
            "tyre_load_dyn_peak_front": float(np.max(np.abs(dyn[:, 1]))),
        }

    # -- export ----------------------------------------------------------------
    def columns(self) -> dict[str, np.ndarray]:
        """Every time history by column name, in CSV order."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        for i, name in enumerate(COORDINATE_NAMES):
            cols[name] = self.p[:, i]
        for i in range(len(COORDINATE_NAMES)):
            cols[f"v{i + 1}"] = self.v[:, i]
        for i in range(len(COORDINATE_NAMES)):
            cols[f"a{i + 1}"] = self.accelerations[:, i]
        cols["lambda"] = self.lam
        for i, e in enumerate(ELEMENTS):
            cols[f"F{e}"] = self.element_forces[:, i]
        if self.model.end_stops is not None:  # the paper's truck keeps its columns
            for e in STOP_ELEMENTS:
                cols[f"stop{e}"] = self[f"stop{e}"]
        for i, e in enumerate(self.model.actuators):
            cols[f"actuator{e}"] = self.actuator_forces[:, i]
        for i, name in enumerate(ROAD_INPUTS):
            cols[name] = self.road[:, i]
        cols["g"] = self.g
        cols["Gv"] = self.Gv
        return cols

    def column_units(self) -> dict[str, str]:
        """The SI unit of every column of :meth:`columns`, by name."""
        units = {"t": "s", "lambda": "N", "g": "m", "Gv": "m/s"}
        for name, _, unit in COORDINATES:
            k = name[1:]
            units.update({name: unit, f"v{k}": f"{unit}/s", f"a{k}": f"{unit}/s^2"})
        units.update({name: unit for name, (unit, _) in ROAD_MEANING.items()})
        forces = ("F", "stop", "actuator")  # element, end-stop and actuator forces
        return {
            name: units[name] if name in units else ("N" if name.startswith(forces) else "")
            for name in self.columns()
        }

    def display_columns(self) -> dict[str, np.ndarray]:
        """:meth:`columns` in display units, each name with its unit (``p9_mm``,
        ``F13_kN``, ``a9_m_s2``, ``t_s``): the columns of :meth:`to_csv`."""
        out = {}
        units = self.column_units()
        for name, values in self.columns().items():
            suffix, scale = si_display(units[name])
            out[f"{name}_{suffix}"] = values * scale if scale != 1.0 else values
        return out

    def to_csv(self, path: str | Path) -> Path:
        """Write the time histories as CSV with a header row; returns the path.

        In display units, each column's unit in its name (:meth:`display_columns`,
        :mod:`suspension.tables`): ``t_s``, ``p1_mm`` … ``p4_rad``, ``v1_m_s``,
        ``a9_m_s2``, ``lambda_kN``, ``F13_kN``, ``u_rear_mm``.
        """
        path = check_output_file(path, "the CSV file")
        cols = self.display_columns()
        data = np.column_stack(list(cols.values()))
        with whole_file(path) as partial, partial.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols.keys())
            writer.writerows(data.tolist())
        return path

    def plot(self, path: str | Path | None = None):
        """Three stacked panels: road at the wheels, seat motion, tyre loads.

        The road's description (often long) is the figure's title, wrapped to
        its width.  Returns the matplotlib figure; writes it as PNG when
        ``path`` is given.
        """
        import textwrap

        from suspension.plot_style import finish, new_figure, style_axes

        if path is not None:
            check_plot_file(path, "the plot file")
        result = self
        t = result.t
        fig, axes = new_figure(path, nrows=3, ncols=1, sharex=True, figsize=(9, 8.4))
        ax = axes[0]
        ax.plot(t, 1e3 * result["u_front"], label="front wheel u(t)")
        ax.plot(t, 1e3 * result["u_rear"], label="rear wheel u(t − τ)", alpha=0.8)
        ax.set_ylabel("road height [mm]")
        ax.set_title("road under the wheels")
        ax = axes[1]
        ax.plot(t, 1e3 * result["p9"], color="C2", label="seat displacement p9 (left)")
        ax.set_ylabel("seat displacement p9 [mm]", color="C2")
        ax2 = ax.twinx()
        ax2.plot(t, result.seat_acceleration, color="C3", lw=0.8, alpha=0.7)
        ax2.set_ylabel("seat acceleration [m/s²]", color="C3")
        ax2.grid(False)
        ax.plot([], [], color="C3", lw=0.8, label="seat acceleration (right)")
        ax.set_title("driver seat")
        ax = axes[2]
        dyn = result.dynamic_tyre_loads
        ax.plot(t, 1e-3 * dyn[:, 0], label="rear")
        ax.plot(t, 1e-3 * dyn[:, 1], label="front")
        ax.set_ylabel("dynamic tyre load [kN]")
        ax.set_xlabel("time [s]")
        ax.set_title("tyre load minus static load")
        style_axes(*axes)
        for ax in axes:  # the legends beside the panels, off the data
            if ax.get_legend() is not None:
                ax.legend(loc="upper left", bbox_to_anchor=(1.17, 1.0), frameon=False)
        what = f"truck on the {result.formulation} formulation"
        road = result.road_description
        title = f"{what}: {road}" if road else what
        fig.suptitle(textwrap.fill(title, 100), fontsize=10)
        return finish(fig, path)
