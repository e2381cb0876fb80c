"""Where a controller's advantage goes: ideal → realistic, one step at a time.

:func:`decompose` runs each controller (and the passive truck, the
reference of every step) under the conditions of
:func:`decomposition_steps` — ideal, then sensors and
estimators, the preview sensor, latency, actuator dynamics and tyre
lift-off added one after the other — and :func:`decomposition_table`
shows the a_w cut against passive at each step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from tqdm.auto import tqdm

from scenarios.loop.design_and_run import design_and_run
from scenarios.loop.runner import ClosedLoopResult
from suspension import TruckModel
from suspension.hardware.actuator import IDEAL_ACTUATION
from suspension.hardware.conditions import IDEAL, REALISTIC, Conditions
from suspension.roads import Road
from suspension.tables import Table


def decomposition_steps(realistic: Conditions = REALISTIC) -> list[tuple[str, Conditions]]:
    """From ideal to ``realistic``, one realism added at each step.

    Every step runs every controller at ``realistic``'s one sample time, so
    the steps show what the realism costs, not the sample rate.
    """
    same_rate = IDEAL.replace(sample_time=realistic.sample_time)
    sensed = same_rate.replace(sensors=realistic.sensors)
    previewed = sensed.replace(preview=realistic.preview)
    delayed = previewed.replace(
        actuation=dataclasses.replace(IDEAL_ACTUATION, latency=realistic.actuation.latency)
    )
    actuated = delayed.replace(actuation=realistic.actuation)
    lifted = actuated.replace(tyre_contact=realistic.tyre_contact)
    return [
        ("ideal", same_rate),
        ("+ sensors and estimator", sensed),
        ("+ preview sensor", previewed),
        ("+ latency", delayed),
        ("+ actuator dynamics", actuated),
        ("+ tyre lift-off", lifted),
        ("+ end stops", lifted.replace(end_stops=realistic.end_stops)),
    ]


def decompose(
    road: Road,
    controllers: Sequence[str],
    t_end: float,
    *,
    model: TruckModel | None = None,
    realistic: Conditions = REALISTIC,
    seed: int = 0,
    progress: bool = True,
    **run_options,
) -> dict[str, dict[str, ClosedLoopResult]]:
    """Runs by step label, then by controller (``"passive"`` always among them)."""
    model = TruckModel() if model is None else model
    names = ["passive", *[n for n in controllers if n != "passive"]]
    steps = decomposition_steps(realistic)
    out: dict[str, dict[str, ClosedLoopResult]] = {}
    bar = tqdm(total=len(steps) * len(names), desc="decomposition", disable=not progress)
    try:
        for label, conditions in steps:
            out[label] = {}
            for name in names:
                bar.set_postfix_str(f"{label}: {name}")
                out[label][name] = design_and_run(
                    name, model, road, t_end, conditions, seed=seed, **run_options
                )
                bar.update()
    finally:
        bar.close()
    return out


def decomposition_table(runs: dict[str, dict[str, ClosedLoopResult]]) -> Table:
    """a_w, its cut against passive, tyre-load RMS and lift-off at every step."""
    names = [n for n in next(iter(runs.values())) if n != "passive"]
    heads = ["step", "passive a_w"]
    for n in names:
        heads += [f"{n} a_w", f"{n} cut", f"{n} tyre rms F"]
    table = Table(heads, align_first_left=True)
    for label, by_name in runs.items():
        ref = by_name["passive"].scorecard.a_w
        row = [label, f"{ref:.4f}"]
        for n in names:
            sc = by_name[n].scorecard
            row += [
                f"{sc.a_w:.4f}",
                f"{100 * (sc.a_w / ref - 1):+.0f} %",
                f"{sc.tyre_load_rms_front:.3f}",
            ]
        table.add(row)
    return table
