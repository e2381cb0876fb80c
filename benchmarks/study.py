"""Benchmark: a seeds study of linear controllers, serial against a Dask LocalCluster.

The ``seeds-iso-c`` study with its linear controllers (passive, skyhook, LQR,
LQG, H-infinity) over ``--seeds`` road seeds — 24 seeds make 120 runs of 20 s
— run twice from scratch in one process: serially, and on an embedded Dask
``LocalCluster`` with ``--workers`` worker processes.  Both must give the
same results; the table gives the wall times and the ratio.

    python benchmarks/study.py [--seeds 24] [--workers 2] [--duration 20]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import pandas as pd

from scenarios.study import Study, study_from_dict, summarize
from scenarios.study.report import summary_table
from suspension.tables import Table

LINEAR = ["passive", "skyhook", "lqr", "lqg", "hinf"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    spec = study_from_dict(
        {
            "scenario": "iso-c-20",
            "controllers": LINEAR,
            "run": {"duration": args.duration, "engine": "fixed-step"},
            "axes": {"road.seed": {"from": 0, "to": args.seeds - 1}},
        },
        "seeds-iso-c-linear",
    )
    table = Table(
        ["executor", "runs", "workers", "wall s", "runs/s", "speed-up"], align_first_left=True
    )
    results, walls = {}, {}
    for executor in ("serial", "dask"):
        with tempfile.TemporaryDirectory() as out:
            tic = time.perf_counter()
            done = Study(spec, out).run(executor=executor, workers=args.workers)
            walls[executor] = time.perf_counter() - tic
            results[executor] = done.results
        table.add(
            [
                executor,
                len(done.results),
                done.workers,
                f"{walls[executor]:.1f}",
                f"{len(done.results) / walls[executor]:.2f}",
                f"{walls['serial'] / walls[executor]:.2f}×",
            ]
        )
    cols = ["key", "controller", "road.seed", "a_w", "tyre_load_rms_rear", "actuator_rms"]
    pd.testing.assert_frame_equal(results["serial"][cols], results["dask"][cols])
    print(table.text())
    print("\nserial and Dask results are identical; the summary:\n")
    print(summary_table(summarize(results["dask"])).text())


if __name__ == "__main__":
    main()
