"""The real sensor head as the calibration wizard's live source.

The wizard needs each sensor's own image, not a fused cloud (the rig is what is being
calibrated): the colour image, the thermal image in degrees Celsius, and the 3D sensor's
infrared intensity with its depth (:class:`~thermoteach_app.core.calibration.wizard.LiveFrame`).
:class:`RealCalibrationSource` takes them from a RealSense streaming its left infrared image
(:class:`~thermoteach_app.core.sensors.real.realsense.RealSenseCamera` with ``infrared=True``)
and a radiometric thermal camera
(:class:`~thermoteach_app.core.sensors.real.thermal.ThermalCamera`). The board is held still
for a capture (the wizard waits for steady frames), so the latest image of each camera is
taken as it comes; no time matching as in
:class:`~thermoteach_app.core.sensors.real.head.RealSensorHead`.

The 3D sensor's camera model is the RealSense's factory calibration, read at connect (it
defines the ``"sensor"`` frame); the RGB and thermal image sizes are the streams'.
"""

from __future__ import annotations

from typing import Any

from thermoteach_app.core.calibration.wizard import LiveFrame
from thermoteach_app.core.frames import RGB, THERMAL
from thermoteach_app.core.geometry import CameraModel
from thermoteach_app.core.sensors.real.errors import DeviceError


class RealCalibrationSource:
    """Live frames of the real head for the calibration wizard (see the module docstring).

    Parameters
    ----------
    depth_colour:
        A :class:`~thermoteach_app.core.sensors.real.realsense.RealSenseCamera` made with
        ``infrared=True`` (not yet connected).
    thermal:
        The thermal camera (not yet connected).
    timeout_s:
        How long :meth:`render` waits for each camera (s) before a :class:`DeviceError`.
    """

    description = "real sensor head"

    def __init__(self, depth_colour: Any, thermal: Any, timeout_s: float = 2.0) -> None:
        if not getattr(depth_colour, "infrared", False):
            raise ValueError(
                "the calibration needs the RealSense's infrared image: make it with infrared=True"
            )
        self.depth_colour = depth_colour
        self.thermal = thermal
        self.timeout_s = float(timeout_s)
        self._sizes: dict[str, tuple[int, int]] = {}
        self.connected = False

    def connect(self) -> None:
        """Connect both cameras and read one frame of each (blocking: run it off a GUI thread).

        A camera that does not connect or delivers nothing raises :class:`DeviceError`; the
        other is closed again.
        """
        try:
            self.depth_colour.connect()
            self.thermal.connect()
            first = self.render()
        except Exception:
            self.close()
            raise
        assert first.rgb is not None and first.thermal_c is not None
        self._sizes = {
            RGB: (int(first.rgb.shape[1]), int(first.rgb.shape[0])),
            THERMAL: (int(first.thermal_c.shape[1]), int(first.thermal_c.shape[0])),
        }
        self.connected = True

    @property
    def depth_camera(self) -> CameraModel:
        """The 3D sensor's factory camera model (after :meth:`connect`)."""
        cam = self.depth_colour.device_depth_camera
        if cam is None:
            raise DeviceError("the RealSense is not connected: no factory calibration yet")
        return cam

    def image_size(self, name: str) -> tuple[int, int]:
        """(width, height) of the ``"rgb"`` or ``"thermal"`` images (after :meth:`connect`)."""
        if name not in self._sizes:
            raise DeviceError(f"no {name} image yet: connect the sensor head first")
        return self._sizes[name]

    def render(self) -> LiveFrame:
        """The latest image of every camera.

        Raises
        ------
        DeviceError
            A camera delivered nothing within ``timeout_s`` (the message names it).
        """
        dc = self.depth_colour.wait(self.timeout_s)
        if dc.intensity is None:
            raise DeviceError("the RealSense delivered no infrared image (made without infrared=True?)")
        th = self.thermal.grab(self.timeout_s)
        if th is None:
            raise DeviceError(f"the thermal camera delivered no image within {self.timeout_s:g} s")
        return LiveFrame(dc.rgb, th.temperature_c, dc.intensity, dc.depth_m)

    def close(self) -> None:
        """Close both cameras; safe to call twice."""
        self.connected = False
        for cam in (self.thermal, self.depth_colour):
            try:
                cam.close()
            except Exception:  # noqa: BLE001 - closing: a camera that never opened may complain
                pass
