"""The realism decomposition (scenarios/experiments/decomposition.py): one realism at a time."""

from __future__ import annotations

from scenarios.experiments.decomposition import decomposition_steps
from scenarios.loop import IDEAL, REALISTIC


def test_decomposition_adds_one_realism_at_a_time():
    steps = decomposition_steps()
    assert steps[0] == ("ideal", IDEAL.replace(sample_time=REALISTIC.sample_time))
    last = steps[-1][1]
    assert last.sensors is REALISTIC.sensors and last.preview == REALISTIC.preview
    assert last.actuation == REALISTIC.actuation and last.tyre_contact == REALISTIC.tyre_contact
