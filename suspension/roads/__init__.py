"""Roads: height profiles in space driven at a speed, the plant's input.

The truck places its wheels on a road with its own wheelbase
(:meth:`suspension.TruckModel.wheel_inputs`); :class:`Road` is the complete
interface the simulator and the controllers use.
"""

from suspension.roads.base import FlatRoad, Road
from suspension.roads.events import CosineBump, Pothole
from suspension.roads.fourier import FourierRoad, PaperRoad
from suspension.roads.iso8608 import (
    ISO8608_CLASSES,
    ISO8608_N0,
    ISO8608_WAVINESS,
    ISO8608Road,
    iso8608_gd0,
)
from suspension.roads.multisine import MultisineRoad

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "ISO8608_WAVINESS",
    "CosineBump",
    "FlatRoad",
    "FourierRoad",
    "ISO8608Road",
    "MultisineRoad",
    "PaperRoad",
    "Pothole",
    "Road",
    "iso8608_gd0",
]
