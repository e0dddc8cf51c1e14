"""Stand-ins for the device SDKs (pyrealsense2, harvesters, cv2.VideoCapture) that record their calls.

Each fake appends ``(call, args...)`` tuples to a shared ``log`` list, so a test can check the
call sequence an SDK sees (configure, start, wait_for_frames, stop).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, write_calibration
from thermoteach_app.core.frames import BASE, RGB, SENSOR, THERMAL
from thermoteach_app.core.geometry import CameraModel, Transform

DEPTH_WH = (64, 48)
COLOUR_WH = (80, 60)
THERMAL_WH = (32, 24)
DEPTH_SCALE_M = 0.001


def depth_counts(k: int) -> np.ndarray:
    """Frameset k's z16 image: 1000 + k counts everywhere, 0 (no depth) in the top-left pixel."""
    z = np.full(DEPTH_WH[::-1], 1000 + k, np.uint16)
    z[0, 0] = 0
    return z


def colour_image(k: int) -> np.ndarray:
    return np.full((*COLOUR_WH[::-1], 3), k % 256, np.uint8)


def infrared_image(k: int) -> np.ndarray:
    """Frameset k's left infrared image (the depth's pixels): 50 + k, a 200 ramp in the last row."""
    ir = np.full(DEPTH_WH[::-1], (50 + k) % 256, np.uint8)
    ir[-1] = np.linspace(0, 200, DEPTH_WH[0]).astype(np.uint8)
    return ir


def thermal_counts(j: int, base: int = 7400) -> np.ndarray:
    return np.full(THERMAL_WH[::-1], base + j, np.uint16)


def write_rig_calibration(path: Path, *, full: bool = True) -> Path:
    """A calibration file: thermal camera and its pose, robot registration, and (if ``full``) depth and colour."""
    cams = {THERMAL: CameraModel(*THERMAL_WH, 40.0, 40.0, 16.0, 12.0, name=THERMAL)}
    transforms = {
        "T_sensor_thermal": Transform.from_rt(np.eye(3), [0.05, 0.0, 0.0], THERMAL, SENSOR),
        "T_base_sensor": Transform.from_rt(np.eye(3), [0.0, 0.0, 1.0], SENSOR, BASE),
    }
    if full:
        cams[SENSOR] = CameraModel(*DEPTH_WH, 60.0, 60.0, 32.0, 24.0, name=SENSOR)
        cams[RGB] = CameraModel(*COLOUR_WH, 70.0, 70.0, 40.0, 30.0, name=RGB)
        transforms["T_sensor_rgb"] = Transform.from_rt(np.eye(3), [0.015, 0.0, 0.0], RGB, SENSOR)
    return write_calibration(path, CalibrationRecord(cameras=cams, transforms=transforms))


# -- pyrealsense2 ------------------------------------------------------------------------------
class _Frame:
    def __init__(self, data: np.ndarray, t_ms: float, domain: str) -> None:
        self._data, self._t, self._domain = data, t_ms, domain

    def __bool__(self) -> bool:
        return True

    def get_data(self) -> np.ndarray:
        return self._data

    def get_timestamp(self) -> float:
        return self._t

    def get_frame_timestamp_domain(self) -> str:
        return self._domain


class FakeRealSense:
    """A ``pyrealsense2`` module: frameset k has depth time ``depth_ms(k)`` and colour time ``colour_ms(k)``."""

    stream = SimpleNamespace(depth="depth", color="color", infrared="infrared")
    format = SimpleNamespace(z16="z16", rgb8="rgb8", y8="y8")
    option = SimpleNamespace(emitter_enabled="emitter_enabled")
    timestamp_domain = SimpleNamespace(global_time="global", system_time="system", hardware_clock="hardware")

    def __init__(self, depth_ms, colour_ms=None, *, log: list | None = None, domain: str = "global",
                 rotation: np.ndarray | None = None, n_framesets: int | None = None) -> None:  # fmt: skip
        self.depth_ms, self.colour_ms = depth_ms, colour_ms or depth_ms
        self.log = [] if log is None else log
        self.domain = domain
        self.rotation = np.eye(3) if rotation is None else rotation
        self.n_framesets = n_framesets
        self.served = 0

    def pipeline(self) -> FakeRealSense._Pipeline:
        return FakeRealSense._Pipeline(self)

    def config(self) -> FakeRealSense._Config:
        return FakeRealSense._Config(self)

    class _Config:
        def __init__(self, rs: FakeRealSense) -> None:
            self.rs = rs

        def enable_device(self, serial: str) -> None:
            self.rs.log.append(("enable_device", serial))

        def enable_stream(self, stream, *args) -> None:  # noqa: ANN001 - (w, h, fmt, fps), infrared: (index, w, h, fmt, fps)
            self.rs.log.append(("enable_stream", stream, *args))

    class _Pipeline:
        def __init__(self, rs: FakeRealSense) -> None:
            self.rs = rs

        def start(self, config) -> SimpleNamespace:  # noqa: ANN001
            self.rs.log.append(("start",))
            rs = self.rs

            def intr(wh, f):  # noqa: ANN001, ANN202
                return SimpleNamespace(
                    width=wh[0], height=wh[1], fx=f, fy=f, ppx=wh[0] / 2, ppy=wh[1] / 2, coeffs=[0.0] * 5
                )

            profiles = {
                "depth": SimpleNamespace(get_intrinsics=lambda: intr(DEPTH_WH, 61.0)),
                "color": SimpleNamespace(
                    get_intrinsics=lambda: intr(COLOUR_WH, 71.0),
                    get_extrinsics_to=lambda other: SimpleNamespace(
                        rotation=list(rs.rotation.flatten(order="F")), translation=[0.015, 0.001, 0.0]
                    ),
                ),
            }
            sensor = SimpleNamespace(
                get_depth_scale=lambda: DEPTH_SCALE_M,
                supports=lambda option: option == "emitter_enabled",
                set_option=lambda option, value: rs.log.append(("set_option", option, value)),
            )
            return SimpleNamespace(
                get_device=lambda: SimpleNamespace(first_depth_sensor=lambda: sensor),
                get_stream=lambda s: SimpleNamespace(as_video_stream_profile=lambda: profiles[s]),
            )

        def wait_for_frames(self, timeout_ms: int) -> SimpleNamespace:
            rs = self.rs
            rs.log.append(("wait_for_frames", timeout_ms))
            if rs.n_framesets is not None and rs.served >= rs.n_framesets:
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            k = rs.served
            rs.served += 1
            d = _Frame(depth_counts(k), rs.depth_ms(k), rs.domain)
            c = _Frame(colour_image(k), rs.colour_ms(k), rs.domain)
            ir = _Frame(infrared_image(k), rs.depth_ms(k), rs.domain)
            return SimpleNamespace(
                get_depth_frame=lambda: d, get_color_frame=lambda: c, get_infrared_frame=lambda index: ir
            )

        def stop(self) -> None:
            self.rs.log.append(("stop",))


# -- harvesters -----------------------------------------------------------------------------------
class FakeClock:
    """A host clock that the fake cameras move to each frame's arrival time."""

    def __init__(self, now: float = 0.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


class FakeHarvester:
    """``harvesters.core.Harvester``: thermal frame j has device time ``device_s(j)``, arrives at ``arrival_s(j)``.

    ``frames``: the frame indices delivered in order (leave some out to make a gap).
    """

    def __init__(self, frames, device_s, arrival_s, clock: FakeClock, *, log: list | None = None,
                 n_devices: int = 1, bad_node: str | None = None) -> None:  # fmt: skip
        self.frames = list(frames)
        self.device_s, self.arrival_s, self.clock = device_s, arrival_s, clock
        self.log = [] if log is None else log
        self.device_info_list = [SimpleNamespace(serial_number="A35-1")] * n_devices
        self.bad_node = bad_node

    def __call__(self) -> FakeHarvester:  # used as the harvester factory
        self.log.append(("Harvester",))
        return self

    def add_file(self, path: str) -> None:
        self.log.append(("add_file", path))

    def update(self) -> None:
        self.log.append(("update",))

    def create(self, key) -> FakeHarvester._Acquirer:  # noqa: ANN001
        self.log.append(("create", key))
        return FakeHarvester._Acquirer(self)

    def reset(self) -> None:
        self.log.append(("reset",))

    class _Nodes:
        def __init__(self, h: FakeHarvester) -> None:
            object.__setattr__(self, "_h", h)

        def __getattr__(self, name: str) -> SimpleNamespace:
            h = object.__getattribute__(self, "_h")
            if name == h.bad_node:
                raise AttributeError(f"node {name} not found")
            log = h.log

            class _Node:
                @property
                def value(self):  # noqa: ANN202
                    return None

                @value.setter
                def value(self, v) -> None:  # noqa: ANN001
                    log.append(("set", name, v))

            return _Node()

    class _Acquirer:
        def __init__(self, h: FakeHarvester) -> None:
            self.h = h
            self.remote_device = SimpleNamespace(node_map=FakeHarvester._Nodes(h))

        def start(self) -> None:
            self.h.log.append(("start",))

        def try_fetch(self, timeout: float):  # noqa: ANN201
            h = self.h
            if not h.frames:
                return None
            j = h.frames.pop(0)
            h.clock.now = h.arrival_s(j)
            c = thermal_counts(j)
            comp = SimpleNamespace(width=c.shape[1], height=c.shape[0], data=c.reshape(-1))
            return SimpleNamespace(
                payload=SimpleNamespace(components=[comp]),
                timestamp_ns=round(h.device_s(j) * 1e9),
                queue=lambda: h.log.append(("queue", j)),
            )

        def stop(self) -> None:
            self.h.log.append(("stop",))

        def destroy(self) -> None:
            self.h.log.append(("destroy",))


# -- cv2.VideoCapture ----------------------------------------------------------------------------
class FakeCapture:
    """``cv2.VideoCapture`` of a UVC radiometric camera delivering ``images`` in order."""

    def __init__(self, images, *, log: list | None = None, opened: bool = True) -> None:  # noqa: ANN001
        self.images = list(images)
        self.log = [] if log is None else log
        self.opened = opened

    def __call__(self, device, api) -> FakeCapture:  # noqa: ANN001 - the capture factory
        self.log.append(("open", device, api))
        return self

    def isOpened(self) -> bool:  # noqa: N802 - OpenCV's name
        return self.opened

    def set(self, prop, value) -> bool:  # noqa: ANN001
        self.log.append(("set", prop, value))
        return True

    def read(self):  # noqa: ANN201
        self.log.append(("read",))
        if not self.images:
            return False, None
        return True, self.images.pop(0)

    def release(self) -> None:
        self.log.append(("release",))
