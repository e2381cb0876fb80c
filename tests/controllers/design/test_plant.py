"""The design plant (controllers/design/plant.py): what it refuses."""

import pytest

from controllers import design_names, make_controller
from suspension import TruckModel


@pytest.mark.parametrize("name", [n for n in design_names() if n != "passive"])
def test_a_truck_without_actuators_is_refused_by_every_active_design(name):
    """Not an IndexError from python-control, nor a skyhook of no gains: a ValueError
    saying what is missing."""
    with pytest.raises(ValueError, match=r"model has no actuators \(actuators=\(\)\)"):
        make_controller(name, TruckModel(actuators=()))
