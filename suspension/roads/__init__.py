"""Roads: height profiles in space driven at a speed, the plant's input.

The truck places its wheels on a road with its own wheelbase
(:meth:`suspension.TruckModel.wheel_inputs`); :class:`Road` is the complete
interface the simulator and the controllers use.
"""

from .base import FlatRoad, Road
from .events import CosineBump, Pothole
from .fourier import FourierRoad, PaperRoad
from .iso8608 import ISO8608_CLASSES, ISO8608_N0, ISO8608_WAVINESS, ISO8608Road, iso8608_gd0

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "ISO8608_WAVINESS",
    "CosineBump",
    "FlatRoad",
    "FourierRoad",
    "ISO8608Road",
    "PaperRoad",
    "Pothole",
    "Road",
    "iso8608_gd0",
]
