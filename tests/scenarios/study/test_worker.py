"""One run of a study (scenarios/study/worker.py): the truck of a point, and a bad value
that slipped past the load checks failing its row alone.
"""

from __future__ import annotations

import time

import pytest
from refusals import FAST_STUDY

from scenarios.study import Study, StudySpec
from scenarios.study.spec import Axis, StudyError
from scenarios.study.study_file import study_from_dict
from scenarios.study.worker import truck_parameters
from suspension import TruckParameters
from suspension.truck.payload import with_payload

_SLIPPED = [
    pytest.param("passive", "road.speed", -1.0, "speed", id="speed-negative"),
    pytest.param("passive", "road.class", "Z", "road_class", id="class-Z"),
    pytest.param("passive", "truck.m7", 0.0, "m7", id="m7-0"),
    pytest.param("passive", "truck.load_mass", -5.0, "truck.load_mass", id="load-mass-negative"),
    pytest.param("lqr", "lqr.comfort", -1.0, "comfort", id="weight-negative"),
    pytest.param("passive", "run.force_limit", -1.0, "force_limit", id="force-limit-negative"),
]


def test_study_axes_payload_levelled_and_load_mass():
    assert truck_parameters({"truck.payload": 4750.0}) == with_payload(None, 4750.0)
    sunk = truck_parameters({"truck.payload": 9250.0, "truck.levelled": False})
    assert sunk.l13 < TruckParameters().l13
    assert truck_parameters({"truck.load_mass": 20000.0}).m7 == 20000.0  # no range
    spec = study_from_dict(
        {
            "controllers": ["passive"],
            "axes": {"truck.payload": [2500.0, 11515.0], "truck.levelled": [True, False]},
        }
    )
    assert len(spec.points()) == 4
    with pytest.raises(StudyError, match=r"truck\.payload"):
        study_from_dict({"controllers": ["passive"], "axes": {"truck.payload": [50.0]}})
    with pytest.raises(ValueError, match=r"or truck\.load_mass, not both"):
        truck_parameters({"truck.payload": 3000.0, "truck.load_mass": 3000.0})


@pytest.mark.parametrize("controller, path, value, fragment", _SLIPPED)
def test_a_bad_value_that_slips_past_the_checks_is_a_failed_row(
    controller, path, value, fragment, tmp_path
):
    """A StudySpec built in Python is not checked: its bad point must fail alone, clearly."""
    spec = StudySpec(
        name="slipped",
        scenario="iso-c-20",
        controllers=(controller,),
        axes=(Axis(path, (value,)),),
        run={"engine": "fixed-step", "duration": 1.0},
    )
    start = time.perf_counter()
    done = Study(spec, tmp_path / "out").run(executor="serial", progress=False)
    assert done.failed == 1, done.results.to_dict("records")
    error = done.results["error"].iloc[0]
    assert fragment in error, error
    assert time.perf_counter() - start < FAST_STUDY
