"""A side view of the truck drawn from its parameters: bodies, coordinates, force elements.

Horizontal positions are the model's own lever arms (``a13``, ``a34``, ``c35``,
``e37``, …), so a changed wheelbase or mount moves in the picture; the load body
is placed with the hinge and spring offsets ``az1``, ``az2``, ``ez1``, ``ez2``,
``hz``.  The model does not say how high the axles, the engine or the cabin sit
(only relative displacements enter the equations), so those heights are
schematic.  The front of the truck is on the right, driving to the right.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from suspension.plot_style import finish, new_figure
from suspension.truck.parameters import TruckParameters

# schematic heights (m): the equations use displacements only
WHEEL_RADIUS = 0.45
AXLE_Y = 0.5
CHASSIS_Y = 1.65
ENGINE_Y = 2.1
CABIN_BOTTOM, CABIN_TOP = 2.55, 3.75
SEAT_Y = 2.95

BODY_COLOURS = {
    "tyre": "#4d4d4d",
    "chassis": "#1f4e79",
    "engine": "#c55a11",
    "cabin": "#548235",
    "seat": "#7030a0",
    "load": "#b8860b",
}
ELEMENT_COLOUR = "#333333"
COORDINATE_COLOUR = "#c00000"


def _spring(ax, x: float, y0: float, y1: float, label: str, *, side: str = "right") -> None:
    """A zig-zag spring from (x, y0) to (x, y1) with its element number beside it."""
    turns = 6
    ends = 0.15 * (y1 - y0)
    ys = np.linspace(y0 + ends, y1 - ends, 2 * turns + 1)
    xs = x + 0.07 * np.array([0] + [(-1) ** k for k in range(1, 2 * turns)] + [0])
    ax.plot([x, x], [y0, y0 + ends], color=ELEMENT_COLOUR, lw=1.1)
    ax.plot(xs, ys, color=ELEMENT_COLOUR, lw=1.1)
    ax.plot([x, x], [y1 - ends, y1], color=ELEMENT_COLOUR, lw=1.1)
    dx, ha = (0.1, "left") if side == "right" else (-0.1, "right")
    ax.text(x + dx, 0.5 * (y0 + y1), label, ha=ha, va="center", fontsize=8, color=ELEMENT_COLOUR)


def _actuated_strut(ax, x: float, y0: float, y1: float, element: str) -> None:
    """The primary suspension: pneumatic spring, damper and the actuator beside them."""
    _spring(ax, x - 0.14, y0, y1, "", side="left")
    # damper: a cylinder and its rod
    mid = 0.5 * (y0 + y1)
    ax.plot([x + 0.05, x + 0.05], [y0, mid - 0.05], color=ELEMENT_COLOUR, lw=1.1)
    ax.add_patch(_rect(x - 0.01, mid - 0.12, 0.12, 0.2, "none", ELEMENT_COLOUR))
    ax.plot([x + 0.05, x + 0.05], [mid + 0.03, y1], color=ELEMENT_COLOUR, lw=1.1)
    # actuator: force arrows both ways
    xa = x + 0.22
    ax.annotate(
        "",
        xy=(xa, y1),
        xytext=(xa, y0),
        arrowprops={"arrowstyle": "<|-|>", "color": COORDINATE_COLOUR, "lw": 1.0},
    )
    ax.text(
        xa + 0.06,
        mid,
        f"{element}\nF{element} + u{element}",
        ha="left",
        va="center",
        fontsize=8,
        color=ELEMENT_COLOUR,
    )


def _rect(x: float, y: float, w: float, h: float, face: str, edge: str, alpha: float = 1.0):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, facecolor=face, edgecolor=edge, lw=1.3, alpha=alpha)


def _heave(ax, x: float, y: float, name: str) -> None:
    """A coordinate's upward arrow from the body's centre, named."""
    ax.plot(x, y, "o", color=COORDINATE_COLOUR, ms=3.5, zorder=6)
    ax.annotate(
        "",
        xy=(x, y + 0.35),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "color": COORDINATE_COLOUR, "lw": 1.2},
        zorder=6,
    )
    ax.text(x + 0.05, y + 0.3, name, color=COORDINATE_COLOUR, fontsize=9, fontweight="bold")


def _pitch(ax, x: float, y: float, name: str, side: str = "left") -> None:
    """A pitch coordinate: a curved arrow about the body's centre, named."""
    from matplotlib.patches import FancyArrowPatch

    sign = -1.0 if side == "left" else 1.0
    ax.add_patch(
        FancyArrowPatch(
            (x + sign * 0.3, y + 0.08),
            (x + sign * 0.08, y + 0.3),
            connectionstyle=f"arc3,rad={0.45 * sign}",
            arrowstyle="-|>",
            mutation_scale=9,
            color=COORDINATE_COLOUR,
            lw=1.1,
            zorder=6,
        )
    )
    ax.text(
        x + sign * 0.4,
        y + 0.3,
        name,
        ha="right" if side == "left" else "left",
        color=COORDINATE_COLOUR,
        fontsize=9,
        fontweight="bold",
    )


def draw_truck(parameters: TruckParameters | None = None, path: str | Path | None = None):
    """Draw the truck's side view with every body, coordinate and force element labelled.

    Parameters
    ----------
    parameters
        The truck to draw; the paper's truck when None.  The lever arms place the
        wheels, mounts, hinge and spring where the model has them.
    path
        Write the figure there (PNG or SVG by the suffix) and close it.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (closed when written to ``path``).
    """
    p = parameters if parameters is not None else TruckParameters()
    fig, ax = new_figure(path, nrows=1, ncols=1, figsize=(11.5, 5.8))
    x_rear, x_front = -p.a13, p.a23

    # road and driving direction
    ax.plot([-4.3, 4.6], [0, 0], color="#7f7f7f", lw=2)
    ax.annotate(
        "driving direction",
        xy=(4.5, -0.22),
        xytext=(2.9, -0.22),
        va="center",
        fontsize=8,
        arrowprops={"arrowstyle": "-|>", "color": "#7f7f7f"},
    )
    ax.text(-4.25, -0.22, "road height u(t − τ)  …  u(t)", fontsize=8, va="center")

    # bodies 1, 2: the axles with their tyres (elements 10, 20)
    from matplotlib.patches import Circle

    for x, body, coordinate, element in ((x_rear, 1, "p1", "10"), (x_front, 2, "p2", "20")):
        ax.add_patch(
            Circle((x, AXLE_Y), WHEEL_RADIUS, facecolor="#d9d9d9", edgecolor=BODY_COLOURS["tyre"])
        )
        _spring(ax, x - 0.2, 0.0, AXLE_Y, element, side="left")
        ax.text(x + 0.12, AXLE_Y - 0.3, f"body {body}", fontsize=8, color=BODY_COLOURS["tyre"])
        _heave(ax, x, AXLE_Y, coordinate)

    # body 3: the chassis (p3, p4) and the primary suspension 13, 23 with its actuators
    chassis_left, chassis_right = -p.az1 - 0.35, p.a53 + 0.3
    ax.add_patch(
        _rect(
            chassis_left,
            CHASSIS_Y - 0.07,
            chassis_right - chassis_left,
            0.14,
            "#bdd7ee",
            BODY_COLOURS["chassis"],
        )
    )
    ax.text(0.25, CHASSIS_Y - 0.3, "body 3: chassis", fontsize=8, color=BODY_COLOURS["chassis"])
    for x, element in ((x_rear, "13"), (x_front, "23")):
        _actuated_strut(ax, x, AXLE_Y + WHEEL_RADIUS, CHASSIS_Y - 0.07, element)
    _heave(ax, 0.0, CHASSIS_Y, "p3")
    _pitch(ax, 0.0, CHASSIS_Y, "p4")

    # body 4: the engine on mounts 34 (rear) and 43 (front)
    x_engine = p.a34 + p.b34
    ax.add_patch(
        _rect(
            p.a34 - 0.12,
            ENGINE_Y - 0.2,
            p.a43 - p.a34 + 0.24,
            0.4,
            "#f8cbad",
            BODY_COLOURS["engine"],
            alpha=0.85,
        )
    )
    for x, element, side in ((p.a34, "34", "left"), (p.a43, "43", "right")):
        _spring(ax, x, CHASSIS_Y + 0.07, ENGINE_Y - 0.2, element, side=side)
    ax.text(
        p.a43 + 0.08,
        ENGINE_Y - 0.17,
        "body 4:\nengine",
        fontsize=8,
        ha="right",
        color=BODY_COLOURS["engine"],
    )
    _heave(ax, x_engine, ENGINE_Y - 0.12, "p5")
    _pitch(ax, x_engine, ENGINE_Y - 0.2, "p6", side="right")

    # body 5: the cabin on mounts 35, 53; body 6: the seat on 56
    x_cabin = p.a35 + p.c35
    ax.add_patch(
        _rect(
            p.a35 - 0.15,
            CABIN_BOTTOM,
            p.a53 - p.a35 + 0.3,
            CABIN_TOP - CABIN_BOTTOM,
            "#e2efda",
            BODY_COLOURS["cabin"],
            alpha=0.9,
        )
    )
    for x, element, side in ((p.a35, "35", "left"), (p.a53, "53", "right")):
        _spring(ax, x, CHASSIS_Y + 0.07, CABIN_BOTTOM, element, side=side)
    ax.text(
        p.a53 - 0.2,
        CABIN_TOP + 0.08,
        "body 5: cabin",
        fontsize=8,
        ha="right",
        color=BODY_COLOURS["cabin"],
    )
    cabin_y = 0.5 * (CABIN_BOTTOM + CABIN_TOP) + 0.25
    _heave(ax, x_cabin + 0.45, cabin_y, "p7")
    _pitch(ax, x_cabin + 0.45, cabin_y - 0.1, "p8")
    x_seat = x_cabin - p.c56
    ax.add_patch(_rect(x_seat - 0.22, SEAT_Y, 0.44, 0.14, "#e4d4f4", BODY_COLOURS["seat"]))
    _spring(ax, x_seat, CABIN_BOTTOM, SEAT_Y, "56", side="left")
    ax.text(
        x_seat - 0.25,
        SEAT_Y + 0.2,
        "body 6: seat",
        fontsize=8,
        ha="right",
        color=BODY_COLOURS["seat"],
    )
    _heave(ax, x_seat, SEAT_Y + 0.14, "p9")

    # body 7: the load, hinged at the rear (az1, az2) and on spring 37 (a37)
    hinge = (-p.az1, CHASSIS_Y + p.az2)
    x_load, y_load = hinge[0] + p.ez1, CHASSIS_Y + p.hz
    load_bottom = hinge[1]
    load_top = y_load + (y_load - load_bottom)
    load_right = p.a37 + 0.3
    ax.add_patch(
        _rect(
            hinge[0] - 0.15,
            load_bottom,
            load_right - hinge[0] + 0.15,
            load_top - load_bottom,
            "#fff2cc",
            BODY_COLOURS["load"],
            alpha=0.9,
        )
    )
    ax.plot(*hinge, "o", ms=7, mfc="white", mec=BODY_COLOURS["load"], mew=1.5, zorder=5)
    ax.text(hinge[0] - 0.2, hinge[1] + 0.08, "hinge\n(λ)", fontsize=8, ha="right")
    # the load spring is short (az2 above the chassis centre): its number on a leader
    _spring(ax, p.a37, CHASSIS_Y + 0.07, load_bottom, "", side="right")
    ax.annotate(
        "37",
        xy=(p.a37 + 0.05, CHASSIS_Y + 0.11),
        xytext=(p.a37 + 0.45, CHASSIS_Y + 0.45),
        fontsize=8,
        color=ELEMENT_COLOUR,
        arrowprops={"arrowstyle": "-", "color": ELEMENT_COLOUR, "lw": 0.8},
    )
    ax.text(
        hinge[0] + 0.1,
        load_top - 0.25,
        "body 7: loading area + load",
        fontsize=8,
        color=BODY_COLOURS["load"],
    )
    _heave(ax, x_load, y_load, "p10")
    _pitch(ax, x_load, y_load - 0.1, "p11")

    ax.set_xlim(-4.4, 4.7)
    ax.set_ylim(-0.4, 4.1)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(
        "The truck of Simeon et al. (1994): 7 bodies, coordinates p1..p11 (red, from rest), "
        "force elements by number",
        fontsize=10,
    )
    return finish(fig, path)
