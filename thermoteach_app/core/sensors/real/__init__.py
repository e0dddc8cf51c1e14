"""Real sensor backends: RealSense depth + colour, radiometric thermal cameras, the synchronized head.

Importing this package imports no device SDK: ``pyrealsense2`` and ``harvesters`` are imported by
``connect()`` (:func:`~thermoteach_app.core.sensors.real.errors.import_sdk`).
"""

from thermoteach_app.core.sensors.real.errors import DeviceError, MissingSdkError
from thermoteach_app.core.sensors.real.head import RealSensorHead
from thermoteach_app.core.sensors.real.realsense import RealSenseCamera
from thermoteach_app.core.sensors.real.sync import ClockMapper, NearestMatcher
from thermoteach_app.core.sensors.real.thermal import (
    GigEThermalCamera,
    ThermalCamera,
    ThermalImage,
    UvcThermalCamera,
    counts_to_celsius,
)

__all__ = [
    "ClockMapper",
    "DeviceError",
    "GigEThermalCamera",
    "MissingSdkError",
    "NearestMatcher",
    "RealSenseCamera",
    "RealSensorHead",
    "ThermalCamera",
    "ThermalImage",
    "UvcThermalCamera",
    "counts_to_celsius",
]
