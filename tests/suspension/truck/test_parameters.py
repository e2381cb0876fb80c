"""The truck's parameters (suspension/truck/parameters.py): the paper's values, units and
the values they refuse.
"""

from __future__ import annotations

import math

import pytest
from refusals import assert_refuses

import suspension
from suspension import TruckParameters

INF, NAN = math.inf, math.nan


def test_defaults_are_the_papers_truck():
    p = TruckParameters()
    assert p.total_mass == pytest.approx(18000.0)
    assert p.wheelbase == pytest.approx(4.5)
    # the load hinge and load spring are az1 + a37 = ez1 + e37 apart on both bodies
    assert p.az1 + p.a37 == pytest.approx(p.ez1 + p.e37)
    assert len(p.masses) == 11


@pytest.mark.parametrize(
    "name, value, fragment",
    [
        ("m1", -1450.0, "'m1'"),
        ("I7", 0.0, "'I7'"),
        ("k10", math.nan, "'k10'"),
        ("d13", -1.0, "'d13'"),
        ("a13", math.inf, "'a13'"),
        ("kappa", "1.4", "'kappa'"),
    ],
)
def test_bad_values_are_refused_naming_the_parameter(name, value, fragment):
    with pytest.raises(ValueError, match=fragment) as err:
        TruckParameters(**{name: value})
    assert "must be a finite number" in str(err.value)


def test_zero_damping_is_allowed_but_zero_mass_is_not():
    assert TruckParameters(d56=0.0).d56 == 0.0
    with pytest.raises(ValueError, match="> 0 kg"):
        TruckParameters(m6=0.0)


def test_replace_validates_and_rejects_unknown_names():
    p = TruckParameters().replace(m7=15000.0)
    assert p.m7 == 15000.0 and p.total_mass == pytest.approx(21485.0)
    with pytest.raises(ValueError, match="unknown truck parameter"):
        TruckParameters().replace(mass7=1.0)
    with pytest.raises(ValueError, match="'m7'"):
        TruckParameters().replace(m7=-1.0)


def test_every_parameter_is_documented_with_a_unit():
    doc = TruckParameters.describe()
    assert set(doc) == set(TruckParameters().as_dict())
    assert all(unit and meaning for unit, meaning in doc.values())


API_CASES = [
    # truck parameters and model
    pytest.param(lambda: suspension.TruckParameters(m1=-1), ValueError, "m1", id="m1-negative"),
    pytest.param(lambda: suspension.TruckParameters(k10=0), ValueError, "k10", id="k10-zero"),
    pytest.param(lambda: suspension.TruckParameters(d10=-1), ValueError, "d10", id="d10-negative"),
    pytest.param(lambda: suspension.TruckParameters(I3=INF), ValueError, "I3", id="I3-inf"),
    pytest.param(
        lambda: suspension.TruckParameters(gravity=NAN), ValueError, "gravity", id="gravity-nan"
    ),
    pytest.param(lambda: suspension.TruckParameters(m7="heavy"), ValueError, "m7", id="m7-string"),
    pytest.param(lambda: suspension.TruckParameters(m1=True), ValueError, "m1", id="m1-bool"),
    pytest.param(
        lambda: suspension.TruckParameters(mass=1.0),
        TypeError,
        "mass",
        id="parameters-unknown-keyword",
    ),
    pytest.param(
        lambda: suspension.TruckParameters().replace(mass=1.0),
        ValueError,
        "mass",
        id="parameters-replace-unknown",
    ),
]


@pytest.mark.parametrize("call, error, fragments", API_CASES)
def test_api_refuses_bad_input(call, error, fragments):
    assert_refuses(call, error, fragments)
