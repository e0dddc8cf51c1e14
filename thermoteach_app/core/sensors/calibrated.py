"""A sensor whose frames are fused with a calibration of the user's instead of its own rig.

Real sensor heads report the rig of their last calibration; the simulated cell knows its true
rig. To let fusion, estimation and path planning run on an *estimated* calibration, as they do
on a real cell, :class:`CalibratedSensor` passes another sensor's frames through unchanged and
reports the rig of a calibration file. The wrapped sensor's own rig is kept in the metadata
under ``"true_rig"`` so that experiments can compare against it.
"""

from __future__ import annotations

from typing import Any

from thermoteach_app.core.frames import Frame, FrameTruth, Rig
from thermoteach_app.core.sensors.base import Sensor


class CalibrationMismatchError(ValueError):
    """The calibration's cameras do not match the sensor's image sizes."""


class CalibratedSensor:
    """Frames of ``sensor``, fused with ``rig`` (for example from ``calibration.load_rig``).

    Raises :class:`CalibrationMismatchError` if an image size of ``rig`` differs from the
    sensor's: a calibration made at another resolution cannot be used as it is.
    """

    def __init__(self, sensor: Sensor, rig: Rig, *, calibration_source: str = "") -> None:
        own = sensor.rig
        for name in ("depth_camera", "rgb_camera", "thermal_camera"):
            a, b = getattr(own, name), getattr(rig, name)
            if (a.width, a.height) != (b.width, b.height):
                where = f"calibration {calibration_source}" if calibration_source else "calibration"
                raise CalibrationMismatchError(
                    f"{where}: {name} is {b.width}x{b.height}, the sensor delivers {a.width}x{a.height}"
                )
        self._sensor = sensor
        self._rig = rig
        self._source = calibration_source

    @property
    def rig(self) -> Rig:
        return self._rig

    @property
    def frame_rate_hz(self) -> float:
        return self._sensor.frame_rate_hz

    def read(self) -> Frame | None:
        return self._sensor.read()

    def truth(self) -> FrameTruth | None:
        return self._sensor.truth()

    def metadata(self) -> dict[str, Any]:
        meta = dict(self._sensor.metadata())
        meta["calibration"] = self._source
        meta["true_rig"] = self._sensor.rig.to_dict()
        return meta

    def stroke_truth(self) -> Any:
        """The wrapped sensor's stroke ground truth, if it has one (the simulator)."""
        fn = getattr(self._sensor, "stroke_truth", None)
        return fn() if callable(fn) else None

    @property
    def n_frames(self) -> int | None:
        return getattr(self._sensor, "n_frames", None)

    def close(self) -> None:
        self._sensor.close()
