"""Modal analysis of the linearised truck: frequencies, damping, shapes, the body of each."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.analysis.linearization import linearize
from suspension.plot_style import finish, new_figure
from suspension.tables import Table
from suspension.truck.model import COORDINATE_NAMES, COORDINATES, TruckModel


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
