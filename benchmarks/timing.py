"""Wall-time helpers shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time


def median_time(fn, repeats: int, warmup: bool = False):
    """(median wall time over ``repeats`` calls, the last result); one untimed call first
    with ``warmup`` (it builds what later calls reuse)."""
    if warmup:
        fn()
    times, out = [], None
    for _ in range(repeats):
        tic = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - tic)
    return statistics.median(times), out
