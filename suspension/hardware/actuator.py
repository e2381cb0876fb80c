"""The actuators between chassis and axles, and how commands reach them.

A real actuator is no ideal force source.  :class:`Actuator` is a
first-order lag with a rate limit,

    ḟ = clip((c − f) / τ, −R, R),   τ = 1 / (2π · bandwidth),

driven by the command c (already clipped to ±force_limit by the runner);
its force f is part of the plant's state and is what acts on the truck.
:class:`Actuation` adds the computational latency: a command computed from
the sample at t_k takes effect at t_k + latency.  Every controller gets
the same actuation.

The default bandwidth, 10 Hz, is an assumption, not a measured truck
actuator: hydraulic suspension actuators are limited in force bandwidth
by their servo loop and by the lightly damped zeros the suspension puts
into it (Shen & Peng, IAVSD 2003), and 10 Hz covers the body modes
(1–3 Hz) while cutting into the wheel-hop band (~10 Hz).  Set your own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from suspension.validation import check_bool, check_positive

#: Default actuator force bandwidth (Hz); see the module docstring.
ACTUATOR_BANDWIDTH = 10.0
#: Highest bandwidth an actuator with a lag may have (Hz): a tenth of a millisecond's lag,
#: far below a sample at any rate the loop runs; above it, an ideal force source
#: (``bandwidth_hz=None``) is the same actuator without the stiff state.
MAX_BANDWIDTH = 1000.0
#: Default actuator force-rate limit (N/s), the MPC's own bound.
ACTUATOR_RATE_LIMIT = 1.5e6
#: Default computational latency (s): sensing, computing and the bus.
LATENCY = 0.01


@dataclass(frozen=True)
class Actuator:
    """A force actuator: a first-order lag with a rate limit, or an ideal force source.

    Attributes
    ----------
    bandwidth_hz : float or None
        Corner frequency of the lag (Hz), in (0, :data:`MAX_BANDWIDTH`]; None:
        the force follows the command at once (and ``rate_limit`` is not applied).
    rate_limit : float or None
        Largest |ḟ| (N/s), > 0; None: no rate limit.

    The command is clipped to the runner's ``force_limit`` before it gets here.
    """

    bandwidth_hz: float | None = ACTUATOR_BANDWIDTH
    rate_limit: float | None = ACTUATOR_RATE_LIMIT

    def __post_init__(self) -> None:
        check_positive("bandwidth_hz", self.bandwidth_hz, "Hz", allow_none=True)
        if self.bandwidth_hz is not None and self.bandwidth_hz > MAX_BANDWIDTH:
            raise ValueError(
                f"bandwidth_hz must be at most {MAX_BANDWIDTH:g} Hz (a lag of "
                f"{1e3 / (2 * math.pi * MAX_BANDWIDTH):.2g} ms), got {self.bandwidth_hz!r}; "
                "for a faster actuator use bandwidth_hz=None, an ideal force source"
            )
        check_positive("rate_limit", self.rate_limit, "N/s", allow_none=True)
        if self.rate_limit is not None and self.bandwidth_hz is None:
            raise ValueError("rate_limit needs a bandwidth_hz: an ideal force source has no rate")

    @property
    def dynamic(self) -> bool:
        """Whether the actuator force is a state of its own."""
        return self.bandwidth_hz is not None

    @property
    def time_constant(self) -> float:
        """τ = 1 / (2π · bandwidth) (s); 0 for an ideal force source."""
        return 0.0 if self.bandwidth_hz is None else 1.0 / (2 * math.pi * self.bandwidth_hz)

    def rate(self, command, force):
        """ḟ for command c and force f (CasADi expressions or numbers)."""
        rate = (command - force) / self.time_constant
        if self.rate_limit is None:
            return rate
        if isinstance(rate, (ca.SX, ca.MX)):
            return ca.fmin(ca.fmax(rate, -self.rate_limit), self.rate_limit)
        return np.clip(rate, -self.rate_limit, self.rate_limit)


IDEAL_ACTUATOR = Actuator(bandwidth_hz=None, rate_limit=None)


@dataclass(frozen=True)
class Actuation:
    """How commands reach the truck: the actuator and the latency.

    Attributes
    ----------
    actuator : Actuator
        The same for every actuator of the truck.
    latency : float
        Delay from the sample to the command taking effect (s), >= 0; it must
        be a whole number of the closed loop's output intervals.
    measured_latency : bool
        Use each sample's measured controller compute time as its latency
        (rounded up to whole output intervals) instead of ``latency``.
    """

    actuator: Actuator = Actuator()
    latency: float = LATENCY
    measured_latency: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.actuator, Actuator):
            raise TypeError(f"actuator must be an Actuator, got {type(self.actuator).__name__}")
        check_positive("latency", self.latency, "s", allow_zero=True)
        check_bool("measured_latency", self.measured_latency)

    def delay_intervals(self, dt_out: float, compute_time: float = 0.0) -> int:
        """Output intervals between a sample and its command taking effect.

        ``dt_out`` is the closed loop's output interval (s), > 0;
        ``compute_time`` the sample's measured compute time (s), >= 0, used
        (rounded up to whole intervals) only with ``measured_latency``.
        """
        dt_out = check_positive("dt_out", dt_out, "s")
        if self.measured_latency:
            compute_time = check_positive("compute_time", compute_time, "s", allow_zero=True)
            return int(math.ceil(compute_time / dt_out - 1e-9))
        n = round(self.latency / dt_out)
        if abs(n * dt_out - self.latency) > 1e-9:
            raise ValueError(
                f"latency = {self.latency:g} s must be a whole multiple of the output "
                f"interval dt_out = {dt_out:g} s (e.g. {n * dt_out:g} s)"
            )
        return int(n)

    @property
    def ideal(self) -> bool:
        return (
            not self.actuator.dynamic
            and self.actuator.rate_limit is None
            and self.latency == 0
            and not self.measured_latency
        )


#: Today's loop: the force acts at once and as commanded.
IDEAL_ACTUATION = Actuation(IDEAL_ACTUATOR, latency=0.0)
