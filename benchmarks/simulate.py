"""Benchmark: the 20 s paper-road run, CasADi/SUNDIALS against SciPy ``solve_ivp``.

Every formulation is integrated with CasADi's IDAS/CVODES, and the same
state-space ODE with a plain-NumPy right-hand side (``tests/oracle.py``, the test suite's oracle)
with SciPy's Radau and BDF, all at the same tolerances in one run.  Each
method is repeated and the median wall time is reported, with its ratio to
SciPy Radau, the integrator statistics and the error in p9 against a tight
reference solution.

    python benchmarks/simulate.py [--repeats 5] [--rtol 1e-4] [--atol 1e-5] [--plot FILE]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from tqdm import tqdm

from scenarios.experiments.paper import ODASSL_STATS
from scenarios.experiments.road_names import PaperRoad
from suspension import TruckModel, simulate

# the plain-NumPy oracle lives with the tests, not in the package
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracle import Q_INDICES, NumpyStateSpace


def numpy_paper_road(road: PaperRoad, wheelbase: float):
    """The paper road's wheel inputs, evaluated with NumPy (for the SciPy baseline)."""
    k = np.arange(1, len(road.alpha))
    w = 2 * np.pi / road.period
    v, tau, decay = road.speed, road.delay(wheelbase), road.decay_length

    def height(x):
        if x < 0:
            return 0.0, 0.0
        c, s = np.cos(k * w * x), np.sin(k * w * x)
        F = road.alpha[0] / 2 + road.alpha[1:] @ c + road.beta[1:] @ s
        dF = w * (-(road.alpha[1:] * k) @ s + (road.beta[1:] * k) @ c)
        env = np.exp(-x / decay)
        return road.unit * F * env, road.unit * env * (dF - F / decay)

    def inputs(t):
        zr, dr = height(v * (t - tau))
        zf, df = height(v * t)
        return zr, zf, v * dr, v * df

    return inputs


def time_it(fn, repeats):
    """Median wall time of ``repeats`` calls, and every call's result."""
    times, outs = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        outs.append(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times), outs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rtol", type=float, default=1e-4)
    parser.add_argument("--atol", type=float, default=1e-5)
    parser.add_argument("--t-end", type=float, default=20.0)
    parser.add_argument("--plot", metavar="FILE", help="bar chart of the wall times (PNG)")
    args = parser.parse_args()

    model, road = TruckModel(), PaperRoad()
    tol = {"rtol": args.rtol, "atol": args.atol}
    t_out = np.linspace(0.0, args.t_end, int(round(args.t_end / 0.01)) + 1)
    reference = simulate(model, road, args.t_end, "state-space", rtol=1e-11, atol=1e-13)

    rows = []
    casadi_cases = [
        ("CasADi CVODES", "state-space", {}),
        ("CasADi IDAS", "state-space", {"solver": "idas"}),
        ("CasADi IDAS", "ggl", {}),
        ("CasADi IDAS", "index1", {}),
    ]
    scipy_cases = ["Radau", "BDF"]
    bar = tqdm(total=len(casadi_cases) + len(scipy_cases), desc="benchmark", unit="method")
    for label, formulation, extra in casadi_cases:
        wall, results = time_it(
            lambda f=formulation, e=extra: simulate(
                model, road, args.t_end, f, atol_lambda=1e-1, **tol, **e
            ),
            args.repeats,
        )
        res = results[-1]
        st = res.stats
        rows.append(
            {
                "method": f"{label} {formulation}",
                "steps": st.steps,
                "rhs": st.rhs_evals,
                "jac": st.jac_evals,
                "etf": st.error_test_failures,
                "integrate_s": statistics.median(r.stats.wall_s for r in results),
                "total_s": wall,
                "p9_error": float(np.max(np.abs(res.p[:, 8] - reference.p[:, 8]))),
            }
        )
        bar.update()

    rhs = NumpyStateSpace(model.equilibrium.Feq, numpy_paper_road(road, model.wheelbase))
    x0 = np.zeros(20)
    for method in scipy_cases:

        def run(method=method):
            rhs.n_calls = 0
            return solve_ivp(rhs, (0.0, args.t_end), x0, method=method, t_eval=t_out, **tol)

        wall, sols = time_it(run, args.repeats)
        sol = sols[-1]
        if not sol.success:
            raise RuntimeError(f"SciPy {method} failed: {sol.message}")
        p9 = sol.y[list(Q_INDICES).index(8)]
        rows.append(
            {
                "method": f"SciPy {method} state-space",
                "steps": None,
                "rhs": sol.nfev,
                "jac": sol.njev,
                "etf": None,
                "integrate_s": wall,
                "total_s": wall,
                "p9_error": float(np.max(np.abs(p9 - reference.p[:, 8]))),
            }
        )
        bar.update()
    bar.close()

    radau = next(r for r in rows if r["method"].startswith("SciPy Radau"))["total_s"]
    print(
        f"\n20 s paper road, rtol {args.rtol:g}, atol {args.atol:g}, "
        f"median of {args.repeats} runs; speed-up = SciPy Radau wall / this wall, "
        "for the integration alone and for the whole call"
    )
    head = (
        f"{'method':<30}{'steps':>7}{'rhs':>8}{'jac':>6}{'etf':>5}"
        f"{'integrate ms':>14}{'total ms':>10}{'× integ.':>10}{'× total':>9}"
        f"{'max|Δp9| m':>12}"
    )
    print(head)
    print("-" * len(head))
    fmt = lambda v: "-" if v is None else str(v)
    for r in rows:
        print(
            f"{r['method']:<30}{fmt(r['steps']):>7}{r['rhs']:>8}{r['jac']:>6}"
            f"{fmt(r['etf']):>5}{r['integrate_s'] * 1e3:14.1f}{r['total_s'] * 1e3:10.1f}"
            f"{radau / r['integrate_s']:10.1f}{radau / r['total_s']:9.1f}"
            f"{r['p9_error']:12.2e}"
        )
    p = ODASSL_STATS
    print(
        f"{'ODASSL (paper, 1994)':<30}{p['steps']:>7}{p['rhs_evals']:>8}{p['jac_evals']:>6}"
        f"{p['error_test_failures']:>5}"
    )
    print(
        "SciPy's solve_ivp does not report its step count. 'total' is the whole simulate() "
        "call: building the integrators and the result's forces and residuals included."
    )

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
        ax.barh([r["method"] for r in rows], [r["total_s"] * 1e3 for r in rows])
        ax.set_xscale("log")
        ax.set_xlabel("wall time for 20 s of road [ms] (log)")
        ax.invert_yaxis()
        fig.savefig(args.plot, dpi=110)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
