"""Benchmark: the work-precision diagram of the open-loop formulations and closed-loop engines.

Writes the table and ``work_precision.png`` (``--plot`` to change it).

    python benchmarks/work_precision.py [--t-end 10] [--quick] [--plot work_precision.png]
"""

from __future__ import annotations

import argparse

from scenarios.experiments.work_precision import plot_work_precision, work_precision


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--plot", default="work_precision.png")
    args = parser.parse_args()
    df = work_precision(args.t_end, args.quick)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    plot_work_precision(df, args.plot)
    print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main()
