"""Linear estimate of ride quality on a random road, from frequency responses.

For a linear model with road inputs (u_rear, u_front, u̇_rear, u̇_front), the
response of an output to an ISO 8608 road at speed v has the spectrum
|H_front(jω) + H_rear(jω) e^(−jωτ)|² · Gd(f/v)/v, with H including the jω of
the road velocity inputs and τ the wheelbase delay.  Integrating it gives
output RMS values in milliseconds — the design loop for weight sweeps; the
nonlinear closed-loop run is the check.
"""

from __future__ import annotations

import numpy as np

from suspension.lazy_modules import control
from suspension.metrics import ISO2631Weighting
from suspension.roads import ISO8608Road


def road_to_output_response(
    sys: control.StateSpace, frequencies_hz: np.ndarray, delay: float, road_offset: int
) -> np.ndarray:
    """Complex response of every output to the road profile, (n_out, n_freq).

    ``road_offset`` is the index of u_rear among the inputs; the four road
    inputs follow in the order of :data:`suspension.ROAD_INPUTS`.
    """
    w = 2 * np.pi * np.asarray(frequencies_hz)
    H = sys(1j * w) if sys.nstates else None  # (n_out, n_in, n_freq)
    H = np.asarray(H).reshape(sys.noutputs, sys.ninputs, -1)
    r = road_offset
    jw = 1j * w
    front = H[:, r + 1] + jw * H[:, r + 3]
    rear = H[:, r] + jw * H[:, r + 2]
    return front + rear * np.exp(-jw * delay)


def ride_rms(
    sys: control.StateSpace,
    road: ISO8608Road,
    *,
    wheelbase: float,
    weighted: dict[str, str] | None = None,
    f_min: float = 0.1,
    f_max: float = 60.0,
    n: int = 1500,
    road_offset: int | None = None,
) -> dict[str, float]:
    """RMS of every output of ``sys`` driven by ``road`` (an ISO8608Road).

    Parameters
    ----------
    sys : control.StateSpace
        Linear model (open or closed loop) with the four road inputs.
    road : ISO8608Road
        Gives the PSD and the speed.
    wheelbase : float
        The truck's (m): the rear wheel sees the road ``wheelbase / speed`` later.
    weighted : dict
        ``{output_name: "k" | "d"}``: outputs to weight with ISO 2631-1 first.
    """
    if road_offset is None:
        road_offset = list(sys.input_labels).index("u_rear")
    f = np.geomspace(f_min, f_max, n)
    H = road_to_output_response(sys, f, road.delay(wheelbase), road_offset)
    psd = road.psd(f / road.speed) / road.speed  # displacement PSD in time, m²/Hz
    out = {}
    for i, name in enumerate(sys.output_labels):
        mag2 = np.abs(H[i]) ** 2
        if weighted and name in weighted:
            mag2 = mag2 * ISO2631Weighting(weighted[name]).gain(f) ** 2
        out[name] = float(np.sqrt(np.trapezoid(mag2 * psd, f)))
    return out
