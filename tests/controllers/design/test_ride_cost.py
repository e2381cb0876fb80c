"""The ride-cost weights (controllers/design/ride_cost.py): the values refused."""

from __future__ import annotations

import math

import pytest
from refusals import assert_refuses

import controllers
from controllers import RideWeights

INF, NAN = math.inf, math.nan


def test_the_effort_weight_must_be_positive():
    with pytest.raises(ValueError, match="effort"):
        RideWeights(effort=0.0)


API_CASES = [
    # controllers
    pytest.param(
        lambda: controllers.RideWeights(effort=0), ValueError, "effort", id="weights-effort-0"
    ),
    pytest.param(
        lambda: controllers.RideWeights(comfort=-1),
        ValueError,
        "comfort",
        id="weights-comfort-negative",
    ),
    pytest.param(
        lambda: controllers.RideWeights(travel_scale=NAN),
        ValueError,
        "travel_scale",
        id="weights-travel-scale-nan",
    ),
    pytest.param(
        lambda: controllers.RideWeights(wk_shaping="yes"),
        ValueError,
        "wk_shaping",
        id="weights-wk-shaping-string",
    ),
    pytest.param(
        lambda: controllers.RideWeights().replace(comfrot=1.0),
        TypeError,
        "comfrot",
        id="weights-replace-misspelt",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
