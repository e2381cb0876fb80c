"""Roads, runs and the command line: what drives the truck and its controllers."""

from .roads import (ISO8608_CLASSES, CosineBump, FlatRoad, FourierRoad, ISO8608Road,
                    PaperRoad, Pothole, Road, make_road)

from .closed_loop import ClosedLoopResult, run_closed_loop
from .compare import compare

__all__ = ["ClosedLoopResult", "run_closed_loop", "compare","ISO8608_CLASSES", "CosineBump", "FlatRoad", "FourierRoad", "ISO8608Road",
           "PaperRoad", "Pothole", "Road", "make_road"]
