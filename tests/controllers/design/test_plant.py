"""The design plant (controllers/design/plant.py): what it refuses."""

import pytest

from controllers import make_controller
from suspension import TruckModel


@pytest.mark.parametrize("name", ["lqr", "lqg", "hinf", "mpc"])
def test_a_truck_without_actuators_is_refused_by_every_model_based_design(name):
    """Not an IndexError from python-control: a ValueError saying what is missing."""
    with pytest.raises(ValueError, match=r"model has no actuators \(actuators=\(\)\)"):
        make_controller(name, TruckModel(actuators=()))
