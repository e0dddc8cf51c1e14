"""The RGB-D-T data model: rig, synchronized frame, fused cloud, simulator ground truth.

Units and frames
----------------
* Lengths in metres, times in seconds (monotonic recording clock, 0 at the first frame).
* Temperatures in **degrees Celsius** everywhere inside the program (``*_c`` names).
* The 3D sensor's optical frame is called ``"sensor"``; depth images are z-depth in metres in
  that frame. The cameras' optical frames are ``"rgb"`` and ``"thermal"``; the robot's base
  frame is ``"base"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.geometry import CameraModel, Transform

SENSOR = "sensor"
RGB = "rgb"
THERMAL = "thermal"
BASE = "base"


class Label(IntEnum):
    """Per-point / per-pixel semantic labels (hand/object segmentation)."""

    UNKNOWN = -1
    BACKGROUND = 0
    OBJECT = 1
    HAND = 2


@dataclass(frozen=True)
class Rig:
    """Intrinsics of the three sensors and the transforms between them.

    Attributes
    ----------
    depth_camera:
        Model of the 3D sensor's (virtual) camera; its optical frame is ``"sensor"``.
    rgb_camera, thermal_camera:
        Intrinsics of the colour and thermal cameras.
    T_sensor_rgb, T_sensor_thermal:
        Poses of the RGB and thermal cameras in the 3D sensor's frame (map camera coordinates
        into sensor coordinates).
    T_base_sensor:
        Pose of the 3D sensor in the robot base frame.
    """

    depth_camera: CameraModel
    rgb_camera: CameraModel
    thermal_camera: CameraModel
    T_sensor_rgb: Transform
    T_sensor_thermal: Transform
    T_base_sensor: Transform

    def __post_init__(self) -> None:
        expected = {
            "T_sensor_rgb": (RGB, SENSOR),
            "T_sensor_thermal": (THERMAL, SENSOR),
            "T_base_sensor": (SENSOR, BASE),
        }
        for attr, (src, dst) in expected.items():
            t: Transform = getattr(self, attr)
            if (t.src, t.dst) != (src, dst):
                raise ValueError(f"rig.{attr} must map {src} -> {dst}, got {t.src} -> {t.dst}")

    @property
    def T_rgb_sensor(self) -> Transform:  # noqa: N802
        return self.T_sensor_rgb.inverse()

    @property
    def T_thermal_sensor(self) -> Transform:  # noqa: N802
        return self.T_sensor_thermal.inverse()

    def to_dict(self) -> dict[str, Any]:
        return {
            "depth_camera": self.depth_camera.to_dict(),
            "rgb_camera": self.rgb_camera.to_dict(),
            "thermal_camera": self.thermal_camera.to_dict(),
            "T_sensor_rgb": self.T_sensor_rgb.to_dict(),
            "T_sensor_thermal": self.T_sensor_thermal.to_dict(),
            "T_base_sensor": self.T_base_sensor.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Rig:
        return cls(
            depth_camera=CameraModel.from_dict(d["depth_camera"]),
            rgb_camera=CameraModel.from_dict(d["rgb_camera"]),
            thermal_camera=CameraModel.from_dict(d["thermal_camera"]),
            T_sensor_rgb=Transform.from_dict(d["T_sensor_rgb"]),
            T_sensor_thermal=Transform.from_dict(d["T_sensor_thermal"]),
            T_base_sensor=Transform.from_dict(d["T_base_sensor"]),
        )


@dataclass
class Frame:
    """One synchronized RGB-D-T capture.

    Attributes
    ----------
    index:
        Frame number in its recording, from 0.
    depth_m:
        (H, W) float32 z-depth in metres in the ``"sensor"`` frame; NaN where the 3D sensor
        reconstructed no point.
    rgb:
        (H, W, 3) uint8 colour image, RGB channel order.
    thermal_c:
        (H, W) float32 apparent temperature in degrees Celsius.
    timestamps:
        Capture time of each stream in seconds: keys ``"depth"``, ``"rgb"``, ``"thermal"``.
    """

    index: int
    depth_m: NDArray[np.float32]
    rgb: NDArray[np.uint8]
    thermal_c: NDArray[np.float32]
    timestamps: dict[str, float]

    def __post_init__(self) -> None:
        if self.depth_m.ndim != 2:
            raise ValueError(f"frame {self.index}: depth must be (H, W), got {self.depth_m.shape}")
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise ValueError(
                f"frame {self.index}: rgb must be (H, W, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}"
            )
        if self.thermal_c.ndim != 2:
            raise ValueError(f"frame {self.index}: thermal must be (H, W), got {self.thermal_c.shape}")
        missing = {"depth", "rgb", "thermal"} - set(self.timestamps)
        if missing:
            raise ValueError(f"frame {self.index}: timestamps missing for {sorted(missing)}")

    @property
    def time_s(self) -> float:
        """The frame's reference time: the thermal capture time (the stream that drives the estimator)."""
        return float(self.timestamps["thermal"])


@dataclass
class FrameTruth:
    """Simulator ground truth for one frame.

    Attributes
    ----------
    contact_point_sensor:
        (3,) true finger/object contact point in the sensor frame (m), or None while lifted.
    labels:
        (H, W) int8 :class:`Label` per depth pixel, or None.
    pressure:
        Normalized finger pressure (0 while lifted).
    """

    contact_point_sensor: NDArray[np.float64] | None
    labels: NDArray[np.int8] | None = None
    pressure: float = 0.0


@dataclass
class StrokeTruth:
    """Ground truth of a whole stroke: the dense true polyline (M, 3) in the sensor frame (m) and its times (M,) s."""

    polyline_sensor: NDArray[np.float64]
    times_s: NDArray[np.float64]
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class FusedCloud:
    """The XYZ-RGB-T cloud of one frame (paper module 1).

    Attributes
    ----------
    xyz:
        (N, 3) float64 points in metres, ``"sensor"`` frame.
    rgb:
        (N, 3) uint8 colour, zeros where ``rgb_valid`` is False.
    temperature_c:
        (N,) float32 degrees Celsius, NaN where ``thermal_valid`` is False.
    rgb_valid, thermal_valid:
        (N,) bool: the point projects inside that camera's image and is visible to it.
    pixel_index:
        (N,) int64 flat index of the depth pixel each point came from.
    labels:
        Optional (N,) int8 :class:`Label`.
    time_s:
        Time of the frame (thermal timestamp), seconds.
    """

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8]
    temperature_c: NDArray[np.float32]
    rgb_valid: NDArray[np.bool_]
    thermal_valid: NDArray[np.bool_]
    pixel_index: NDArray[np.int64]
    labels: NDArray[np.int8] | None = None
    time_s: float = 0.0

    def __post_init__(self) -> None:
        n = self.xyz.shape[0]
        if self.xyz.shape != (n, 3):
            raise ValueError(f"xyz must be (N, 3), got {self.xyz.shape}")
        for name in ("rgb", "temperature_c", "rgb_valid", "thermal_valid", "pixel_index"):
            if getattr(self, name).shape[0] != n:
                raise ValueError(f"{name} has {getattr(self, name).shape[0]} rows, xyz has {n}")
        if self.labels is not None and self.labels.shape != (n,):
            raise ValueError(f"labels must be ({n},), got {self.labels.shape}")

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def subset(self, mask_or_index: NDArray[Any]) -> FusedCloud:
        """A new cloud with the selected points (boolean mask or integer index)."""
        s = mask_or_index
        return FusedCloud(
            xyz=self.xyz[s],
            rgb=self.rgb[s],
            temperature_c=self.temperature_c[s],
            rgb_valid=self.rgb_valid[s],
            thermal_valid=self.thermal_valid[s],
            pixel_index=self.pixel_index[s],
            labels=None if self.labels is None else self.labels[s],
            time_s=self.time_s,
        )
