"""Frequency responses of the nonlinear truck measured by sine runs, against the linear ones."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from suspension.lazy_modules import control
from suspension.plot_style import finish, new_figure, style_axes
from suspension.truck.model import TruckModel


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
    from suspension.simulation.simulator import simulate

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
