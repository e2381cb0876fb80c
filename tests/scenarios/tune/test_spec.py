"""Tune files (scenarios/tune/spec.py): the shipped one, and bad ones naming the key."""

import pytest

from scenarios.tune import TuneError, load_tune, tune_from_dict

SMALL = {
    "scenario": "iso-c-20",
    "controller": "lqr",
    "mode": "ideal",  # exact state: the quickest closed loops
    "duration": 3.0,
    "train_seeds": [0, 1],
    "test_seeds": [7],
    "trials": 4,
    "seed": 3,
    "search": {"effort": {"low": 0.02, "high": 5.0, "log": True}},
    "constraints": {"tyre_load_increase": 0.10, "travel_limit": 0.1, "force_rms": 6000.0},
}


@pytest.mark.parametrize(
    "change, word",
    [
        ({"controller": "mpc"}, "controller"),
        ({"search": {"bogus": {"low": 1, "high": 2}}}, "search.bogus"),
        ({"search": {"effort": {"low": 2, "high": 1}}}, "search.effort"),
        ({"test_seeds": [0]}, "held out"),
        ({"trials": 0}, "trials"),
        ({"constraints": {"force": 1.0}}, "force"),
        ({"mode": "fast"}, "mode"),
    ],
)
def test_bad_tune_files_name_the_key(change, word):
    with pytest.raises(TuneError, match=word):
        tune_from_dict({**SMALL, **change}, "bad")


def test_the_shipped_tune_file_loads():
    assert load_tune("lqr-iso-c").controller == "lqr"
