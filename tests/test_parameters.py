import math

import pytest

from suspension import TruckParameters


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
