"""The truck's drawing is made from its parameters: moved lever arms move in the picture."""

import pytest
from matplotlib.patches import Circle

from suspension import TruckParameters
from suspension.truck.drawing import draw_truck


@pytest.mark.parametrize(
    "parameters",
    [TruckParameters(), TruckParameters().replace(a13=2.6, a23=1.9)],
    ids=["paper", "moved-axles"],
)
def test_the_wheels_sit_where_the_lever_arms_put_them(parameters):
    fig = draw_truck(parameters)
    (ax,) = fig.axes
    wheels = sorted(p.center[0] for p in ax.patches if isinstance(p, Circle))
    assert wheels == pytest.approx([-parameters.a13, parameters.a23])


def test_every_coordinate_and_element_is_labelled(tmp_path):
    fig = draw_truck()
    texts = " ".join(t.get_text() for t in fig.axes[0].texts)
    for name in [f"p{k}" for k in range(1, 12)]:
        assert name in set(texts.split()), name
    labels = set(texts.replace("\n", " ").split())
    for element in ("10", "20", "13", "23", "34", "43", "35", "53", "56", "37"):
        assert element in labels, element
    for body in range(1, 8):
        assert f"body {body}" in texts
    written = draw_truck(path=tmp_path / "truck.png")
    assert written is not None and (tmp_path / "truck.png").stat().st_size > 30_000
