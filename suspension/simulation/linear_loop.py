"""The closed loop of a linear controller as one compiled run.

A controller that is a discrete linear system on its measurements
(:class:`~suspension.simulation.engine.LinearFeedback`) needs no Python
between samples.  One CasADi function does a whole sample of the realistic
loop: the measured signals from the plant's state, the sensors' bias and
noise (drawn for the whole run up front, from the run's seed), the law and
its force limit, the commands waiting out the latency, and RK4 over the
sample's output intervals with the actuator's lag and rate limit as plant
states.  Its C (CasADi's code generator) and a small driver that calls it
once per sample are compiled once into a shared library, cached on disk
(:mod:`suspension.codegen.library_cache`, kind ``"loops"``), and a run is one
call per few thousand samples.  Without a C compiler the same function runs
sample by sample in CasADi's virtual machine: the same numbers, slower.

The function is built from the same pieces as the per-sample engine
(:func:`~suspension.simulation.fixed_step.rk4_step`, the signal catalogue,
the plant's state-space form), so the compiled run and the Python-sampled
one agree to round-off (tested to 1e-9 on every built-in linear design).
"""

from __future__ import annotations

import ctypes
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.hardware.actuator import Actuator
from suspension.simulation import loop_library
from suspension.simulation.buffered_function import BufferedFunction
from suspension.simulation.engine import LinearFeedback
from suspension.simulation.rk4 import plant_rhs, rk4_step
from suspension.truck.model import TruckModel
from suspension.truck.signals import signal_function

#: Samples per call of the compiled run: between calls a Ctrl-C is looked at.
CHUNK = 2500
#: Whether runs use the compiled library (False: CasADi's virtual machine, for tests).
USE_C = True


@dataclass(frozen=True)
class LoopLayout:
    """What fixes the structure of a sample: the same layout, the same compiled function.

    Attributes
    ----------
    hold : int
        Output intervals per sample.
    h : float
        Runge–Kutta step (s).
    substeps : int
        Runge–Kutta steps per output interval.
    measurements : tuple of str
        The law's measured signals.
    n_c : int
        The law's state size.
    actuator : Actuator or None
        The dynamic actuator (its forces are plant states); None: the command acts as it is.
    delay : int
        Output intervals between a sample and its command taking effect.
    """

    hold: int
    h: float
    substeps: int
    measurements: tuple[str, ...]
    n_c: int
    actuator: Actuator | None
    delay: int

    @property
    def queue(self) -> int:
        """Commands kept from earlier samples: the oldest is still acting at a sample's start."""
        return self.delay // self.hold + 1


@dataclass
class LinearLoopRun:
    """What a compiled run hands back, per output interval and per sample.

    Attributes
    ----------
    states : ndarray
        Plant state at every output time but the first, (n_intervals, n_x) (actuator
        forces last, with a dynamic actuator).
    commands : ndarray
        Each sample's command before the force limit, (n_samples, n_a).
    measured : ndarray
        Each sample's measurements as the law read them, (n_samples, n_y).
    law_states : ndarray
        The law's state at each sample before its update, (n_samples, n_c).
    signals : ndarray
        The full coordinates and velocities and ``model.signals_kkt``'s outputs stacked,
        at every output time but the first, (n_intervals, n) (:func:`result_signals`
        takes them apart).
    """

    states: np.ndarray
    commands: np.ndarray
    measured: np.ndarray
    law_states: np.ndarray
    signals: np.ndarray


class NonFiniteCommand(ValueError):
    """The law's command at a sample is not finite (the plant has left the model's range)."""

    def __init__(self, sample: int, command: np.ndarray) -> None:
        super().__init__(sample, command)
        self.sample, self.command = sample, command


#: Sample functions per truck: {model: {layout: function}}.
_SAMPLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def parameters(law: LinearFeedback, force_limit: float, bias, sigma) -> np.ndarray:
    """The sample function's parameter vector: the law, the force limit, the sensors."""
    mats = (law.A, law.B, law.C, law.D, law.E, law.F)
    return np.concatenate([M.ravel(order="F") for M in mats] + [[force_limit], bias, sigma])


def sample_function(model: TruckModel, layout: LoopLayout) -> ca.Function:
    """(s, U, z, P) -> (s⁺, X, command, y): one sample of the loop.

    s = (plant x, law x_c, the last ``layout.queue`` commands, oldest first);
    U the road inputs at every half step of the sample; z the sample's
    standard-normal draws; P :func:`parameters`.  X is the plant state at
    the sample's output times, the command is the law's before the force
    limit, y what the law read.  Built once per truck and layout.
    """
    functions = _SAMPLES.setdefault(model, {})
    if layout not in functions:
        functions[layout] = _build_sample(model, layout)
    return functions[layout]


def prepare(model: TruckModel, layout: LoopLayout) -> None:
    """Build ``layout``'s sample function and compile (or load) its library, ahead of a run."""
    fn = sample_function(model, layout)
    if USE_C:
        loop_library.load(model, layout, fn)


def _build_sample(model: TruckModel, layout: LoopLayout) -> ca.Function:
    nq, n_a, n_c = len(model.state_space_indices), model.n_a, layout.n_c
    ny, hold, queue = len(layout.measurements), layout.hold, layout.queue
    n_x = 2 * nq + (n_a if layout.actuator is not None else 0)
    steps = hold * layout.substeps
    # one Runge–Kutta step and the full coordinates as functions of their own: the
    # generated C calls them, and compiles in a second
    xs, a_s, us = ca.SX.sym("x", n_x), ca.SX.sym("a", n_a), ca.SX.sym("U", model.n_road, 3)
    f = plant_rhs(model, layout.actuator)
    step = ca.Function(
        "rk4_step",
        [xs, a_s, us],
        [rk4_step(f, xs, a_s, us[:, 0], us[:, 1], us[:, 2], layout.h)],
        {"cse": True},
    )
    coordinates = ca.Function(
        "coordinates", [xs], list(model.full_coordinates(xs[:nq], xs[nq : 2 * nq])), {"cse": True}
    )
    s = ca.MX.sym("s", n_x + n_c + queue * n_a)
    U = ca.MX.sym("U", model.n_road, 2 * steps + 1)
    z = ca.MX.sym("z", ny)
    shapes = [(n_c, n_c), (n_c, ny), (n_a, n_c), (n_a, ny), (n_c, n_a), (n_c, n_a)]
    P = ca.MX.sym("P", sum(r * c for r, c in shapes) + 1 + 2 * ny)
    mats, i = [], 0
    for r, c in shapes:
        mats.append(ca.reshape(P[i : i + r * c], r, c))
        i += r * c
    A, B, C, D, E, F = mats
    limit = P[i]
    bias, sigma = (P[i + 1 : i + 1 + ny], P[i + 1 + ny :]) if ny else (ca.MX(0, 1), ca.MX(0, 1))
    x, xc = s[:n_x], s[n_x : n_x + n_c]
    commands = ca.reshape(s[n_x + n_c :], n_a, queue)  # c[n−queue] … c[n−1]
    # the force acting as the sample is taken: the actuator's, or the command in effect
    force = x[2 * nq :] if layout.actuator is not None else commands[:, 0]
    p, v = coordinates(x)
    y = signal_function(model, layout.measurements)(p, v, U[:, 0], force) if ny else ca.MX(0, 1)
    y = (y + bias) + sigma * z  # as the sensors read it (the same sums, the same order)
    command = ca.mtimes(C, xc) + ca.mtimes(D, y)
    a = ca.fmin(ca.fmax(command, -limit), limit)
    a_prev = commands[:, queue - 1]
    xc_next = ca.mtimes(A, xc) + ca.mtimes(B, y) + ca.mtimes(E, a) + ca.mtimes(F, a_prev)
    waiting = ca.horzcat(commands, a)
    # interval i of the sample gets the command of the sample delay − i intervals back
    late = layout.delay % hold
    outputs, reported = [], []
    for j in range(steps):
        acting = waiting[:, 0] if j // layout.substeps < late else waiting[:, 1]
        x = step(x, acting, U[:, 2 * j : 2 * j + 3])
        if (j + 1) % layout.substeps == 0:
            outputs.append(x)
            # what the result reports at this output time, under the force acting on
            # the interval that ends here (the actuator's own, with one)
            p, v = coordinates(x)
            force = x[2 * nq :] if layout.actuator is not None else acting
            reported.append(ca.vertcat(p, v, *model.signals_kkt(p, v, U[:, 2 * j + 2], force)))
    return ca.Function(
        "closed_loop_sample",
        [s, U, z, P],
        [
            ca.vertcat(x, xc_next, ca.vec(waiting[:, 1:])),
            ca.horzcat(*outputs),
            command,
            y,
            ca.horzcat(*reported),
        ],
        ["s", "U", "z", "P"],
        ["s_next", "X", "command", "y", "signals"],
    )


def result_signals(model: TruckModel, stacked: np.ndarray) -> list[np.ndarray]:
    """(p, v, w, λ, F, g, Gv) on N points from their stack (N, n) as the sample function
    reports them: the full coordinates and velocities (N, 11), then ``model.signals_kkt``'s
    outputs as it gives them on N points (each (size, N))."""
    n = model.n_p
    parts = [stacked[:, :n], stacked[:, n : 2 * n]]
    fn, i = model.signals_kkt, 2 * n
    for k in range(fn.n_out()):
        size = fn.nnz_out(k)
        parts.append(stacked[:, i : i + size].T)
        i += size
    return parts


def reported_at(model: TruckModel, x: np.ndarray, u: np.ndarray, force: np.ndarray) -> np.ndarray:
    """What the sample function reports at an output time, for one state ``x`` (the start)."""
    nq = len(model.state_space_indices)
    p, v = model.full_coordinates(x[:nq], x[nq : 2 * nq])
    values = [p, v, *model.signals_kkt(p, v, u, force)]
    return np.concatenate([np.asarray(value, dtype=float).ravel(order="F") for value in values])


def run_loop(
    model: TruckModel,
    layout: LoopLayout,
    s0: np.ndarray,
    U: np.ndarray,
    draws: np.ndarray,
    P: np.ndarray,
    n_samples: int,
    check: Callable[[], None] | None = None,
) -> LinearLoopRun:
    """``n_samples`` samples of the loop from state ``s0``.

    ``U`` holds the road inputs at every half step of the run (n_road rows),
    ``draws`` the standard normals of every sample (n_samples, n_y), ``P``
    :func:`parameters`; ``check`` is called between chunks of samples (a
    Ctrl-C stops the run there).

    Raises
    ------
    NonFiniteCommand
        At the first sample whose command is not finite.
    """
    fn = sample_function(model, layout)
    n_s, n_x, n_k = fn.nnz_in(0), fn.size1_out(1), fn.size1_out(4)
    ny, n_a, n_c = len(layout.measurements), model.n_a, layout.n_c
    intervals = n_samples * layout.hold
    out = LinearLoopRun(
        np.zeros((intervals, n_x)),
        np.zeros((n_samples, n_a)),
        np.zeros((n_samples, ny)),
        np.zeros((n_samples, n_c)),
        np.zeros((intervals, n_k)),
    )
    U = np.asfortranarray(U, dtype=float)
    draws = np.ascontiguousarray(draws, dtype=float).reshape(n_samples, ny)
    P = np.ascontiguousarray(P, dtype=float)
    state = np.array(s0, dtype=float)
    run = loop_library.load(model, layout, fn) if USE_C else None
    stride = 2 * layout.hold * layout.substeps
    if run is None:
        _run_in_casadi(fn, layout, state, U, draws, P, out, stride, check)
        return out
    w, iw = np.zeros(max(fn.sz_w(), 1)), np.zeros(max(fn.sz_iw(), 1), dtype=np.int64)
    s_next = np.zeros(n_s)

    def pointer(a: np.ndarray, offset: int = 0):
        return ctypes.c_void_p(a.ctypes.data + offset * a.itemsize)

    for k in range(0, n_samples, CHUNK):
        if check is not None:
            check()
        n = min(CHUNK, n_samples - k)
        code = run(
            ctypes.c_longlong(n),
            pointer(state),
            pointer(U, k * stride * model.n_road),
            pointer(draws, k * ny),
            pointer(P),
            pointer(out.states, k * layout.hold * n_x),
            pointer(out.commands, k * n_a),
            pointer(out.measured, k * ny),
            pointer(out.law_states, k * n_c),
            pointer(out.signals, k * layout.hold * n_k),
            pointer(s_next),
            pointer(w),
            pointer(iw),
        )
        if code > 0:
            bad = k + code - 1
            raise NonFiniteCommand(bad, out.commands[bad].copy())
        if code < 0:
            raise RuntimeError(f"the compiled closed loop failed at sample {k - code - 1}")
    return out


def _run_in_casadi(fn, layout, state, U, draws, P, out: LinearLoopRun, stride, check) -> None:
    """The same samples through CasADi's virtual machine, one call each."""
    sample = BufferedFunction(fn)
    n_x, n_c, hold = out.states.shape[1], layout.n_c, layout.hold
    for k in range(out.commands.shape[0]):
        if check is not None:
            check()
        out.law_states[k] = state[n_x : n_x + n_c]
        state, X, command, y, signals = sample(
            state, U[:, k * stride : (k + 1) * stride + 1], draws[k], P
        )
        state = state.ravel()
        out.states[k * hold : (k + 1) * hold] = X.T
        out.signals[k * hold : (k + 1) * hold] = signals.T
        out.commands[k] = command.ravel()
        out.measured[k] = y.ravel()
        if not np.all(np.isfinite(command)):
            raise NonFiniteCommand(k, out.commands[k].copy())
