"""Modal analysis of the linearised truck: frequencies, damping, shapes, the body of each."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.analysis.linearization import linearize
from suspension.plot_style import finish, new_figure
from suspension.tables import Table
from suspension.truck.model import COORDINATES, TruckModel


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
    table = Table(["#", "f [Hz]", "ζ [—]", "body (most energy)", "largest amplitudes (m, rad)"])
    for i, m in enumerate(mode_list, 1):
        order = np.argsort(-np.abs(m.shape))[:3]
        coords = ", ".join(f"{COORDINATES[j][0]} {abs(m.shape[j]):.2f}" for j in order)
        kind = "" if m.oscillatory else " (real)"
        table.add([i, f"{m.frequency_hz:.3f}", f"{m.damping:.4f}", m.body, coords + kind])
    return table


def _label_offsets(points: Sequence[tuple[float, float]]) -> list[tuple[int, int]]:
    """Text offsets (points) for labels at ``points`` (log frequency, damping): a point
    close to one labelled before takes the next free place around it."""
    places = [(6, 6), (6, -12), (-6, 6), (-6, -12), (6, 18), (6, -24), (-6, 18), (-6, -24)]
    out: list[tuple[int, int]] = []
    for i, (f, z) in enumerate(points):
        used = {
            out[j]
            for j in range(i)
            if abs(np.log10(f) - np.log10(points[j][0])) < 0.12 and abs(z - points[j][1]) < 0.12
        }
        out.append(next((p for p in places if p not in used), places[0]))
    return out


def plot_modes(mode_list: Sequence[Mode], path: str | None = None):
    """Frequency–damping map of every mode, and the shapes of the oscillatory ones.

    Left: each mode at its natural frequency and damping ratio, numbered as
    in :func:`modes_table` (real, overdamped modes as crosses at ζ = 1).
    Right: the shapes as a map, one row per oscillatory mode and one column
    per coordinate, each cell the normalised amplitude (real part; the
    largest is ±1), written in the cell where it is not negligible.
    """
    osc = [(i, m) for i, m in enumerate(mode_list, 1) if m.oscillatory]
    fig, axes = new_figure(
        path or None,
        nrows=1,
        ncols=2,
        figsize=(15, 0.9 + 0.42 * max(len(osc), 8)),
        gridspec_kw={"width_ratios": [1, 1.55]},
    )
    ax = axes[0]
    points = [(m.frequency_hz, min(m.damping, 1.0)) for m in mode_list]
    for (i, m), (f, z), (dx, dy) in zip(enumerate(mode_list, 1), points, _label_offsets(points)):
        ax.semilogx(f, z, "o" if m.oscillatory else "x", color="C0" if m.oscillatory else "C3")
        ax.annotate(
            f"{i} {m.body}" + ("" if m.oscillatory else " (real)"),
            (f, z),
            textcoords="offset points",
            xytext=(dx, dy),
            ha="left" if dx > 0 else "right",
            fontsize=8,
            color="black" if m.oscillatory else "C3",
        )
    ax.set_xlabel("natural frequency [Hz]")
    ax.set_ylabel("damping ratio ζ [—] (real modes at 1)")
    ax.set_ylim(-0.08, 1.12)
    ax.set_xlim(0.3, 30)
    ax.set_title("modes of the linearised truck (numbers as in the table)")
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    shapes = np.array([np.real(m.shape) for _, m in osc]).reshape(len(osc), len(COORDINATES))
    image = ax.imshow(shapes, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for r in range(shapes.shape[0]):
        for c in range(shapes.shape[1]):
            value = shapes[r, c]
            if abs(value) >= 0.05:  # the rest is noise on this scale
                colour = "white" if abs(value) > 0.6 else "black"
                ax.text(c, r, f"{value:.2f}", ha="center", va="center", fontsize=7, color=colour)
    ax.set_xticks(
        range(len(COORDINATES)),
        [f"{name}\n{_short(meaning)}\n[{unit}]" for name, meaning, unit in COORDINATES],
        fontsize=7,
    )
    ax.set_yticks(
        range(len(osc)), [f"{i}: {m.frequency_hz:.2f} Hz {m.body}" for i, m in osc], fontsize=8
    )
    ax.set_xlabel("coordinate (body, motion, unit of its amplitude)")
    ax.set_title("mode shapes (oscillatory modes)")
    ax.grid(False)
    fig.colorbar(image, ax=ax, label="normalised amplitude, real part [—]", shrink=0.9)
    return finish(fig, path or None)


def _short(meaning: str) -> str:
    """``"rear axle vertical displacement"`` -> ``"rear axle z"``: a tick's label."""
    return meaning.replace(" vertical displacement", " z").replace(" pitch angle", " pitch")
