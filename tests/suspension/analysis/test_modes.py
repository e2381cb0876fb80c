"""Natural modes (suspension/analysis/modes.py): derived from the linear model and named."""

import numpy as np
import pytest

from suspension.analysis.modes import modes, plot_modes


def test_modes_are_derived_and_named(model, tmp_path):
    found = modes(model)
    assert sum(2 if m.oscillatory else 1 for m in found) == 20
    engine = [m for m in found if m.body == "engine" and m.damping < 0.02]
    assert len(engine) == 1 and 7.0 < engine[0].frequency_hz < 7.6  # lightly damped pitch
    seat = min(found, key=lambda m: m.frequency_hz)
    assert seat.body == "seat" and 0.4 < seat.frequency_hz < 0.6 and 0.6 < seat.damping < 0.8
    hop = [m for m in found if m.oscillatory and 9.0 < m.frequency_hz < 11.5]
    assert len(hop) == 2  # the two axle hop modes
    for m in found:  # eigenvalue and (frequency, damping) describe the same pole
        w = 2 * np.pi * m.frequency_hz
        assert m.eigenvalue.real == pytest.approx(-m.damping * w, rel=1e-9, abs=1e-9)
    plot_modes(found, str(tmp_path / "modes.png"))
    assert (tmp_path / "modes.png").exists()


def test_the_modes_plot_labels_every_mode_without_overlap(model):
    """Every mode's label on the frequency–damping map, no two labels on each other
    (the hop modes lie 1.4 Hz apart at the same damping), and a shape map of one row
    per oscillatory mode and one column per coordinate."""
    found = modes(model)
    fig = plot_modes(found)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    left, right = fig.axes[0], fig.axes[1]
    labels = [t for t in left.texts if t.get_text()]
    assert len(labels) == len(found)
    boxes = [t.get_window_extent(renderer) for t in labels]
    for i in range(len(boxes)):
        for j in range(i):
            assert not boxes[i].overlaps(boxes[j]), (labels[i].get_text(), labels[j].get_text())
    shapes = right.images[0].get_array()
    assert shapes.shape == (sum(m.oscillatory for m in found), 11)
    assert "[Hz]" in left.get_xlabel() and "[—]" in left.get_ylabel()
