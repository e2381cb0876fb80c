"""Design and run in one (scenarios/loop/design_and_run.py): the study's worker and
compare go through it and agree run by run.
"""

import numpy as np
import pytest

from controllers import design_names
from scenarios.experiments.compare import compare
from scenarios.loop import IDEAL, REALISTIC, design_and_run
from scenarios.study import Study, study_from_dict
from suspension import ISO8608Road, TruckModel

#: Duration of each run of the study-against-compare check (s).
DURATION = 2.0


#: The ideal loop's check on a design of each kind (every design goes through the
#: realistic one, the default; the two share the path but for the conditions).
IDEAL_SAMPLE = ["passive", "lqg", "hinf-robust", "lq-preview", "mpc"]


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["ideal", "realistic"])
def test_a_study_of_every_design_equals_compare_run_by_run(mode, tmp_path):
    """The study's workers (other processes, one BLAS thread each) and compare (this
    process) design and run through the one function, to the same numbers."""
    names = list(design_names()) if mode == "realistic" else IDEAL_SAMPLE
    spec = study_from_dict(
        {
            "scenario": "iso-c-20",
            "controllers": names,
            "run": {"duration": DURATION, "mode": mode},
            "axes": {"road.seed": [1]},  # a seed of its own: the noise seed is the road's
        },
        "every-design",
    )
    study = Study(spec, tmp_path / "study")
    results = study.run(executor="dask", workers=2, progress=False).results
    assert (results["error"] == "").all(), results.loc[results["error"] != "", "error"].tolist()
    conditions = REALISTIC if mode == "realistic" else IDEAL
    for seed in (1,):
        road = ISO8608Road("C", speed=20.0, seed=seed)
        runs = compare(
            road,
            names,
            DURATION,
            model=TruckModel(),
            conditions=conditions,
            seed=seed,
            progress=False,
            engine="fixed-step",
        )
        assert set(runs) == set(names)
        for name, run in runs.items():
            row = results[(results["controller"] == name) & (results["road.seed"] == seed)]
            assert row["a_w"].iloc[0] == pytest.approx(run.scorecard.a_w, rel=1e-9), name
            # the MPC's deadline is modelled: the same verdict in both, whatever the load
            assert np.nan_to_num(row["deadline_misses"].iloc[0]) == (
                run.solve_times.get("deadline_misses") or 0
            ), name


def test_a_run_without_a_road_is_refused_before_the_design():
    """None drove a flat road without a word (a_w 0.006, a plausible score)."""
    with pytest.raises(TypeError, match=r"road must be a suspension\.roads\.Road.*NoneType"):
        design_and_run("skyhook", TruckModel(), None, 1.0, engine="fixed-step")
