"""A real RGB-D-T sensor head: a RealSense depth + colour camera and a radiometric thermal camera.

:class:`RealSensorHead` implements :class:`~thermoteach_app.core.sensors.base.Sensor`. It reads
one RealSense frameset per frame, pulls thermal images until one is at or after the depth
frame's time, and pairs the depth frame with the nearest thermal image within ``max_skew_s``
(:class:`~thermoteach_app.core.sensors.real.sync.NearestMatcher`); unmatched framesets are
dropped and counted by reason (:attr:`RealSensorHead.drops`). Frame timestamps are host-clock
seconds from the first frame handed out.

The rig comes from a calibration file (required: fusion needs the thermal camera's pose). Depth
and colour intrinsics and ``T_sensor_rgb`` missing from the file are taken from the RealSense's
factory calibration at connect; the thermal camera, ``T_sensor_thermal`` and ``T_base_sensor``
must be in the file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, read_calibration
from thermoteach_app.core.frames import RGB, SENSOR, THERMAL, Frame, FrameTruth, Rig
from thermoteach_app.core.sensors.real.errors import DeviceError
from thermoteach_app.core.sensors.real.realsense import RealSenseCamera
from thermoteach_app.core.sensors.real.sync import DROP_RGB_SKEW, NearestMatcher
from thermoteach_app.core.sensors.real.thermal import ThermalCamera
from thermoteach_app.errors import InputFileError


class RealSensorHead:
    """RealSense depth + colour and a thermal camera, synchronized into :class:`Frame` objects.

    Parameters
    ----------
    depth_colour:
        The RealSense camera (not yet connected).
    thermal:
        The thermal camera (not yet connected).
    calibration:
        Calibration file (``thermoteach calibrate rig``) with at least the thermal camera,
        ``T_sensor_thermal`` and ``T_base_sensor``.
    max_skew_s:
        Largest time difference accepted between a depth frame and its thermal image (s);
        half a frame interval of the faster stream is the natural choice (8 ms at 60 Hz).
    timeout_s:
        Wait for a frame of either camera before the device counts as lost (s).
    max_consecutive_drops:
        Framesets dropped in a row before ``read()`` gives up with a :class:`DeviceError` that
        lists the reasons (a thermal camera that stopped, clocks far apart).
    """

    def __init__(
        self,
        depth_colour: RealSenseCamera,
        thermal: ThermalCamera,
        calibration: str | Path,
        *,
        max_skew_s: float = 0.01,
        timeout_s: float = 2.0,
        max_consecutive_drops: int = 100,
    ) -> None:
        self.calibration_path = Path(calibration)
        self._record = read_calibration(self.calibration_path)  # InputFileError naming the file
        self._check_calibration(self._record)
        self._dc, self._thermal = depth_colour, thermal
        self._matcher: NearestMatcher[np.ndarray] = NearestMatcher(max_skew_s)
        self.max_skew_s = float(max_skew_s)
        self.timeout_s = float(timeout_s)
        self.max_consecutive_drops = int(max_consecutive_drops)
        self._rig: Rig | None = self._build_rig(None) if self._complete() else None
        self._connected = False
        self._count = 0
        self._t0: float | None = None

    # -- calibration ------------------------------------------------------------------------
    def _check_calibration(self, rec: CalibrationRecord) -> None:
        if THERMAL not in rec.cameras:
            raise InputFileError(
                self.calibration_path, "camera 'thermal' is missing: calibrate the thermal camera"
            )
        for name in ("T_sensor_thermal", "T_base_sensor"):
            if name not in rec.transforms:
                hint = " (run the robot registration)" if name == "T_base_sensor" else ""
                raise InputFileError(self.calibration_path, f"transform {name} is missing{hint}")

    def _complete(self) -> bool:
        r = self._record
        return SENSOR in r.cameras and RGB in r.cameras and "T_sensor_rgb" in r.transforms

    def _build_rig(self, dc: RealSenseCamera | None) -> Rig:
        r = self._record
        depth = r.cameras.get(SENSOR) or (dc.device_depth_camera if dc else None)
        rgb = r.cameras.get(RGB) or (dc.device_rgb_camera if dc else None)
        t_rgb = r.transforms.get("T_sensor_rgb") or (dc.device_T_sensor_rgb if dc else None)
        if depth is None or rgb is None or t_rgb is None:
            raise DeviceError("the RealSense reported no factory calibration")
        return Rig(
            depth,
            rgb,
            r.cameras[THERMAL],
            t_rgb,
            r.transforms["T_sensor_thermal"],
            r.transforms["T_base_sensor"],
        )

    def _check_sizes(self, rig: Rig) -> None:
        for name, size in (("depth_camera", self._dc.depth_size), ("rgb_camera", self._dc.colour_size)):
            cam = getattr(rig, name)
            if (cam.width, cam.height) != tuple(size):
                raise InputFileError(
                    self.calibration_path,
                    f"{name} is {cam.width}x{cam.height}, the RealSense is configured for {size[0]}x{size[1]}",
                )

    # -- Sensor protocol --------------------------------------------------------------------
    @property
    def rig(self) -> Rig:
        """The calibration's rig (device intrinsics where the file has none, known after connect)."""
        if self._rig is None:
            raise DeviceError(
                f"{self.calibration_path}: the rig needs the RealSense's intrinsics: connect first"
            )
        return self._rig

    @property
    def frame_rate_hz(self) -> float:
        """The RealSense's nominal rate; dropped framesets make the delivered rate lower."""
        return float(self._dc.fps)

    @property
    def drops(self) -> dict[str, int]:
        """Framesets dropped so far, by reason (``thermal_skew``, ``no_thermal``, ``rgb_skew``)."""
        return dict(self._matcher.drops)

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        """Start both cameras (imports their SDKs); the thermal camera is closed again on failure."""
        if self._connected:
            return
        self._dc.connect()
        try:
            self._rig = self._build_rig(self._dc)
            self._check_sizes(self._rig)
            self._thermal.connect()
        except BaseException:
            self._dc.close()
            raise
        self._connected = True

    def read(self) -> Frame:
        """The next synchronized frame (a live head never ends; :class:`DeviceError` if a camera is lost)."""
        if not self._connected:
            raise DeviceError("the sensor head is not connected")
        dropped = 0
        while True:
            dc = self._dc.wait(self.timeout_s)
            frame = None
            if abs(dc.rgb_time_s - dc.depth_time_s) > self.max_skew_s:
                self._matcher.count_drop(DROP_RGB_SKEW)
            else:
                self._pull_thermal(dc.depth_time_s)
                hit = self._matcher.match(dc.depth_time_s)
                if hit is not None:
                    frame = self._frame(
                        dc.depth_m, dc.rgb, hit.item, dc.depth_time_s, dc.rgb_time_s, hit.time_s
                    )
            if frame is not None:
                return frame
            dropped += 1
            if dropped >= self.max_consecutive_drops:
                raise DeviceError(
                    f"no synchronized frame in {dropped} RealSense framesets (max skew {self.max_skew_s} s); "
                    f"drops so far: {self.drops}"
                )

    def _pull_thermal(self, t_depth: float) -> None:
        shape = (self.rig.thermal_camera.height, self.rig.thermal_camera.width)
        while self._matcher.needs_more(t_depth):
            img = self._thermal.grab(self.timeout_s)
            if img is None:
                return
            if img.temperature_c.shape != shape:
                raise InputFileError(
                    self.calibration_path,
                    f"thermal_camera is {shape[1]}x{shape[0]}, the thermal camera delivers "
                    f"{img.temperature_c.shape[1]}x{img.temperature_c.shape[0]}",
                )
            self._matcher.push(img.time_s, img.temperature_c)

    def _frame(self, depth_m, rgb, thermal_c, t_depth: float, t_rgb: float, t_thermal: float) -> Frame:  # noqa: ANN001
        if self._t0 is None:
            self._t0 = min(t_depth, t_rgb, t_thermal)
        t0 = self._t0
        stamps = {"depth": t_depth - t0, "rgb": t_rgb - t0, "thermal": t_thermal - t0}
        if not all(math.isfinite(v) for v in stamps.values()):
            raise DeviceError(f"non-finite timestamps from the cameras: {stamps}")
        frame = Frame(self._count, depth_m, rgb, np.asarray(thermal_c, np.float32), stamps)
        self._count += 1
        return frame

    def truth(self) -> FrameTruth | None:
        """None: real frames have no ground truth."""
        return None

    def metadata(self) -> dict[str, Any]:
        return {
            "source": "realsense-thermal",
            "calibration": str(self.calibration_path),
            "max_skew_s": self.max_skew_s,
            "depth_colour": self._dc.metadata(),
            "thermal": self._thermal.metadata(),
            "frames_delivered": self._count,
            "drops": self.drops,
        }

    def close(self) -> None:
        """Stop both cameras; safe to call twice."""
        self._connected = False
        try:
            self._thermal.close()
        finally:
            self._dc.close()


__all__ = ["RealSensorHead"]
