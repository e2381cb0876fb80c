"""The time histories of closed-loop runs as one table: a row per controller and time.

``compare --save-runs FILE.parquet`` (and :func:`write_histories` from Python)
keeps what a scorecard throws away: every signal of the catalogue
(:mod:`suspension.truck.signals`: positions, velocities, accelerations, element
deflections and forces, tyre loads, stop and actuator forces, road inputs), the
multiplier and the W_k-weighted seat acceleration, each column named with its unit
(``"x13 [m]"``).  ``pandas.read_parquet(FILE)`` reads it back in one line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from scenarios.loop.runner import ClosedLoopResult
from suspension.metrics import weighted_seat_acceleration
from suspension.output_files import check_output_file, whole_file
from suspension.truck.signals import describe_signals

#: The file type of the histories.
SUFFIX = ".parquet"


def histories_table(runs: dict[str, ClosedLoopResult]) -> pd.DataFrame:
    """Every run's time histories, stacked: ``controller``, ``t [s]``, then one column
    per signal, named ``"<signal> [<unit>]"``."""
    frames = []
    for name, run in runs.items():
        res = run.result
        columns = {"controller": np.full(res.t.size, name, dtype=object), "t [s]": res.t}
        signals = describe_signals(res.model)
        values = res.signals([s.name for s in signals])
        for i, signal in enumerate(signals):
            columns[f"{signal.name} [{signal.unit}]"] = values[:, i]
        columns["lambda [N]"] = res.lam
        columns["seat_acc_wk [m/s^2]"] = weighted_seat_acceleration(res)
        frames.append(pd.DataFrame(columns))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def check_histories_file(path: str | Path, what: str = "--save-runs") -> Path:
    """``path`` if the histories can be written there (a ``.parquet`` file)."""
    return check_output_file(path, what, suffix=SUFFIX)


def write_histories(runs: dict[str, ClosedLoopResult], path: str | Path) -> Path:
    """Write :func:`histories_table` of ``runs`` to ``path`` as Parquet, whole or not at all."""
    path = check_histories_file(path, "histories file")
    table = histories_table(runs)
    with whole_file(path) as partial:
        table.to_parquet(partial, index=False)
    return path
