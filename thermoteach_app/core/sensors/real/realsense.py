"""An Intel RealSense depth + colour camera through ``pyrealsense2`` (imported in ``connect()``).

Depth stays in the depth camera's own frame (the program's ``"sensor"`` frame): z16 counts times
the device's depth scale are z-depth in metres, 0 (no match) becomes NaN. Colour is its own
camera (``"rgb"``), placed by the calibration's ``T_sensor_rgb``; nothing is re-sampled.

For the calibration the left infrared imager's image comes too (``infrared=True``): on the
D4xx it is the image the depth is computed for, so its pixels are the depth's (the 3D sensor's
view of the board, :func:`~thermoteach_app.core.calibration.board3d.detect_board_3d`). The
projector's dot pattern would cover the board's squares in it, so the emitter is switched off
while the camera streams infrared; the stereo matching then works on the board's own texture.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import RGB, SENSOR
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.core.sensors.real.errors import DeviceError, import_sdk
from thermoteach_app.core.sensors.real.sync import ClockMapper


@dataclass(frozen=True)
class DepthColour:
    """One RealSense frameset.

    Attributes
    ----------
    depth_m:
        (H, W) float32 z-depth in metres, ``"sensor"`` frame, NaN where no depth.
    rgb:
        (h, w, 3) uint8 RGB.
    depth_time_s, rgb_time_s:
        Host-clock capture times (s).
    intensity:
        (H, W) uint8 left infrared image, the depth's pixels; None unless asked for.
    """

    depth_m: NDArray[np.float32]
    rgb: NDArray[np.uint8]
    depth_time_s: float
    rgb_time_s: float
    intensity: NDArray[np.uint8] | None = None


def z16_to_metres(z16: NDArray[np.uint16], depth_scale_m: float) -> NDArray[np.float32]:
    """(H, W) uint16 depth counts times ``depth_scale_m`` (m per count) to float32 metres, 0 -> NaN."""
    z = np.asarray(z16)
    if z.ndim != 2:
        raise ValueError(f"depth image must be (H, W), got {z.shape}")
    d = z.astype(np.float32) * np.float32(depth_scale_m)
    d[z == 0] = np.nan
    return d


def camera_from_intrinsics(intr: Any, name: str) -> CameraModel:
    """A :class:`CameraModel` from an ``rs.intrinsics`` (Brown-Conrady coefficients k1 k2 p1 p2 k3)."""
    coeffs = tuple(float(c) for c in list(intr.coeffs)[:5])
    return CameraModel(
        int(intr.width),
        int(intr.height),
        float(intr.fx),
        float(intr.fy),
        float(intr.ppx),
        float(intr.ppy),
        dist=coeffs if len(coeffs) == 5 else (0.0,) * 5,
        name=name,
    )


class RealSenseCamera:
    """Depth + colour streams of one RealSense (D415/D435/D455...).

    Parameters
    ----------
    serial:
        Device serial number; None takes the first camera.
    depth_size, colour_size:
        (width, height) of the streams (848 x 480 and 1280 x 720 are the D4xx sweet spots).
    fps:
        Frame rate of both streams (the same, so that the SDK pairs them).
    rs_module:
        The ``pyrealsense2`` module or a stand-in; default: imported on connect.
    clock:
        Host clock (s); frames stamped on a hardware clock are mapped onto it.
    infrared:
        Also stream the left infrared image (the calibration's view of the board), with the
        emitter off (see the module docstring).
    """

    def __init__(
        self,
        serial: str | None = None,
        *,
        depth_size: tuple[int, int] = (848, 480),
        colour_size: tuple[int, int] = (1280, 720),
        fps: int = 30,
        rs_module: Any = None,
        clock: Callable[[], float] = time.time,
        infrared: bool = False,
    ) -> None:
        self.serial = serial
        self.infrared = bool(infrared)
        self.depth_size, self.colour_size, self.fps = tuple(depth_size), tuple(colour_size), int(fps)
        self._rs = rs_module
        self._clock = clock
        self._mappers = {"depth": ClockMapper(), "rgb": ClockMapper()}
        self._pipeline: Any = None
        self.depth_scale_m = 0.0
        self.device_depth_camera: CameraModel | None = None
        self.device_rgb_camera: CameraModel | None = None
        self.device_T_sensor_rgb: Transform | None = None

    def connect(self) -> None:
        rs = self._rs or import_sdk("pyrealsense2", "pyrealsense2", "realsense", "the RealSense camera")
        self._rs = rs
        pipeline = rs.pipeline()
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.depth, *self.depth_size, rs.format.z16, self.fps)
        config.enable_stream(rs.stream.color, *self.colour_size, rs.format.rgb8, self.fps)
        if self.infrared:
            config.enable_stream(rs.stream.infrared, 1, *self.depth_size, rs.format.y8, self.fps)
        try:
            profile = pipeline.start(config)
        except Exception as exc:  # pyrealsense2 raises RuntimeError
            raise DeviceError(
                f"cannot start the RealSense camera {self.serial or '(first found)'}: {exc}"
            ) from None
        self._pipeline = pipeline
        depth_sensor = profile.get_device().first_depth_sensor()
        self.depth_scale_m = float(depth_sensor.get_depth_scale())
        if self.infrared and depth_sensor.supports(rs.option.emitter_enabled):
            depth_sensor.set_option(rs.option.emitter_enabled, 0)
        dp = profile.get_stream(rs.stream.depth).as_video_stream_profile()
        cp = profile.get_stream(rs.stream.color).as_video_stream_profile()
        self.device_depth_camera = camera_from_intrinsics(dp.get_intrinsics(), SENSOR)
        self.device_rgb_camera = camera_from_intrinsics(cp.get_intrinsics(), RGB)
        ext = cp.get_extrinsics_to(dp)  # colour -> depth: T_sensor_rgb
        rot = np.asarray(ext.rotation, dtype=float).reshape(3, 3).T  # librealsense stores it column-major
        self.device_T_sensor_rgb = Transform.from_rt(rot, np.asarray(ext.translation, float), RGB, SENSOR)

    def _host_time(self, frame: Any, stream: str) -> float:
        t_s = float(frame.get_timestamp()) * 1e-3
        domain = frame.get_frame_timestamp_domain()
        rs = self._rs
        if domain in (rs.timestamp_domain.global_time, rs.timestamp_domain.system_time):
            return t_s  # already on the host clock (librealsense's global time)
        return self._mappers[stream].to_host(t_s, self._clock())

    def wait(self, timeout_s: float) -> DepthColour:
        """The next frameset (blocks up to ``timeout_s``; :class:`DeviceError` if none arrives)."""
        if self._pipeline is None:
            raise DeviceError("RealSense camera is not connected")
        try:
            frames = self._pipeline.wait_for_frames(int(timeout_s * 1000))
        except RuntimeError as exc:
            raise DeviceError(f"RealSense camera delivered no frame within {timeout_s} s: {exc}") from None
        depth, colour = frames.get_depth_frame(), frames.get_color_frame()
        if not depth or not colour:
            raise DeviceError("RealSense frameset without a depth or a colour frame")
        z16 = np.asanyarray(depth.get_data())
        rgb = np.array(np.asanyarray(colour.get_data()), dtype=np.uint8, copy=True)
        intensity = None
        if self.infrared:
            ir = frames.get_infrared_frame(1)
            if not ir:
                raise DeviceError("RealSense frameset without the infrared frame asked for")
            intensity = np.array(np.asanyarray(ir.get_data()), dtype=np.uint8, copy=True)
        return DepthColour(
            z16_to_metres(z16, self.depth_scale_m),
            rgb,
            self._host_time(depth, "depth"),
            self._host_time(colour, "rgb"),
            intensity,
        )

    def metadata(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": "realsense",
            "serial": self.serial,
            "depth_size": list(self.depth_size),
            "colour_size": list(self.colour_size),
            "fps": self.fps,
            "depth_scale_m": self.depth_scale_m,
            "infrared": self.infrared,
        }
        if self.device_depth_camera is not None and self.device_rgb_camera is not None:
            out["device_intrinsics"] = {
                "depth": self.device_depth_camera.to_dict(),
                "rgb": self.device_rgb_camera.to_dict(),
            }
        return out

    def close(self) -> None:
        p, self._pipeline = self._pipeline, None
        if p is not None:
            p.stop()


__all__ = ["DepthColour", "RealSenseCamera", "camera_from_intrinsics", "z16_to_metres"]
