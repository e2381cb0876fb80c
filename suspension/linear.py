"""Linearisation of the truck at its static equilibrium, and modal analysis.

The linear model is the state-space form (p10 and λ eliminated): 20 states,
no spurious constraint modes, with exact Jacobians of the symbolic model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from .model import COORDINATE_NAMES, COORDINATES, ROAD_INPUTS, TruckModel
from .plotting import finish, new_figure, style_axes
from .signals import check_signals, signal_function
from .tables import Table

DEFAULT_OUTPUTS: tuple[str, ...] = (
    "seat_acc",
    "cabin_acc",
    "chassis_acc",
    "chassis_pitch_acc",
    "x13",
    "x23",
    "tyre_force_rear",
    "tyre_force_front",
)


def state_names(model: TruckModel) -> list[str]:
    """Names of the 20 states: q = (p1..p9, p11) then their velocities."""
    q = [COORDINATE_NAMES[i] for i in model.state_space_indices]
    return q + ["v" + n[1:] for n in q]


def input_names(model: TruckModel, road: bool = True) -> list[str]:
    """Actuator inputs ``a13``, ... then, if ``road``, the four road inputs."""
    names = [f"a{e}" for e in model.actuators]
    return names + (list(ROAD_INPUTS) if road else [])


def linearize(
    model: TruckModel,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    road_inputs: bool = True,
    name: str = "truck",
) -> control.StateSpace:
    """The truck linearised at rest as a python-control ``StateSpace``.

    Parameters
    ----------
    model : TruckModel
        The plant (its actuator choice sets the force inputs).
    outputs : sequence of str
        Signal names from :mod:`suspension.signals` (e.g. ``"seat_acc"``,
        ``"x13"``, ``"tyre_force_rear"``, ``"p9"``, ``"v3"``).
    road_inputs : bool
        Include the road inputs (u_rear, u_front, u_rear_dot, u_front_dot)
        after the actuator forces.
    name : str
        Name of the system.

    Returns
    -------
    control.StateSpace
        With named states, inputs and outputs (SI units).
    """
    if isinstance(outputs, str):
        outputs = (outputs,)
    try:
        outputs = check_signals(model, outputs)
    except ValueError as exc:
        raise ValueError(f"outputs: {exc}") from None
    keep = list(model.state_space_indices)
    nq = len(keep)
    q, qd = ca.SX.sym("q", nq), ca.SX.sym("qd", nq)
    u, a = ca.SX.sym("u", model.n_road), ca.SX.sym("a", model.n_a)
    p, v = model.full_coordinates(q, qd)
    x = ca.vertcat(q, qd)
    inputs = ca.vertcat(a, u) if road_inputs else a
    f = model.state_space_rhs(q, qd, u, a)
    y = signal_function(model, outputs)(p, v, u, a)
    jac = ca.Function(
        "linearization",
        [x, u, a],
        [ca.jacobian(f, x), ca.jacobian(f, inputs), ca.jacobian(y, x), ca.jacobian(y, inputs)],
    )
    A, B, C, D = (
        np.array(m) for m in jac(np.zeros(2 * nq), np.zeros(model.n_road), np.zeros(model.n_a))
    )
    return control.ss(
        A,
        B,
        C,
        D,
        name=name,
        states=state_names(model),
        inputs=input_names(model, road_inputs),
        outputs=list(outputs),
    )


@dataclass(frozen=True)
class Mode:
    """One mode of the linearised truck."""

    frequency_hz: float  # undamped natural frequency
    damping: float  # damping ratio ζ (1 or more: overdamped / real)
    eigenvalue: complex
    shape: np.ndarray  # normalised coordinate amplitudes (|max| = 1), p1..p11
    body: str  # body carrying most of the mode's kinetic energy
    oscillatory: bool


BODIES = ("rear axle", "front axle", "chassis", "engine", "cabin", "seat", "load")
_BODY_OF_COORD = np.array([0, 1, 2, 2, 3, 3, 4, 4, 5, 6, 6])


def modes(model: TruckModel) -> list[Mode]:
    """Natural frequencies, damping ratios and shapes of the linearised truck.

    Complex pairs appear once.  Each mode is named by the body with the largest
    share of the mode's kinetic energy ½ Σ m_i |v_i|² (the shape is the full
    coordinate vector, p10 included).
    """
    sys = linearize(model, outputs=("p1",), road_inputs=False)
    eigval, eigvec = np.linalg.eig(sys.A)
    nq = sys.nstates // 2
    # full coordinates of a small displacement δq: p = J δq (p10 from the constraint)
    qs = ca.SX.sym("q", nq)
    J = np.array(
        ca.Function("J", [qs], [ca.jacobian(model.full_coordinates(qs, ca.SX.zeros(nq))[0], qs)])(
            np.zeros(nq)
        )
    )
    masses = np.array(model.parameters.masses)
    out = []
    for lam, vec in zip(eigval, eigvec.T):
        if lam.imag < -1e-9:
            continue  # the conjugate of a pair already listed
        shape = J @ vec[:nq]
        energy = masses * np.abs(lam * shape) ** 2
        per_body = np.zeros(len(BODIES))
        np.add.at(per_body, _BODY_OF_COORD, energy)
        wn = abs(lam)
        zeta = -lam.real / wn if wn > 0 else 1.0
        big = shape[np.argmax(np.abs(shape))]
        out.append(
            Mode(
                frequency_hz=wn / (2 * np.pi),
                damping=float(zeta),
                eigenvalue=complex(lam),
                shape=np.real_if_close(shape / big),
                body=BODIES[int(np.argmax(per_body))],
                oscillatory=bool(abs(lam.imag) > 1e-9),
            )
        )
    return sorted(out, key=lambda m: m.frequency_hz)


def modes_table(mode_list: Sequence[Mode]) -> Table:
    """The modes as a :class:`~suspension.tables.Table` (``.text()``, ``.markdown()``)."""
    table = Table(["#", "f [Hz]", "zeta", "body", "dominant coordinates"])
    for i, m in enumerate(mode_list, 1):
        order = np.argsort(-np.abs(m.shape))[:3]
        coords = ", ".join(f"{COORDINATES[j][0]} {abs(m.shape[j]):.2f}" for j in order)
        kind = "" if m.oscillatory else " (real)"
        table.add([i, f"{m.frequency_hz:.3f}", f"{m.damping:.4f}", m.body, coords + kind])
    return table


def plot_modes(mode_list: Sequence[Mode], path: str | None = None):
    """Frequency–damping map and the shapes of the oscillatory modes."""
    osc = [m for m in mode_list if m.oscillatory]
    fig, axes = new_figure(
        path or None, nrows=1, ncols=2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [1, 1.6]}
    )
    ax = axes[0]
    for m in mode_list:
        ax.semilogx(
            m.frequency_hz,
            min(m.damping, 1.5),
            "o" if m.oscillatory else "x",
            color="C0" if m.oscillatory else "C3",
        )
        if m.oscillatory:
            ax.annotate(
                m.body,
                (m.frequency_hz, m.damping),
                fontsize=7,
                textcoords="offset points",
                xytext=(4, 3),
            )
    ax.set_xlabel("natural frequency [Hz]")
    ax.set_ylabel("damping ratio ζ (real modes clipped at 1.5)")
    ax.set_title("modes of the linearised truck")
    ax = axes[1]
    width = 0.8 / max(len(osc), 1)
    for k, m in enumerate(osc):
        ax.bar(
            np.arange(11) + k * width,
            np.real(m.shape),
            width,
            label=f"{m.frequency_hz:.2f} Hz {m.body}",
        )
    ax.set_xticks(np.arange(11) + 0.4, COORDINATE_NAMES)
    ax.set_ylabel("normalised amplitude (real part)")
    ax.set_title("mode shapes")
    ax.legend(fontsize=7, ncol=2)
    axes[0].grid(True, which="both", alpha=0.3)
    ax.grid(True, alpha=0.3)
    return finish(fig, path or None)


def nonlinear_frequency_response(
    model: TruckModel,
    frequencies_hz: Sequence[float],
    *,
    actuator: int = 0,
    output: str = "seat_acc",
    amplitude: float = 500.0,
    periods: int = 12,
    settle_periods: int = 8,
) -> np.ndarray:
    """Frequency response from one actuator force to an output, estimated from
    nonlinear sine runs on a flat road.

    For each frequency the truck is driven by a = amplitude·sin(ωt) for
    ``settle_periods`` periods (at least 2 s) and then ``periods`` more
    (state-space form, tight tolerance);
    amplitude and phase of the output come from a least-squares fit of
    sin/cos over the last ``periods`` periods.  Returns complex gains.
    """
    from .simulation import simulate

    out = []
    for f in frequencies_hz:
        w = 2 * np.pi * f
        T = 1.0 / f
        settle = max(settle_periods * T, 2.0)  # lets the lightly damped engine mode decay
        t_end = settle + periods * T
        dt = T / 40

        def force(t, w=w):
            return ca.vertcat(
                *[amplitude * ca.sin(w * t) if i == actuator else 0 * t for i in range(model.n_a)]
            )

        res = simulate(
            model, None, t_end, "state-space", forces=force, rtol=1e-9, atol=1e-11, dt_out=dt
        )
        y = res[output]
        k = res.t >= settle - 1e-12
        basis = np.column_stack([np.sin(w * res.t[k]), np.cos(w * res.t[k]), np.ones(k.sum())])
        (s, c, _), *_ = np.linalg.lstsq(basis, y[k], rcond=None)
        out.append((s + 1j * c) / amplitude)  # y ≈ Re(H a e^{jωt}) with a = −j·amp·e^{jωt}
    return np.array(out)


def plot_bode_check(
    sys: control.StateSpace,
    frequencies_hz,
    nonlinear: np.ndarray,
    input_name: str,
    output_name: str,
    path: str | None = None,
):
    """Bode plot of the linear model with the nonlinear sine-run estimates on top."""
    f = np.geomspace(0.2, 30, 400)
    H = np.asarray(sys[output_name, input_name](2j * np.pi * f)).ravel()
    fig, (ax1, ax2) = new_figure(path or None, nrows=2, ncols=1, sharex=True, figsize=(8, 6))
    ax1.loglog(f, np.abs(H), label="linear model")
    ax1.loglog(frequencies_hz, np.abs(nonlinear), "o", label="nonlinear sine runs")
    ax2.semilogx(f, np.degrees(np.unwrap(np.angle(H))), label="linear model")
    ph = np.degrees(np.angle(nonlinear))
    ref = np.degrees(
        np.unwrap(
            np.angle(
                np.asarray(
                    sys[output_name, input_name](2j * np.pi * np.asarray(frequencies_hz))
                ).ravel()
            )
        )
    )
    ax2.semilogx(
        frequencies_hz, ph + 360 * np.round((ref - ph) / 360), "o", label="nonlinear sine runs"
    )
    ax1.set_ylabel(f"|{output_name} / {input_name}|")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    style_axes(ax1, ax2)
    ax1.set_title(f"{input_name} → {output_name}: linearisation against the nonlinear truck")
    return finish(fig, path or None)
