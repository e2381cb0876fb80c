"""The commands a controller has sent that a latency keeps from acting yet.

With a latency D = m·T + r (m whole samples of T, 0 <= r < T) the command of
sample k acts from t_k + D on: at sample k the one sent m + 1 samples before
acts for r more seconds, then the m sent since act a sample each.  A
controller that predicts across the latency (the MPC, the LQ preview) keeps
them here.
"""

from __future__ import annotations

import numpy as np

from suspension.validation import check_number, check_sample_time


class CommandsInFlight:
    """The command acting at the sample and those sent and not acting yet, oldest first.

    Parameters
    ----------
    latency : float
        From a sample to its command acting (s), >= 0, of any length.
    sample_time : float
        The controller's sample time (s).
    n_a : int
        Forces per command.
    """

    def __init__(self, latency: float, sample_time: float, n_a: int) -> None:
        self.latency = check_number("latency", latency, "s", low=0.0)
        self.sample_time = check_sample_time(sample_time)
        #: whole samples of the latency (commands in flight) and the rest within a sample
        self.whole = int(np.floor(self.latency / self.sample_time + 1e-9))
        self.rest = max(0.0, self.latency - self.whole * self.sample_time)
        self.n_a = int(n_a)
        self.reset()

    def reset(self) -> None:
        self.sent = [np.zeros(self.n_a) for _ in range(self.whole + 1)]

    @property
    def acting(self) -> np.ndarray:
        """The command acting when the sensors read this sample."""
        return self.sent[0]

    def until_acting(self) -> list[tuple[np.ndarray, float, float]]:
        """(command, duration, start after the sample) until this sample's command acts:
        the acting one for the rest of the latency, then each in flight for a sample."""
        T, rest = self.sample_time, self.rest
        pieces = [(self.sent[0], rest, 0.0)] if rest > 0 else []
        pieces += [(c, T, rest + i * T) for i, c in enumerate(self.sent[1:])]
        return pieces

    def over_this_sample(self, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(acting for the rest of the latency, acting after it until the next sample),
        ``new`` being this sample's command."""
        return self.sent[0], (self.sent[1] if self.whole else new)

    def send(self, new: np.ndarray) -> None:
        """This sample's command is sent: the oldest has done its part."""
        self.sent = [*self.sent[1:], np.asarray(new, dtype=float)]
