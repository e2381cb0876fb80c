"""The payload rule (suspension/truck/payload.py): range, inertia, levelled and
not-levelled rest.
"""

import numpy as np
import pytest

from suspension import TruckModel, TruckParameters
from suspension.analysis.linearization import linearize
from suspension.truck.payload import (
    EMPTY_PAYLOAD,
    GYRATION_RADIUS,
    PAPER_PAYLOAD,
    Payload,
    exact_linearization,
    with_payload,
)


def test_levelled_payload_keeps_the_radius_of_gyration_and_the_design_height():
    p = with_payload(None, 7000.0)
    assert p.m7 == 7000.0
    assert np.sqrt(p.I7 / p.m7) == pytest.approx(GYRATION_RADIUS, rel=1e-12)
    assert with_payload(None, PAPER_PAYLOAD) == TruckParameters()
    model = TruckModel(p)
    assert np.max(np.abs(model.equilibrium.residual)) < 1e-6  # at rest at p = 0


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"mass": 100.0}, "payload mass"),
        ({"mass": 2e4}, "payload mass"),
        ({"mass": float("nan")}, "payload mass"),
        ({"mass": 5000.0, "reference_mass": 1.0}, "reference_mass"),
        ({"mass": 5000.0, "levelled": "no"}, "levelled"),
    ],
)
def test_bad_payloads_are_refused_by_name(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Payload(**kwargs)


def test_not_levelled_truck_sinks_and_its_equivalent_matches_the_exact_linearisation():
    payload = Payload(PAPER_PAYLOAD, levelled=False)  # springs set for the empty truck
    rest = payload.rest()
    assert rest.residual < 1e-6
    assert rest.deflection["13"] < -0.05 and rest.deflection["23"] < 0  # sunk
    assert rest.p[2] < 0  # the chassis lower
    params = payload.parameters()
    assert params.l13 == pytest.approx(TruckParameters().l13 + rest.deflection["13"])
    A, B = exact_linearization(payload)
    lin = linearize(TruckModel(params), outputs=("p1",), road_inputs=False)
    scale = np.max(np.abs(A))
    assert np.max(np.abs(A - np.asarray(lin.A))) / scale < 5e-3  # the rest attitude only
    levelled = linearize(TruckModel(with_payload(None, PAPER_PAYLOAD)), ("p1",), road_inputs=False)
    # the sunk truck's stiffer springs are a real change, far beyond that difference
    assert np.max(np.abs(A - np.asarray(levelled.A))) / scale > 0.1
    assert np.max(np.abs(B - np.asarray(lin.B))) / np.max(np.abs(B)) < 5e-3


def test_not_levelled_at_the_reference_is_the_levelled_truck():
    assert Payload(EMPTY_PAYLOAD, levelled=False).parameters() == with_payload(None, EMPTY_PAYLOAD)
