"""Plots of closed-loop frequency responses: the road's, with the limits marked, and the
actuator forces'."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scenarios.experiments.frequency import OUTPUTS, FrequencyResponse, static_wheel_loads
from suspension import TruckModel, defaults
from suspension.metrics import ISO2631Weighting
from suspension.plot_style import finish, new_figure, style_axes

#: Road sine (m) the travel and lift-off limits are drawn for.
LIMIT_SINE = 0.01
_LABELS = {key: (label, unit) for key, _, label, unit in OUTPUTS}


def _colours(names: Sequence[str]) -> dict[str, tuple]:
    """One colour per controller, passive black, from a qualitative map."""
    from matplotlib import colormaps

    palette = colormaps["tab10"].colors
    others = [n for n in names if n != "passive"]
    out = {"passive": (0.0, 0.0, 0.0)}
    out.update({n: palette[i % len(palette)] for i, n in enumerate(others)})
    return out


def plot_road_responses(
    responses: Sequence[FrequencyResponse],
    path=None,
    *,
    model: TruckModel | None = None,
    travel_limit: float = defaults.TRAVEL_LIMIT,
):
    """Road -> W_k seat acceleration, travel and dynamic tyre load of each controller.

    Lines: on the linearised truck; markers: measured on the nonlinear loop.
    The W_k weighting is drawn on the seat panel; the travel limit and the
    static wheel load (lift-off) as the response at which a :data:`LIMIT_SINE`
    road sine reaches them.
    """
    model = TruckModel() if model is None else model
    road, colour, keys, fig, axes, panels = _road_figure(responses, path)
    for r in road:
        for key in keys:
            ax = panels[key]
            style = dict(color=colour[r.controller])
            if r.route == "linear":
                ax.loglog(r.frequencies, r.magnitude(key), "-", lw=1.6, **style)
            else:
                ax.loglog(r.frequencies, r.magnitude(key), "o", ms=4, mfc="none", **style)
    seat = panels["seat_acc_wk"]
    f = np.geomspace(road[0].frequencies.min(), road[0].frequencies.max(), 200)
    wk = seat.twinx()
    wk.semilogx(f, ISO2631Weighting("k").gain(f), ":", color="0.5")
    wk.set_ylabel("|W_k| (dotted)", color="0.4")
    wk.set_ylim(0, 1.2)
    rear, front = static_wheel_loads(model)
    limits = {
        "travel_rear": (travel_limit, f"{1e3 * travel_limit:g} mm travel"),
        "travel_front": (travel_limit, f"{1e3 * travel_limit:g} mm travel"),
        "tyre_load_rear": (rear, f"lift-off ({rear / 1e3:.0f} kN static load)"),
        "tyre_load_front": (front, f"lift-off ({front / 1e3:.0f} kN static load)"),
    }
    for key, (value, what) in limits.items():
        panels[key].axhline(value / LIMIT_SINE, color="crimson", ls="--", lw=1)
        panels[key].annotate(
            f"{what} at a {1e3 * LIMIT_SINE:g} mm road sine",
            (0.02, value / LIMIT_SINE),
            xycoords=("axes fraction", "data"),
            va="bottom",
            fontsize=8,
            color="crimson",
        )
    for key in keys:
        label, unit = _LABELS[key]
        panels[key].set_title(label)
        panels[key].set_ylabel(f"{unit} per m of road")
    _road_legend(axes, road, colour)
    fig.suptitle("Closed-loop response to the road (rear wheel one wheelbase behind)")
    return finish(fig, path)


def _road_figure(responses: Sequence[FrequencyResponse], path):
    """(road responses, colours, output keys, figure, axes, panel by key) of a road figure:
    one panel per output, 3 × 2, the last cell kept for the legend."""
    road = [r for r in responses if r.input == "road"]
    colour = _colours(list(dict.fromkeys(r.controller for r in road)))
    keys = [key for key, _, _, _ in OUTPUTS]
    fig, axes = new_figure(path, nrows=3, ncols=2, figsize=(12, 11), sharex=True)
    return road, colour, keys, fig, axes, dict(zip(keys, axes.ravel()))


def _road_legend(axes, road: Sequence[FrequencyResponse], colour: dict) -> None:
    """The legend of a road figure in its bottom-right cell, the axes finished."""
    # the panel above the legend carries its column's scale
    axes[-1, 0].set_xlabel("frequency [Hz]")
    axes[-2, 1].set_xlabel("frequency [Hz]")
    axes[-2, 1].tick_params(labelbottom=True)
    legend = axes.ravel()[-1]
    legend.axis("off")
    linear = {r.controller for r in road if r.route == "linear"}
    for name in dict.fromkeys(r.controller for r in road):  # a line, or circles only
        style = "-" if name in linear else "o"
        legend.plot([], [], style, color=colour[name], lw=2, mfc="none", label=name)
    legend.plot([], [], "k-", label="on the linearised truck")
    legend.plot([], [], "ko", mfc="none", label="measured on the nonlinear loop")
    legend.legend(loc="center", fontsize=10, frameon=False)
    style_axes(*axes.ravel()[:-1])


def plot_road_phases(responses: Sequence[FrequencyResponse], path=None):
    """The phase of each road response (:func:`plot_road_responses`' magnitudes): each
    output against the road under the front wheel, unwrapped along the lines; lines on
    the linearised truck, circles measured on the nonlinear loop."""
    road, colour, keys, fig, axes, panels = _road_figure(responses, path)
    for r in road:
        for key in keys:
            marker = "-" if r.route == "linear" else "o"
            panels[key].semilogx(
                r.frequencies, r.phase(key), marker, color=colour[r.controller], ms=4, mfc="none"
            )
    for key in keys:
        label, _ = _LABELS[key]
        panels[key].set_title(label)
        panels[key].set_ylabel("phase [deg]")
    _road_legend(axes, road, colour)
    fig.suptitle("Phase of the closed-loop response to the road (against the front wheel's)")
    return finish(fig, path)


def plot_force_responses(responses: Sequence[FrequencyResponse], path=None):
    """Actuator force (added to the command) -> W_k seat acceleration, travel and dynamic
    tyre load at that actuator's axle: lines on the linearised truck, circles measured."""
    forces = [r for r in responses if r.input.startswith("force")]
    inputs = list(dict.fromkeys(r.input for r in forces))
    names = list(dict.fromkeys(r.controller for r in forces))
    colour = _colours(names)
    linear = {r.controller for r in forces if r.route == "linear"}
    fig, axes = new_figure(
        path, nrows=3, ncols=len(inputs), figsize=(6 * len(inputs), 9), sharex=True, squeeze=False
    )
    for column, source in enumerate(inputs):
        side = "rear" if source.endswith("13") else "front"
        keys = ("seat_acc_wk", f"travel_{side}", f"tyre_load_{side}")
        for row, key in enumerate(keys):
            ax = axes[row, column]
            for r in forces:
                if r.input != source:
                    continue
                first = row == 0 and (r.route == "linear" or r.controller not in linear)
                style = "-" if r.route == "linear" else "o"
                ax.loglog(
                    r.frequencies,
                    r.magnitude(key),
                    style,
                    color=colour[r.controller],
                    ms=4,
                    mfc="none",
                    label=r.controller if first else None,
                )
            label, unit = _LABELS[key]
            ax.set_title(f"{source} → {label}")
            ax.set_ylabel(f"{unit} per N")
        axes[-1, column].set_xlabel("frequency [Hz]")
    style_axes(*axes.ravel())
    fig.suptitle(
        "Closed-loop response to a force added to each actuator's command "
        "(lines: linearised truck; circles: measured)"
    )
    return finish(fig, path)
