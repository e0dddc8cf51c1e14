"""RGB-D-T sensors: the :class:`Sensor` protocol, the simulated teaching cell, replay, real backends."""

from thermoteach_app.core.sensors.base import Sensor, SensorError

__all__ = ["Sensor", "SensorError"]
