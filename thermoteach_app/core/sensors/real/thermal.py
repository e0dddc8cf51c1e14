"""Radiometric thermal cameras: a GenICam/GigE Vision camera (FLIR A35) and a UVC Y16 camera.

Both deliver linear temperature counts: ``T [K] = counts * resolution_k``, hence
``T [C] = counts * resolution_k - 273.15`` (:func:`counts_to_celsius`). A FLIR Ax5 in
TemperatureLinear mode counts 0.04 K (high resolution) or 0.4 K; other GenICam cameras 0.01 K or
0.1 K; UVC radiometric cores (Lepton on a PureThermal board, TLinear on) deliver Y16 centikelvin
(0.01 K). The SDKs (``harvesters``, OpenCV) are imported in ``connect()`` only.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.sensors.real.errors import DeviceError, import_sdk
from thermoteach_app.core.sensors.real.sync import ClockMapper

KELVIN_OFFSET = 273.15


def counts_to_celsius(counts: NDArray[Any], resolution_k: float) -> NDArray[np.float32]:
    """Linear radiometric counts to degrees Celsius.

    Parameters
    ----------
    counts:
        (H, W) unsigned integer counts of a TemperatureLinear / TLinear image.
    resolution_k:
        Kelvin per count (0.04, 0.01, ...).

    Returns
    -------
    (H, W) float32 degrees Celsius.

    >>> round(float(counts_to_celsius(np.array([[7500]], np.uint16), 0.04)[0, 0]), 4)
    26.85
    """
    if not resolution_k > 0:
        raise ValueError(f"resolution_k must be positive, got {resolution_k}")
    c = np.asarray(counts, dtype=np.float64) * float(resolution_k) - KELVIN_OFFSET
    return np.round(c, 6).astype(np.float32)


@dataclass(frozen=True)
class ThermalImage:
    """One thermal capture: (H, W) float32 degrees Celsius and its host-clock time (s)."""

    temperature_c: NDArray[np.float32]
    time_s: float


@runtime_checkable
class ThermalCamera(Protocol):
    """A radiometric camera delivering temperature images stamped on the host clock."""

    def connect(self) -> None:
        """Open the device and start streaming (imports its SDK)."""

    def grab(self, timeout_s: float) -> ThermalImage | None:
        """The next image, or None if none arrived within ``timeout_s``."""

    def metadata(self) -> dict[str, Any]:
        """JSON-serializable description (model, serial, resolution per count)."""

    def close(self) -> None:
        """Stop streaming and release the device; safe to call twice."""


class GigEThermalCamera:
    """A GenICam camera (GigE Vision, FLIR A35) through ``harvesters`` and a GenTL producer.

    Parameters
    ----------
    cti_path:
        The GenTL producer (``.cti``) of the camera's transport layer (FLIR Spinnaker's, Baumer's,
        MATRIX VISION's mvGenTL...).
    serial:
        Serial number of the camera to open; None opens the first one found.
    resolution_k:
        Kelvin per count of the mode set through ``node_settings`` (0.04 for the A35's
        TemperatureLinear high resolution).
    node_settings:
        GenICam features written in order at connect. The default puts a FLIR Ax5 into 14-bit
        TemperatureLinear with 0.04 K per count.
    harvester_factory:
        Builds the ``Harvester``; default ``harvesters.core.Harvester`` (imported on connect).
    clock:
        Host clock (s); the camera's tick timestamps are mapped onto it.
    """

    DEFAULT_NODES: tuple[tuple[str, str], ...] = (
        ("PixelFormat", "Mono14"),
        ("TemperatureLinearMode", "On"),
        ("TemperatureLinearResolution", "High"),
    )

    def __init__(
        self,
        cti_path: str,
        *,
        serial: str | None = None,
        resolution_k: float = 0.04,
        node_settings: Mapping[str, Any] | None = None,
        harvester_factory: Callable[[], Any] | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.cti_path = str(cti_path)
        self.serial = serial
        self.resolution_k = float(resolution_k)
        self.node_settings = dict(self.DEFAULT_NODES if node_settings is None else node_settings)
        self._factory = harvester_factory
        self._clock = clock
        self._mapper = ClockMapper()
        self._harvester: Any = None
        self._ia: Any = None

    def connect(self) -> None:
        factory = self._factory
        if factory is None:
            factory = import_sdk(
                "harvesters.core", "harvesters", "gige", "the GigE Vision thermal camera"
            ).Harvester
        h = factory()
        try:
            h.add_file(self.cti_path)
            h.update()
            if not h.device_info_list:
                raise DeviceError(f"no GenICam camera found through the GenTL producer {self.cti_path}")
            ia = h.create({"serial_number": self.serial} if self.serial else 0)
            nodes = ia.remote_device.node_map
            for name, value in self.node_settings.items():
                try:
                    getattr(nodes, name).value = value
                except Exception as exc:  # genicam raises its own exception types
                    ia.destroy()
                    raise DeviceError(f"thermal camera: cannot set {name} = {value!r}: {exc}") from None
            ia.start()
        except DeviceError:
            h.reset()
            raise
        except Exception as exc:
            h.reset()
            raise DeviceError(f"cannot open the GigE thermal camera ({self.cti_path}): {exc}") from None
        self._harvester, self._ia = h, ia

    def grab(self, timeout_s: float) -> ThermalImage | None:
        if self._ia is None:
            raise DeviceError("thermal camera is not connected")
        buffer = self._ia.try_fetch(timeout=timeout_s)
        if buffer is None:
            return None
        try:
            arrival = self._clock()
            comp = buffer.payload.components[0]
            counts = np.asarray(comp.data).reshape(comp.height, comp.width).copy()
            device_s = float(buffer.timestamp_ns) * 1e-9
        finally:
            buffer.queue()
        return ThermalImage(
            counts_to_celsius(counts, self.resolution_k), self._mapper.to_host(device_s, arrival)
        )

    def metadata(self) -> dict[str, Any]:
        return {
            "kind": "gige",
            "cti_path": self.cti_path,
            "serial": self.serial,
            "resolution_k": self.resolution_k,
            "node_settings": {k: str(v) for k, v in self.node_settings.items()},
        }

    def close(self) -> None:
        ia, h = self._ia, self._harvester
        self._ia = self._harvester = None
        if ia is not None:
            ia.stop()
            ia.destroy()
        if h is not None:
            h.reset()


class UvcThermalCamera:
    """A UVC radiometric camera delivering Y16 linear counts, through OpenCV's VideoCapture.

    Parameters
    ----------
    device:
        Video device index (0) or path (``/dev/video2``).
    width, height:
        Requested frame size (160 x 120 for a Lepton 3.5).
    resolution_k:
        Kelvin per count: 0.01 (centikelvin, the Lepton's TLinear high-resolution mode).
    capture_factory:
        Builds the capture from (device, api preference); default ``cv2.VideoCapture``.
    clock:
        Host clock (s); a UVC frame is stamped at its arrival (the buffer is kept at one frame
        so that it is the newest).
    """

    def __init__(
        self,
        device: int | str = 0,
        *,
        width: int = 160,
        height: int = 120,
        resolution_k: float = 0.01,
        capture_factory: Callable[[int | str, int], Any] | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.device, self.width, self.height = device, int(width), int(height)
        self.resolution_k = float(resolution_k)
        self._factory = capture_factory
        self._clock = clock
        self._cap: Any = None

    def connect(self) -> None:
        import cv2

        factory = self._factory or cv2.VideoCapture
        cap = factory(self.device, cv2.CAP_V4L2)
        if not cap.isOpened():
            cap.release()
            raise DeviceError(f"cannot open the UVC thermal camera {self.device!r}")
        cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"Y16 "))
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
        # Raw 16-bit counts, not a colour-converted 8-bit picture.
        cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        self._cap = cap

    def _counts(self, raw: NDArray[Any]) -> NDArray[np.uint16]:
        a = np.asarray(raw)
        if a.dtype == np.uint16 and a.shape == (self.height, self.width):
            return a
        if a.dtype == np.uint8 and a.size == 2 * self.width * self.height:
            # Some V4L2 builds hand Y16 over as raw little-endian bytes.
            return np.ascontiguousarray(a).reshape(-1).view("<u2").reshape(self.height, self.width)
        raise DeviceError(
            f"UVC thermal camera {self.device!r}: expected {self.width}x{self.height} Y16 frames, got "
            f"{a.shape} {a.dtype} (does the camera offer Y16 with radiometry/TLinear on?)"
        )

    def grab(self, timeout_s: float) -> ThermalImage | None:
        """The next frame (VideoCapture blocks for it on its own; ``timeout_s`` is not used)."""
        if self._cap is None:
            raise DeviceError("thermal camera is not connected")
        ok, raw = self._cap.read()
        if not ok or raw is None:
            return None
        arrival = self._clock()
        return ThermalImage(counts_to_celsius(self._counts(raw), self.resolution_k), arrival)

    def metadata(self) -> dict[str, Any]:
        return {
            "kind": "uvc",
            "device": self.device,
            "width": self.width,
            "height": self.height,
            "resolution_k": self.resolution_k,
        }

    def close(self) -> None:
        cap, self._cap = self._cap, None
        if cap is not None:
            cap.release()


__all__ = [
    "KELVIN_OFFSET",
    "GigEThermalCamera",
    "ThermalCamera",
    "ThermalImage",
    "UvcThermalCamera",
    "counts_to_celsius",
]
