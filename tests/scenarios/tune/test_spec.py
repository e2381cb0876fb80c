"""Tune files (scenarios/tune/spec.py): the shipped one, and bad ones naming the key."""

import pytest
from tune_files import SMALL_TUNE

from scenarios.tune import TuneError, load_tune, tune_from_dict


@pytest.mark.parametrize(
    "change, word",
    [
        ({"controller": "passive"}, "controller"),
        ({"search": {"bogus": {"low": 1, "high": 2}}}, "search.bogus"),
        ({"search": {"effort": {"low": 2, "high": 1}}}, "search.effort"),
        ({"test_seeds": [0]}, "held out"),
        ({"trials": 0}, "trials"),
        ({"constraints": {"force": 1.0}}, "force"),
        ({"mode": "fast"}, "mode"),
        ({"also_hold_on": "large-bump"}, "also_hold_on must be a list"),
        ({"also_hold_on": ["no-such-road"]}, "also_hold_on"),
        ({"also_hold_on": ["large-bump", "large-bump"]}, "twice"),
        # said before any trial, naming the file's key (was t_end, from the first run)
        ({"duration": 0.01}, r"duration: duration = 0.01 s is not longer than the sample"),
        # a log range needs low > 0 (the message said ">= 0")
        ({"search": {"effort": {"low": -5.0, "high": 1.0, "log": True}}}, r"low.*> 0"),
        ({"search": {"effort": {"low": 0.0, "high": 1.0, "log": True}}}, r"low.*> 0"),
    ],
)
def test_bad_tune_files_name_the_key(change, word):
    with pytest.raises(TuneError, match=word):
        tune_from_dict({**SMALL_TUNE, **change}, "bad")


def test_the_shipped_tune_files_load():
    assert load_tune("lqr-iso-c").controller == "lqr"
    assert load_tune("mpc-iso-c").controller == "mpc"
