"""Ride quality: ISO 2631-1 frequency weightings and the ride scorecard.

The weighting is one object for two uses: a SciPy filter for measuring the
weighted acceleration of a simulation, and a python-control state-space
system for use as a design weight — so the metric and the weight agree.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from suspension.defaults import TRAVEL_LIMIT
from suspension.lazy_modules import control, lazy_module
from suspension.simulation.result import SimulationResult
from suspension.truck.end_stops import CONTACT_THRESHOLD, EndStops

#: SciPy's signal package (half a second to import), loaded when first used.
sps = lazy_module("scipy.signal")

#: Corner frequencies (Hz) and quality factors of ISO 2631-1:1997, Annex A.
ISO2631_PARAMETERS: dict[str, dict[str, float]] = {
    # vertical, seated/standing/recumbent: comfort and health
    "k": {
        "f1": 0.4,
        "f2": 100.0,
        "f3": 12.5,
        "f4": 12.5,
        "Q4": 0.63,
        "f5": 2.37,
        "Q5": 0.91,
        "f6": 3.35,
        "Q6": 0.91,
    },
    # horizontal
    "d": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63},
}


class ISO2631Weighting:
    """ISO 2631-1 frequency weighting W_k (vertical) or W_d (horizontal).

    H(s) = H_h H_l H_t H_s: band limiting (2nd-order Butterworth high pass at
    f1 and low pass at f2), the acceleration–velocity transition H_t and the
    upward step H_s (W_k only), from the standard's analytic definitions.

    Parameters
    ----------
    kind : {"k", "d"}
        Which weighting.
    band_limiting : bool
        Include the band-limiting filters (the metric does; a design weight
        usually leaves them out, keeping the weight proper and non-stiff).
    """

    def __init__(self, kind: str = "k", band_limiting: bool = True) -> None:
        if kind not in ISO2631_PARAMETERS:
            raise ValueError(f"kind must be one of {sorted(ISO2631_PARAMETERS)}, got {kind!r}")
        self.kind = kind
        self.band_limiting = bool(band_limiting)

    def sections(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """H(s) as a product of first- and second-order (numerator, denominator) factors,
        each in descending powers of s."""
        c = ISO2631_PARAMETERS[self.kind]
        w = {k: 2 * np.pi * v for k, v in c.items() if k.startswith("f")}
        q1 = 1 / np.sqrt(2)
        factors = []
        if self.band_limiting:
            factors.append(([1.0, 0.0, 0.0], [1.0, w["f1"] / q1, w["f1"] ** 2]))  # high pass
            factors.append(([w["f2"] ** 2], [1.0, w["f2"] / q1, w["f2"] ** 2]))  # low pass
        # transition: (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)
        factors.append(([1 / w["f3"], 1.0], [1 / w["f4"] ** 2, 1 / (c["Q4"] * w["f4"]), 1.0]))
        if "f5" in c:
            # upward step: (1 + s/(Q5 ω5) + s²/ω5²)/(1 + s/(Q6 ω6) + s²/ω6²) · (ω5/ω6)²
            k = (w["f5"] / w["f6"]) ** 2
            factors.append(
                (
                    k * np.array([1 / w["f5"] ** 2, 1 / (c["Q5"] * w["f5"]), 1.0]),
                    [1 / w["f6"] ** 2, 1 / (c["Q6"] * w["f6"]), 1.0],
                )
            )
        return [(np.asarray(n, dtype=float), np.asarray(d, dtype=float)) for n, d in factors]

    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of H(s), in descending powers of s."""
        num, den = np.array([1.0]), np.array([1.0])
        for n, d in self.sections():
            num, den = np.polymul(num, n), np.polymul(den, d)
        return num / den[0], den / den[0]

    def zeros_poles_gain(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles and gain of H(s), each factor's roots found on its own (accurate
        where the expanded polynomial's would not be)."""
        zeros, poles, gain = [], [], 1.0
        for n, d in self.sections():
            n, d = np.trim_zeros(n, "f"), np.trim_zeros(d, "f")
            zeros += list(np.roots(n))
            poles += list(np.roots(d))
            gain *= n[0] / d[0]
        return np.array(zeros), np.array(poles), gain

    def gain(self, frequency_hz: np.ndarray | float) -> np.ndarray:
        """|H(j 2π f)| at the given frequencies (Hz)."""
        num, den = self.coefficients()
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        return np.abs(np.polyval(num, s) / np.polyval(den, s))

    def transfer_function(self) -> control.TransferFunction:
        """H(s) as a python-control transfer function."""
        return control.tf(*self.coefficients(), name=f"W{self.kind}")

    def state_space(self) -> control.StateSpace:
        """H(s) as a python-control state-space system (for design weights)."""
        sys = control.tf2ss(self.transfer_function())
        return control.ss(sys.A, sys.B, sys.C, sys.D, name=f"W{self.kind}")

    def filter(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Weight a uniformly sampled signal (sample interval ``dt``, s).

        The analogue filter is discretised by the bilinear transform,
        pre-warped at the frequency where the weighting peaks, and run in
        second-order sections; sample at
        250 Hz or more for the band up to 80 Hz the standard weights.
        """
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite sample interval > 0 s, got {dt!r}")
        fs = 1.0 / dt
        f_peak = 6.0 if self.kind == "k" else 1.0
        # in second-order sections: the expanded 8th-order polynomials, with poles from
        # 0.4 to 100 Hz at a few hundred Hz, turn round-off in x into 1e-8 changes of a_w
        z, p, k = sps.bilinear_zpk(*self.zeros_poles_gain(), fs=_prewarped_rate(fs, f_peak))
        return sps.sosfilt(sps.zpk2sos(z, p, k), np.asarray(x, dtype=float))


def _prewarped_rate(fs: float, f0: float) -> float:
    """Sampling rate for scipy's bilinear transform that maps f0 exactly."""
    if f0 >= fs / 2:
        return fs
    w0 = 2 * np.pi * f0
    return w0 / (2 * np.tan(w0 / (2 * fs)))


def running_rms(x: np.ndarray, dt: float, window: float = 1.0) -> np.ndarray:
    """Running RMS over the last ``window`` seconds (ISO 2631-1 MTVV, linear)."""
    n = max(int(round(window / dt)), 1)
    c = np.concatenate([[0.0], np.cumsum(np.asarray(x) ** 2)])
    k = np.arange(1, len(x) + 1)
    lo = np.maximum(k - n, 0)
    return np.sqrt((c[k] - c[lo]) / n)


@dataclass
class RideScorecard:
    """Ride comfort, road holding, working space and actuator effort of one run."""

    a_w: float  # Wk-weighted RMS seat acceleration (m/s²)
    vdv: float  # vibration dose value (m/s^1.75)
    mtvv: float  # maximum transient vibration value, 1 s (m/s²)
    crest_factor: float  # peak / RMS of the weighted acceleration
    seat_acc_rms: float  # unweighted RMS seat acceleration (m/s²)
    tyre_load_rms_rear: float  # dynamic tyre load RMS / static load
    tyre_load_rms_front: float
    tyre_load_min_rear: float  # minimum tyre load (N); < 0 means the linear tyre pulls
    tyre_load_min_front: float
    lift_off: bool  # a wheel left the road (or the linear tyre pulled) in the scored window
    lift_off_fraction: float  # share of scored time with a wheel off the road
    lift_off_time: float  # scored time with a wheel off the road (s)
    lift_off_count: int  # times a wheel left the road (either wheel)
    travel_rms_rear: float  # RMS of x13 (m)
    travel_rms_front: float  # RMS of x23 (m)
    travel_peak_rear: float  # max |x13| (m)
    travel_peak_front: float  # max |x23| (m)
    travel_limit: float  # the limit the peaks are held against (m)
    travel_within_limit: bool
    stop_impacts: int  # entries into an end stop (force > CONTACT_THRESHOLD), both sides
    stop_force_peak: float  # largest |end-stop force| (N); 0 without end stops
    actuator_rms: float  # largest RMS over the actuators (N)
    actuator_peak: float  # largest |force| (N)
    actuator_power_mean: float  # mean power the actuators put in (W)
    actuator_power_positive_mean: float  # mean of the positive part (W)

    def as_dict(self) -> dict:
        return asdict(self)


class ImplausibleResultWarning(UserWarning):
    """A simulated result no real truck could produce (a travel past the stops, a tyre
    pulling the wheel onto the road): its numbers are not physical."""


def implausible(
    travel_peaks: tuple[float, float],
    tyre_minima: tuple[float, float],
    travel_limit: float,
    end_stops: EndStops | None = None,
) -> list[str]:
    """A line for every part of a run that a real truck could not do.

    Peak suspension travel (rear, front) beyond ``travel_limit`` (the springs
    would hit their stops), and a minimum tyre load (rear, front) below zero
    (the linear tyre pulls the wheel onto the road).

    With ``end_stops`` (the plant has them) a travel past the clearance is
    physical, the stop is compressed: only a travel past the stops' reach,
    clearance + stroke (:attr:`EndStops.reach`), where a stop would be
    crushed solid, is reported, in place of the travel limit's line.
    """
    out = []
    for side, peak in zip(("rear", "front"), travel_peaks):
        if end_stops is not None:
            if peak > end_stops.reach:
                element = "13" if side == "rear" else "23"
                force = end_stops.static_force(peak - end_stops.clearance, element)
                out.append(
                    f"{side} suspension travel {1e3 * peak:.1f} mm is beyond the end stops' "
                    f"reach of {1e3 * end_stops.reach:g} mm ({1e3 * end_stops.clearance:g} mm "
                    f"clearance + {1e3 * end_stops.max_penetration:g} mm stroke): the stop "
                    f"would be crushed solid (its law gives {force / 1e3:.0f} kN)"
                )
            continue
        if peak > travel_limit:
            out.append(
                f"{side} suspension travel {1e3 * peak:.1f} mm is beyond the "
                f"{1e3 * travel_limit:g} mm limit (the springs would hit their stops)"
            )
    for side, low in zip(("rear", "front"), tyre_minima):
        if low < 0:
            out.append(
                f"{side} tyre load falls to {low / 1e3:.1f} kN: the linear tyre pulls the "
                "wheel onto the road, so these numbers are not physical"
            )
    return out


#: A static tyre load above this multiple of the paper's full truck's is no truck its
#: parameters describe (an assumption: twice the full load on an axle, where the
#: paper's full truck already carries its rear axle's legal load).
STATIC_LOAD_FACTOR = 2.0
#: The paper's full truck's static tyre loads (N), rear and front (its equilibrium).
_FULL_TRUCK_TYRE_LOADS = (122654.0, 53926.0)


def static_load_implausible(model) -> list[str]:
    """A line for each tyre whose static load is above :data:`STATIC_LOAD_FACTOR` times
    the paper's full truck's (the model is linear about any rest state, so its scores
    look normal under a load no tyre or air spring of these parameters could carry), and
    for each air spring loaded below pa·A at rest, where its law's stiffness is negative."""
    out = []
    P = model.parameters
    for element in ("13", "23"):  # f_j = (Feq + pa A)(...)^κ − pa A: its slope's sign
        load = -model.equilibrium.Feq[element]
        if load < P.pa * P.A:
            out.append(
                f"air spring {element} carries {load / 1e3:.2f} kN at rest, less than pa·A = "
                f"{P.pa * P.A / 1e3:.2f} kN: its stiffness is negative and the truck is "
                "unstable at rest"
            )
    loads = (model.equilibrium.Feq["10"], model.equilibrium.Feq["20"])
    stiffness = (P.k10, P.k20)
    for side, load, full, k in zip(("rear", "front"), loads, _FULL_TRUCK_TYRE_LOADS, stiffness):
        if load > STATIC_LOAD_FACTOR * full:
            out.append(
                f"{side} tyre carries {load / 1e3:.0f} kN at rest, {load / full:.1f} times the "
                f"paper's full truck ({full / 1e3:.0f} kN; a {1e2 * load / k:.0f} cm static "
                "deflection): no truck these parameters describe"
            )
    return out


def result_implausible(result: SimulationResult, travel_limit: float = TRAVEL_LIMIT) -> list[str]:
    """:func:`implausible` of a whole simulation result, and its truck's static loads
    (:func:`static_load_implausible`)."""
    travel = np.max(np.abs(result.signals(["x13", "x23"])), axis=0)
    tyres = np.min(result.tyre_loads, axis=0)
    found = implausible(tuple(travel), tuple(tyres), travel_limit, result.model.end_stops)
    return static_load_implausible(result.model) + found


def weighted_seat_acceleration(result: SimulationResult) -> np.ndarray:
    """The ISO 2631-1 W_k-weighted seat acceleration of a run (m/s²), every output time."""
    dt = float(result.t[1] - result.t[0])
    return ISO2631Weighting("k").filter(result.seat_acceleration, dt)


def scoring_mask(result: SimulationResult, skip: float) -> np.ndarray:
    """The output times scored when the first ``skip`` seconds are left out."""
    if not (np.isfinite(skip) and skip >= 0):
        raise ValueError(f"skip must be a finite number >= 0 s, got {skip!r}")
    keep = result.t >= result.t[0] + skip
    if keep.sum() < 10:
        raise ValueError(
            f"skip = {skip} s leaves fewer than 10 samples of the "
            f"{result.t[-1] - result.t[0]:g} s run"
        )
    return keep


def scorecard(
    result: SimulationResult, travel_limit: float = TRAVEL_LIMIT, skip: float = 0.0
) -> RideScorecard:
    """The :class:`RideScorecard` of a simulation result.

    Parameters
    ----------
    result : SimulationResult
        A run on a uniform output grid (250 Hz or finer for the weighting).
    travel_limit : float
        Suspension travel allowed each way from the design height (m); the
        pneumatic springs bottom out at −(l + 1/s) ≈ −0.186 m.
    skip : float
        Seconds at the start left out (lead-in transients).

    Notes
    -----
    ``stop_impacts`` counts the entries into an end stop over the scored
    window, rear and front together: the samples where a stop force first
    exceeds :data:`~suspension.truck.end_stops.CONTACT_THRESHOLD` (a stop in
    contact at the window's first sample counts once).  Without end stops it
    is 0, as is ``stop_force_peak``.
    """
    if not (np.isfinite(travel_limit) and travel_limit > 0):
        raise ValueError(f"travel_limit must be a finite number > 0 m, got {travel_limit!r}")
    keep = scoring_mask(result, skip)
    dt = float(result.t[1] - result.t[0])
    model = result.model
    a_w_t = weighted_seat_acceleration(result)[keep]
    a_w = float(np.sqrt(np.mean(a_w_t**2)))
    rates = [f"x{e}_dot" for e in model.actuators]
    # every signal the scores need, in one evaluation over the run
    sig = result.signals(
        [
            "x13",
            "x23",
            "tyre_load_rear",
            "tyre_load_front",
            "tyre_force_rear",
            "tyre_force_front",
            "stop13",
            "stop23",
            *rates,
        ]
    )[keep]
    x = sig[:, :2]
    rest = model.equilibrium.rest_forces
    static = np.array([-rest["10"], -rest["20"]])
    loads, dyn = sig[:, 2:4], sig[:, 4:6]
    a = result.actuator_forces[keep]
    # power the actuators deliver to the truck: −a_j · ẋ_j for actuator j on element j
    stops = np.abs(sig[:, 6:8])
    power = -np.sum(a * sig[:, 8:], axis=1)
    peaks = np.max(np.abs(x), axis=0)
    off = loads < model.lift_off_load
    any_off = np.any(off, axis=1)
    contact = stops > CONTACT_THRESHOLD
    return RideScorecard(
        a_w=a_w,
        vdv=float((np.sum(a_w_t**4) * dt) ** 0.25),
        mtvv=float(np.max(running_rms(a_w_t, dt))),
        crest_factor=float(np.max(np.abs(a_w_t)) / a_w) if a_w > 0 else 0.0,
        seat_acc_rms=float(np.sqrt(np.mean(result.seat_acceleration[keep] ** 2))),
        tyre_load_rms_rear=float(np.sqrt(np.mean(dyn[:, 0] ** 2)) / static[0]),
        tyre_load_rms_front=float(np.sqrt(np.mean(dyn[:, 1] ** 2)) / static[1]),
        tyre_load_min_rear=float(loads[:, 0].min()),
        tyre_load_min_front=float(loads[:, 1].min()),
        lift_off=bool(any_off.any()),
        lift_off_fraction=float(np.mean(any_off)),
        lift_off_time=float(np.sum(any_off) * dt),
        lift_off_count=int(np.sum(off[1:] & ~off[:-1]) + np.sum(off[0])),
        travel_rms_rear=float(np.sqrt(np.mean(x[:, 0] ** 2))),
        travel_rms_front=float(np.sqrt(np.mean(x[:, 1] ** 2))),
        travel_peak_rear=float(peaks[0]),
        travel_peak_front=float(peaks[1]),
        travel_limit=float(travel_limit),
        travel_within_limit=bool(np.all(peaks <= travel_limit)),
        stop_impacts=int(np.sum(contact[1:] & ~contact[:-1]) + np.sum(contact[0])),
        stop_force_peak=float(np.max(stops)),
        actuator_rms=float(np.max(np.sqrt(np.mean(a**2, axis=0)))) if model.n_a else 0.0,
        actuator_peak=float(np.max(np.abs(a))) if model.n_a else 0.0,
        actuator_power_mean=float(np.mean(power)) + 0.0,  # + 0.0: no −0 for no force
        actuator_power_positive_mean=float(np.mean(np.maximum(power, 0.0))),
    )


def weighted_spectrum(
    result: SimulationResult, skip: float = 0.0, segment: float = 8.0
) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD of the Wk-weighted seat acceleration: (frequency Hz, PSD (m/s²)²/Hz)."""
    dt = float(result.t[1] - result.t[0])
    a_w = weighted_seat_acceleration(result)[scoring_mask(result, skip)]
    nper = min(len(a_w), int(segment / dt))
    return sps.welch(a_w, fs=1 / dt, nperseg=nper)
