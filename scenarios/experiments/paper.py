"""The numerical findings of Simeon et al. (1994), reproduced on this implementation.

Each function runs one experiment of the paper's Section 3 and returns its
figures; :func:`main` prints them all as tables (``truck-suspension paper``)
and draws them.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from suspension import SimulationError, SimulationResult, TruckModel, simulate
from suspension.plot_style import finish, new_figure, style_axes
from suspension.roads import PaperRoad
from suspension.tables import Table
from suspension.truck.formulations import Index1

#: Tolerances of the paper's failed index-3 DASSL run (Fig. 2).
INDEX3_TOLERANCES = {"rtol": 1e-3, "atol": 1e-4, "atol_lambda": 1.0}


def _simulate_as_published(*args, **kwargs) -> SimulationResult:
    """:func:`simulate` at the paper's own tolerances: its atol 1e-4 is loose, and the
    experiments reproduce it as published, so the looseness warning is not repeated."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"atol = .* is loose", RuntimeWarning)
        return simulate(*args, **kwargs)


#: Tolerances of the paper's stabilised ODASSL road run (Fig. 4).
ODASSL_TOLERANCES = {"rtol": 1e-4, "atol": 1e-5, "atol_lambda": 1e-1}
#: What ODASSL reported for that run.
ODASSL_STATS = {"steps": 1193, "rhs_evals": 2403, "jac_evals": 14, "error_test_failures": 4}
#: Step sizes of the paper's Table 1.
TABLE1_STEPS = (1e-1, 1e-3, 1e-5, 1e-7)


@dataclass
class Index3Outcome:
    """How the index-3 run ended."""

    lambda_scale: float
    failed: bool
    t_fail: float | None
    last_step: float | None
    reason: str


def index3_failure(
    model: TruckModel, road=None, lambda_scale: float = 1e-6, t_end: float = 20.0, **tolerances
) -> Index3Outcome:
    """Integrate the index-3 form at the paper's tolerances (default those of Fig. 2)."""
    road = PaperRoad() if road is None else road
    tol = {**INDEX3_TOLERANCES, **tolerances}
    try:
        _simulate_as_published(model, road, t_end, "index3", lambda_scale=lambda_scale, **tol)
    except SimulationError as exc:
        return Index3Outcome(lambda_scale, True, exc.t_fail, exc.step, exc.reason)
    return Index3Outcome(lambda_scale, False, None, None, "completed")


def drift_profile(
    result: SimulationResult, times: tuple[float, ...], window: float = 1.0
) -> list[float]:
    """Typical |g|: the median of |g(t)| over the ``window`` seconds up to each time.

    The median follows a systematic drift and ignores the isolated spikes
    a projected method shows right after a step rejection.
    """
    g, t = np.abs(result.g), result.t
    return [float(np.median(g[(t > ti - window) & (t <= ti)])) for ti in times]


def drift_study(
    model: TruckModel,
    road=None,
    t_end: float = 20.0,
    times: tuple[float, ...] = (1.0, 2.0, 5.0, 10.0, 20.0),
    formulations: tuple[str, ...] = ("index1", "ggl", "state-space"),
    **tolerances,
) -> dict[str, dict]:
    """Constraint drift and integration statistics per formulation.

    Returns ``{formulation: {"drift": [...], "times": [...], "max_abs_g": float,
    "stats": {...}, "result": SimulationResult}}`` with ``drift`` from
    :func:`drift_profile`.
    """
    road = PaperRoad() if road is None else road
    tol = {**ODASSL_TOLERANCES, **tolerances}
    out = {}
    for name in formulations:
        res = _simulate_as_published(model, road, t_end, name, **tol)
        out[name] = {
            "times": list(times),
            "drift": drift_profile(res, times),
            "max_abs_g": res.max_constraint_residual,
            "stats": res.stats.as_dict(),
            "result": res,
        }
    return out


def dae_ode_agreement(
    model: TruckModel,
    road=None,
    t_end: float = 20.0,
    formulation: str = "ggl",
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> dict[str, float]:
    """Largest difference between a DAE form and the state-space ODE at tight tolerance."""
    road = PaperRoad() if road is None else road
    dae = simulate(model, road, t_end, formulation, rtol=rtol, atol=atol, atol_lambda=atol)
    ode = simulate(model, road, t_end, "state-space", rtol=rtol, atol=atol)
    return {
        "max_abs_p9_difference": float(np.max(np.abs(dae.p[:, 8] - ode.p[:, 8]))),
        "max_abs_p_difference": float(np.max(np.abs(dae.p - ode.p))),
        "max_rel_lambda_difference": float(
            np.max(np.abs(dae.lam - ode.lam)) / np.max(np.abs(ode.lam))
        ),
        "max_abs_p9": float(np.max(np.abs(ode.p[:, 8]))),
    }


def condition_numbers(
    model: TruckModel,
    steps: tuple[float, ...] = TABLE1_STEPS,
    scales: tuple[float, ...] = (1.0, 1e-6),
) -> dict[float, list[float]]:
    """cond(F_ẏ/h + F_y) of the index-1 form at rest, per λ scale and step size h."""
    table = {}
    for s in scales:
        form = Index1(model, lambda_scale=s)
        x0, z0 = form.initial_values(
            np.zeros(model.n_p), np.zeros(model.n_p), np.zeros(model.n_road), np.zeros(model.n_a)
        )
        table[s] = [float(np.linalg.cond(form.newton_matrix(h, x0, z0))) for h in steps]
    return table


def run_all(model: TruckModel | None = None) -> dict:
    """Every finding at once, as plain data (and the runs, under ``"_runs"``)."""
    model = TruckModel() if model is None else model
    idx3 = [index3_failure(model, lambda_scale=s) for s in (1e-6, 1.0)]
    idx3_odassl = index3_failure(model, **ODASSL_TOLERANCES)
    drift = drift_study(model)
    drift_coarse = drift_study(model, formulations=("index1", "ggl"), **INDEX3_TOLERANCES)
    return {
        "index3": [asdict(o) for o in idx3] + [{**asdict(idx3_odassl), "tolerances": "ODASSL"}],
        "drift": {k: {kk: vv for kk, vv in v.items() if kk != "result"} for k, v in drift.items()},
        "drift_paper_index3_tolerances": {k: v["drift"] for k, v in drift_coarse.items()},
        "agreement": dae_ode_agreement(model),
        "condition_numbers": {str(k): v for k, v in condition_numbers(model).items()},
        "condition_steps": list(TABLE1_STEPS),
        "odassl_paper": ODASSL_STATS,
        "_runs": {k: v["result"] for k, v in drift.items()},
    }


def _print_tables(f: dict) -> None:
    print("1. Index 3 with BDF (IDAS) at the paper's tolerances")
    for o in f["index3"]:
        tol = o.get("tolerances", "Fig. 2")
        if o["failed"]:
            h = f", h = {o['last_step']:.2e} s" if o["last_step"] is not None else ""
            print(
                f"   λ scale {o['lambda_scale']:g} ({tol} tolerances): failed at "
                f"t = {o['t_fail']:.4g} s{h}: {o['reason']}"
            )
        else:
            print(f"   λ scale {o['lambda_scale']:g} ({tol} tolerances): completed")
    print("\n2. Drift off g = 0: median |g| [m] over the second before t (ODASSL tolerances)")
    times = next(iter(f["drift"].values()))["times"]
    drift = Table(
        ["formulation", *(f"t={t:g}s" for t in times), "steps", "res", "jac", "etf"],
        align_first_left=True,
    )
    for name, d in f["drift"].items():
        st = d["stats"]
        drift.add(
            [
                name,
                *(f"{g:.2e}" for g in d["drift"]),
                st["steps"],
                st["rhs_evals"],
                st["jac_evals"],
                st["error_test_failures"],
            ]
        )
    p = f["odassl_paper"]
    drift.add(
        [
            "ODASSL 1994",
            *([""] * len(times)),
            p["steps"],
            p["rhs_evals"],
            p["jac_evals"],
            p["error_test_failures"],
        ]
    )
    for name, env in f["drift_paper_index3_tolerances"].items():
        drift.add([f"{name} rtol 1e-3", *(f"{g:.2e}" for g in env), "", "", "", ""])
    print(_indent(drift.text()))
    a = f["agreement"]
    print("\n3. DAE (GGL) against the state-space ODE, rtol 1e-8, atol 1e-10")
    print(
        f"   max |Δp9| = {a['max_abs_p9_difference']:.2e} m (|p9| up to "
        f"{a['max_abs_p9']:.2e} m), max |Δp| = {a['max_abs_p_difference']:.2e}, "
        f"max |Δλ|/|λ| = {a['max_rel_lambda_difference']:.2e}"
    )
    print("\n4. Condition number of the Newton matrix F_ẏ/h + F_y, index-1 form at rest")
    cond = Table(["h", *(f"{h:.0e}" for h in f["condition_steps"])], align_first_left=True)
    for s, row in f["condition_numbers"].items():
        label = "unscaled" if float(s) == 1.0 else f"λ × {float(s):g}"
        cond.add([label, *(f"{c:.2e}" for c in row)])
    print(_indent(cond.text()))


def _indent(text: str) -> str:
    return "\n".join("   " + line for line in text.splitlines())


def plot_findings(f: dict, path: str | None):
    """Drift envelopes, condition numbers and the seat response, in one figure."""
    fig, axes = new_figure(path or None, nrows=1, ncols=3, figsize=(15, 4.3))
    ax = axes[0]
    for name, res in f["_runs"].items():
        ax.semilogy(res.t[1:], np.maximum(np.abs(res.g[1:]), 1e-17), label=name, lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|g(p(t))| [m]")
    ax.set_title("drift off the position constraint")
    ax = axes[1]
    hs = f["condition_steps"]
    for s, row in f["condition_numbers"].items():
        ax.loglog(hs, row, "o-", label="unscaled" if float(s) == 1.0 else f"λ scaled by {s}")
    ax.invert_xaxis()
    ax.set_xlabel("step size h [s]")
    ax.set_ylabel("cond(F_ẏ/h + F_y)")
    ax.set_title("Newton matrix conditioning (Table 1)")
    ax = axes[2]
    res = f["_runs"]["ggl"]
    ax.plot(res.t, 1e3 * res["u_front"], label="road u(t) [mm]")
    ax.plot(res.t, 1e3 * res["p9"], label="seat p9 [mm]")
    ax.set_xlabel("time [s]")
    ax.set_title("paper road and seat response (Fig. 4)")
    style_axes(*axes)
    return finish(fig, path or None)


def main(plot: str | None = "truck-paper-findings.png", json_output: bool = False) -> int:
    """Print (or emit as JSON) every finding and draw them."""
    findings = run_all()
    if json_output:
        print(json.dumps({k: v for k, v in findings.items() if not k.startswith("_")}, indent=2))
    else:
        _print_tables(findings)
    if plot:
        plot_findings(findings, plot)
        if not json_output:
            print(f"\nplot: {plot}")
    return 0
