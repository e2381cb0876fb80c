"""A study's specification (scenarios/study/spec.py): Latin hypercube and random samples,
seeded and stratified.
"""

import numpy as np

from scenarios.study import study_from_dict

TINY = {
    "scenario": "iso-c-20",
    "controllers": ["passive", "lqr"],
    "run": {"duration": 2.0},
    "axes": {"road.seed": {"from": 0, "to": 2}},
}


def test_latin_hypercube_and_random_samples_are_seeded_and_stratified():
    spec = {
        **TINY,
        "axes": {
            "road.speed": {"low": 10.0, "high": 30.0},
            "truck.load_mass": {"low": 2500.0, "high": 11515.0},
        },
        "sampling": {"method": "lhs", "samples": 8, "seed": 4},
    }
    a, b = study_from_dict(spec).points(), study_from_dict(spec).points()
    assert a == b
    other = study_from_dict({**spec, "sampling": {"method": "lhs", "samples": 8, "seed": 5}})
    assert other.points() != a
    for axis, (lo, hi) in {"road.speed": (10, 30), "truck.load_mass": (2500, 11515)}.items():
        bins = np.floor((np.array([p[axis] for p in a]) - lo) / (hi - lo) * 8).astype(int)
        assert sorted(bins) == list(range(8))  # one sample in each of the 8 strata
    rnd = study_from_dict({**spec, "sampling": {"method": "random", "samples": 5}})
    assert len(rnd.points()) == 5
