"""What stands between a controller and the truck: actuators, sensors, preview sensor.

:class:`Conditions` bundles them with the plant's tyre law and the sample
rate; :data:`REALISTIC` is the default of every closed loop, :data:`IDEAL`
is asked for by name.
"""

from suspension.hardware.actuator import IDEAL_ACTUATION, Actuation, Actuator
from suspension.hardware.conditions import (
    ABSOLUTE_PREVIEW,
    IDEAL,
    MODES,
    REALISTIC,
    Conditions,
    conditions_for,
)
from suspension.hardware.design_assumptions import DesignAssumptions
from suspension.hardware.preview_sensor import BODY_MOUNTED_PREVIEW, MOUNTINGS, PreviewSpec
from suspension.hardware.sensors import Sensor, SensorSet

__all__ = [
    "ABSOLUTE_PREVIEW",
    "BODY_MOUNTED_PREVIEW",
    "IDEAL",
    "IDEAL_ACTUATION",
    "MODES",
    "MOUNTINGS",
    "REALISTIC",
    "Actuation",
    "Actuator",
    "Conditions",
    "DesignAssumptions",
    "PreviewSpec",
    "Sensor",
    "SensorSet",
    "conditions_for",
]
