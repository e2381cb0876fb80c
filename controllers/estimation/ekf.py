"""Extended Kalman filter on the nonlinear truck, for the MPC.

The filter runs on the same CasADi model as the plant and the MPC's
prediction: the state-space form x = (q, q̇) (p10 eliminated), discretised
by RK4 over one sample with the forces held and the road read at every RK4
stage (a road held over a sample is half a sample behind: at 20 Hz and
20 m/s half a metre, more than the axles forgive), and the measurement
function of the named sensors (:mod:`suspension.truck.signals`).
Its Jacobians are CasADi's exact ones.  The road inputs come from the
controller's road knowledge, never from the plant.

Two kinds of state join the truck's where the loop needs them: the actuator
forces, when the actuators lag their commands (ḟ = (c − f)/τ, driven by the
command the controller knows), and a slowly wandering bias of every
accelerometer the filter reads (a random walk), so that a constant offset
is learnt instead of being taken for a motion of the truck.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from suspension import TruckModel
from suspension.analysis.linearization import state_names
from suspension.codegen import library_cache
from suspension.codegen.compiler import CompilationFailed, CompilerNotFound
from suspension.hardware.sensors import ACCELEROMETERS
from suspension.simulation.buffered_function import BufferedFunction
from suspension.simulation.rk4 import rk4_step
from suspension.truck.signals import signal_function
from suspension.validation import check_positive, check_sample_time

#: Process noise σ per sample: coordinates (m, rad) and velocities (m/s, rad/s);
#: the axles' velocities carry the road's unmodelled part and get more.
PROCESS_NOISE = {"q": 1e-5, "v": 5e-3, "v_axle": 0.05}
#: Longest RK4 step of the prediction (s): the axles' modes need it at any sample rate.
MAX_STEP = 0.01
#: Random walk of an accelerometer's bias (SI units per √s): a constant bias is
#: learnt in a few seconds, slower than any motion of the truck.
BIAS_DRIFT = 3e-3
#: A priori σ of an accelerometer's bias (SI units) and of an actuator force (N).
BIAS_PRIOR, FORCE_PRIOR = 0.05, 1.0
#: Process noise σ of an actuator force per sample (N): the rate limit, unmodelled.
FORCE_NOISE = 20.0


#: The road a prediction reads: inputs at times after the sample (rows), or held.
RoadAt = Callable[[np.ndarray], np.ndarray] | np.ndarray


def _road_columns(road: RoadAt, offsets: np.ndarray, n_road: int) -> np.ndarray:
    """The road inputs at ``offsets`` as columns (n_road × len(offsets))."""
    if callable(road):
        rows = np.asarray(road(offsets), dtype=float)
    else:
        rows = np.tile(np.asarray(road, dtype=float).reshape(1, -1), (offsets.size, 1))
    if rows.shape != (offsets.size, n_road) or not np.all(np.isfinite(rows)):
        raise RuntimeError(
            f"the road for the EKF's prediction has shape {rows.shape} (finite: "
            f"{bool(np.all(np.isfinite(rows)))}), expected ({offsets.size}, {n_road}) finite"
        )
    return rows.T


class ExtendedKalmanFilter:
    """EKF of the truck's 20 states from noisy sensors.

    Parameters
    ----------
    model : TruckModel
        The model the filter predicts with.
    sensors : sequence of str
        Signals it reads, in order.
    sigma : array_like
        Noise σ of each sensor (SI units).
    sample_time : float
        Sampling interval (s).
    actuator_tau : float
        Time constant (s) of the actuators' lag, >= 0: the actuator forces
        are then states, driven by the commands (0: the force is the command).
    bias : bool
        Estimate a bias of every accelerometer in ``sensors``
        (:data:`~suspension.hardware.sensors.ACCELEROMETERS`).

    Attributes
    ----------
    x : ndarray
        The estimate: the truck's 20 states (:attr:`names`), then the actuator
        forces (N, with a lag), then the accelerometer biases
        (:attr:`biased` names their sensors).
    """

    name = "ekf"

    def __init__(
        self,
        model: TruckModel,
        sensors: Sequence[str],
        sigma,
        sample_time: float,
        actuator_tau: float = 0.0,
        bias: bool = True,
    ) -> None:
        self.model, self.sensors = model, tuple(sensors)
        self.sample_time = check_sample_time(sample_time)
        self.actuator_tau = check_positive("actuator_tau", actuator_tau, "s", allow_zero=True)
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != (len(self.sensors),) or not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise ValueError(f"sigma must be {len(self.sensors)} finite values > 0, got {sigma}")
        self.R = np.diag(sigma**2)
        self.names = state_names(model)
        self.n_force = model.n_a if self.actuator_tau > 0 else 0
        self.biased = tuple(s for s in self.sensors if s in ACCELEROMETERS) if bias else ()
        self.Q = np.diag(self._process_sigma() ** 2)
        self._build()
        self.reset()

    @property
    def n_truck(self) -> int:
        """Truck states at the head of :attr:`x`."""
        return len(self.names)

    @property
    def forces(self) -> np.ndarray:
        """The estimated actuator forces (N); empty without an actuator lag."""
        return self.x[self.n_truck : self.n_truck + self.n_force]

    @property
    def biases(self) -> dict[str, float]:
        """The estimated bias of each accelerometer in :attr:`biased` (SI units)."""
        return dict(zip(self.biased, self.x[self.n_truck + self.n_force :].tolist()))

    def _process_sigma(self) -> np.ndarray:
        nq = len(self.names) // 2
        s = np.r_[np.full(nq, PROCESS_NOISE["q"]), np.full(nq, PROCESS_NOISE["v"])]
        for axle in ("v1", "v2"):
            s[self.names.index(axle)] = PROCESS_NOISE["v_axle"]
        bias_step = BIAS_DRIFT * np.sqrt(self.sample_time)
        return np.r_[s, np.full(self.n_force, FORCE_NOISE), np.full(len(self.biased), bias_step)]

    def _build(self) -> None:
        # the symbolic functions are made on first use: a compiled library kept in
        # this process (:meth:`compile`) needs none of them
        self._measure: ca.Function | None = None
        self._rk4: ca.Function | None = None
        self._steps: dict[float, ca.Function] = {}
        # every function called through its buffer (no DM conversions), compiled or not
        self._calls: dict[str, BufferedFunction] = {}
        #: How the compiled library was obtained (:meth:`compile`), or None: CasADi's VM.
        self.build_info: library_cache.BuildInfo | None = None

    @functools.cached_property
    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(x, a, u): the filter's state, the forces (commands with a lag), the road inputs."""
        x = ca.SX.sym("x", self.n_truck + self.n_force + len(self.biased))
        return x, ca.SX.sym("a", self.model.n_a), ca.SX.sym("u", self.model.n_road)

    def _measurement(self) -> ca.Function:
        """(x, a, u) -> (the sensors' readings, their Jacobian in x)."""
        if self._measure is None:
            m, (x, a, u) = self.model, self._symbols
            nq, nt, nf = len(m.state_space_indices), self.n_truck, self.n_force
            p, v = m.full_coordinates(x[:nq], x[nq:nt])
            # with a lag the truck feels the force states; a is then the command
            force = x[nt : nt + nf] if nf else a
            y = signal_function(m, self.sensors)(p, v, u, force)
            offset = np.zeros((len(self.sensors), len(self.biased)))
            for j, name in enumerate(self.biased):
                offset[self.sensors.index(name), j] = 1.0
            y = y + ca.mtimes(ca.DM(offset), x[nt + nf :])
            # dense outputs: they are read through the buffer interface
            self._measure = ca.Function(
                "ekf_measure", [x, a, u], [y, ca.densify(ca.jacobian(y, x))]
            )
        return self._measure

    def _call(self, fn: ca.Function) -> BufferedFunction:
        if fn.name() not in self._calls or self._calls[fn.name()].fn is not fn:
            self._calls[fn.name()] = BufferedFunction(fn)
        return self._calls[fn.name()]

    def _rk4_function(self) -> ca.Function:
        """(x, a, r0, r_half, r1, h) -> (x after one RK4 step of h s, its Jacobian in x)."""
        if self._rk4 is None:
            x, a, _ = self._symbols
            r = [ca.SX.sym(name, self.model.n_road) for name in ("r0", "r_half", "r1")]
            h = ca.SX.sym("h")
            xn = rk4_step(lambda x_, u_, a_: self._rhs(x_, a_, u_), x, a, *r, h)
            self._rk4 = ca.Function(
                "ekf_rk4", [x, a, *r, h], [xn, ca.jacobian(xn, x)], {"cse": True}
            )
        return self._rk4

    def _rhs(self, x: ca.SX, a: ca.SX, u: ca.SX) -> ca.SX:
        """ẋ of the filter's state: the truck, the lagging forces, the (constant) biases."""
        m, nt, nf = self.model, self.n_truck, self.n_force
        nq = nt // 2
        force = x[nt : nt + nf] if nf else a
        parts = [m.state_space_rhs(x[:nq], x[nq:nt], u, force)]
        if nf:
            parts.append((a - force) / self.actuator_tau)
        parts.append(ca.SX.zeros(len(self.biased)))
        return ca.vertcat(*parts)

    def _step(self, duration: float) -> ca.Function:
        """(x, a, R) -> (x after ``duration`` s, its Jacobian): RK4, the force held, R the
        road inputs at the RK4 stage times (:meth:`stage_offsets`), one per column."""
        key = round(duration, 12)
        if key not in self._steps:
            n = self._rk4_steps(duration)
            h = duration / n
            x = ca.MX.sym("x", self._symbols[0].size1())
            a = ca.MX.sym("a", self.model.n_a)
            R = ca.MX.sym("R", self.model.n_road, 2 * n + 1)
            # the RK4 steps as calls of one function (the generated C compiles in
            # seconds), the Jacobian by the chain rule through them
            xn, F, rk4 = x, None, self._rk4_function()
            for i in range(n):
                xn, J = rk4(xn, a, R[:, 2 * i], R[:, 2 * i + 1], R[:, 2 * i + 2], h)
                F = J if F is None else ca.mtimes(J, F)
            name = f"ekf_step_{len(self._steps)}"
            self._steps[key] = ca.Function(
                name, [x, a, R], [xn, ca.densify(F)], ["x", "a", "R"], ["x_next", "F"]
            )
        return self._steps[key]

    def compile(self, latency: float = 0.0) -> library_cache.BuildInfo | None:
        """The prediction steps of a loop with ``latency`` and the measurement function
        as compiled C: one shared library, built once and cached on disk (kind
        ``"estimators"``), about six times as fast as CasADi's virtual machine.

        Returns how the library was obtained, or None where it cannot be built (no
        C compiler, a failed build: said once a process); the filter then goes on
        in the virtual machine, with the same numbers.
        """
        durations = sorted(self._durations(latency) | set(self._steps))
        definition = self.model.definition
        # the functions are made from the truck, the sensors, the lag, the biased
        # accelerometers and the prediction lengths alone
        key = (
            None
            if definition is None
            else ("ekf", definition, self.sensors, self.actuator_tau, self.biased, tuple(durations))
        )
        try:
            info, loaded = library_cache.kept(
                key, lambda: self._build_library(durations), kind="estimators"
            )
        except (CompilerNotFound, CompilationFailed, library_cache.CacheUnavailable) as exc:
            library_cache.say_not_compiled("the EKF", exc)
            self.prepare(latency)
            return None
        self._measure = loaded[0]
        self._steps.update(zip(durations, loaded[1:]))
        self.build_info = info
        return info

    def _build_library(self, durations: list[float]) -> tuple[library_cache.BuildInfo, list]:
        """The measurement and the prediction steps of ``durations``, built and loaded."""
        functions = [self._measurement()] + [self._step(d) for d in durations]
        source = library_cache.generated_source(functions, "ekf")
        return library_cache.build_and_load(
            lambda: library_cache.build_library(
                source, "ekf", library_cache.PLAIN_FLAGS, kind="estimators"
            ),
            lambda path: [ca.external(f.name(), str(path)) for f in functions],
        )

    @staticmethod
    def _rk4_steps(duration: float) -> int:
        return max(1, int(np.ceil(duration / MAX_STEP - 1e-9)))

    def stage_offsets(self, duration: float, start: float = 0.0) -> np.ndarray:
        """Times (s after the sample) at which a prediction over ``duration`` from
        ``start`` reads the road: every RK4 stage."""
        n = self._rk4_steps(duration)
        return start + np.linspace(0.0, duration, 2 * n + 1)

    def prepare(self, latency: float = 0.0) -> None:
        """Build the prediction steps a loop with ``latency`` uses, before it starts.

        They are built on first use otherwise, in the first sample (some
        10 ms: a deadline miss that no real controller, set up before the
        drive, would have).
        """
        for duration in self._durations(latency):
            self._step(duration)

    def _durations(self, latency: float) -> set[float]:
        """The lengths (s, rounded as :meth:`_step` keys them) a loop with ``latency`` predicts."""
        spans = {latency, self.sample_time - latency, self.sample_time}
        return {round(d, 12) for d in spans if d > 0}

    def reset(self) -> None:
        """Start at rest with a small uncertainty (the truck starts at equilibrium);
        the biases are unknown to :data:`BIAS_PRIOR`."""
        nq = self.n_truck // 2
        self.x = np.zeros(self.n_truck + self.n_force + len(self.biased))
        self.P = np.diag(
            np.r_[
                np.full(nq, 1e-6),
                np.full(nq, 1e-4),
                np.full(self.n_force, FORCE_PRIOR**2),
                np.full(len(self.biased), BIAS_PRIOR**2),
            ]
        )

    def correct(self, y: np.ndarray, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Take in measurements ``y`` taken under forces ``a`` (the commands, with an
        actuator lag) and road inputs ``u``."""
        y_hat, H = self._call(self._measurement())(self.x, a, u)
        S = H @ self.P @ H.T + self.R
        K = np.linalg.solve(S, H @ self.P).T
        self.x = self.x + K @ (np.asarray(y, dtype=float) - y_hat.ravel())
        I_KH = np.eye(self.x.size) - K @ H
        # Joseph form: P stays symmetric positive definite to rounding
        self.P = I_KH @ self.P @ I_KH.T + K @ self.R @ K.T
        return self.x

    def _advance(self, a: np.ndarray, road: RoadAt, duration: float, start: float = 0.0) -> None:
        R = _road_columns(road, self.stage_offsets(duration, start), self.model.n_road)
        xn, F = self._call(self._step(duration))(self.x, a, R)
        self.x = xn.ravel()
        # the process noise grows with the time it acts over
        self.P = F @ self.P @ F.T + self.Q * (duration / self.sample_time)

    def predict_split(
        self, a_old: np.ndarray, a_new: np.ndarray, latency: float, road: RoadAt
    ) -> None:
        """Advance one sample: ``a_old`` for ``latency`` s, then ``a_new``.

        ``road(offsets)`` gives the road inputs (rows) at those times after the
        sample; an array of four is a road held over the sample.
        """
        if latency > 0:
            self._advance(a_old, road, latency)
        self._advance(a_new, road, self.sample_time - latency, latency)

    def ahead(self, a: np.ndarray, road: RoadAt, duration: float) -> np.ndarray:
        """The estimate predicted ``duration`` s ahead (the filter itself unchanged)."""
        return self.ahead_through([(a, duration, 0.0)], road)

    def ahead_through(self, pieces, road: RoadAt) -> np.ndarray:
        """The estimate predicted through ``pieces`` of (command, duration, start after the
        sample), one after the other (the filter itself unchanged)."""
        x = self.x
        for a, duration, start in pieces:
            R = _road_columns(road, self.stage_offsets(duration, start), self.model.n_road)
            x = self._call(self._step(duration))(x, a, R)[0].ravel()
        return x

    def estimate(self) -> dict[str, float]:
        """The present estimate of the truck by state name (p1 … v11)."""
        return dict(zip(self.names, self.x[: self.n_truck].tolist()))
