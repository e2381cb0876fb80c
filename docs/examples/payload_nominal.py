"""Designs for the full truck, and for the payload carried, over the payload range (realistic).

The LQ preview controller and the MPC are designed once, for the paper's
11 515 kg load ("nominal"), and run on the truck carrying 2 500 … 11 515 kg
(levelled); the MPC is also designed for the payload carried ("mpc for its
payload", the payload taken as known).  4 ISO C seeds of 10 s each, against
passive on the same roads and sensor noise; prints the mean a_w cut with its
95 % Student-t interval, the tyre-load RMS against passive, lift-off and
travel.  About 3 minutes on 2 cores.

    python docs/examples/payload_nominal.py
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from scenarios.realism import REALISTIC
from scenarios.roads import make_road
from suspension import TruckModel
from suspension.payload import PAYLOAD_RANGE, with_payload
from suspension.tables import Table

SEEDS = range(4)
DURATION = 10.0
#: (label, controller name, designed for the payload carried?)
DESIGNS = (
    ("lq-preview", "lq-preview", False),
    ("mpc", "mpc", False),
    ("mpc for its payload", "mpc", True),
)


def scores(plant: TruckModel, design: TruckModel, name: str) -> np.ndarray:
    """Per seed: a_w, tyre-load RMS rear and front, lift-off share, peak travel."""
    out = []
    for seed in SEEDS:
        road = make_road("iso:C", speed=20.0, seed=seed, length=300)
        controller = REALISTIC.controller(name, design, road)
        sc = REALISTIC.run(
            plant, road, controller, DURATION, seed=seed, engine="fixed-step"
        ).scorecard
        travel = max(sc.travel_peak_rear, sc.travel_peak_front)
        out.append(
            (sc.a_w, sc.tyre_load_rms_rear, sc.tyre_load_rms_front, sc.lift_off_fraction, travel)
        )
    return np.array(out)


def row(mass: float, label: str, x: np.ndarray, passive: np.ndarray) -> list[str]:
    cut = 100 * (x[:, 0] / passive[:, 0] - 1)
    half = stats.t.ppf(0.975, len(cut) - 1) * cut.std(ddof=1) / np.sqrt(len(cut))
    tyre = [100 * (x[:, k].mean() / passive[:, k].mean() - 1) for k in (1, 2)]
    return [
        f"{mass:.0f}",
        label,
        f"{x[:, 0].mean():.4f}",
        f"{cut.mean():+.1f} % [{cut.mean() - half:+.1f}, {cut.mean() + half:+.1f}]",
        f"{tyre[0]:+.1f} / {tyre[1]:+.1f} %",
        f"{100 * x[:, 3].max():.1f} %",
        f"{1e3 * x[:, 4].max():.0f}",
    ]


def main() -> None:
    nominal = TruckModel()
    heads = ["payload kg", "design", "a_w", "cut vs passive [95 % CI]", "tyre rms R / F vs passive"]
    table = Table([*heads, "lift-off (max)", "travel mm (max)"], align_first_left=True)
    for mass in np.linspace(*PAYLOAD_RANGE, 5):
        plant = TruckModel(with_payload(nominal.parameters, float(mass)))
        passive = scores(plant, plant, "passive")
        table.add([f"{mass:.0f}", "passive", f"{passive[:, 0].mean():.4f}", "", "", "", ""])
        for label, name, own in DESIGNS:
            table.add(row(mass, label, scores(plant, plant if own else nominal, name), passive))
        print(table.text().splitlines()[-1], flush=True)
    print(table.markdown())


if __name__ == "__main__":
    main()
