"""Roads, runs and the command line: what drives the truck and its controllers."""

from .roads import (ISO8608_CLASSES, CosineBump, FlatRoad, FourierRoad, ISO8608Road,
                    PaperRoad, Pothole, Road, make_road)

__all__ = ["ISO8608_CLASSES", "CosineBump", "FlatRoad", "FourierRoad", "ISO8608Road",
           "PaperRoad", "Pothole", "Road", "make_road"]
