"""A small deterministic RGB-D-T source implementing the Sensor protocol, for tests.

Every image is an analytic function of the frame index and the pixel, so a test can compute
the expected value of any pixel independently (``FakeSensor.expected_*``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from thermoteach_app.core.frames import Frame, FrameTruth, Rig
from thermoteach_app.core.sensors.base import SensorError
from thermoteach_app.core.sensors.simulated.rig import default_rig

AMBIENT_C = 22.0
SPOT_C = 8.0
SPOT_SIGMA_PX = 12.0


def tiny_rig() -> Rig:
    """The simulated cell's rig at a tenth of the depth/RGB resolution (128 x 102; thermal 320 x 256)."""
    return default_rig(depth_scale=0.1, rgb_scale=0.1)


class FakeSensor:
    """Analytic frames: a tilted depth plane with a hole, a moving colour ramp, a moving hot spot.

    Parameters
    ----------
    n_frames:
        Frames before ``read()`` returns None; None = endless.
    loop:
        With ``n_frames``: start again at frame 0 instead of ending.
    fail_at:
        Raise :class:`SensorError` when frame ``fail_at`` would be read.
    frame_rate_hz:
        Nominal rate; timestamps are ``index / frame_rate_hz``.
    """

    def __init__(
        self,
        n_frames: int | None = None,
        *,
        loop: bool = False,
        fail_at: int | None = None,
        frame_rate_hz: float = 30.0,
        rig: Rig | None = None,
    ) -> None:
        self._rig = rig or tiny_rig()
        self.n_frames, self.loop, self.fail_at = n_frames, loop, fail_at
        self._rate = frame_rate_hz
        self._next = 0
        self._last: int | None = None
        self.reads = 0
        self.closed = False

    # -- Sensor protocol ------------------------------------------------------------------
    @property
    def rig(self) -> Rig:
        return self._rig

    @property
    def frame_rate_hz(self) -> float:
        return self._rate

    def read(self) -> Frame | None:
        if self.closed:
            raise SensorError("fake sensor: read after close")
        if self.fail_at is not None and self._next == self.fail_at:
            raise SensorError(f"fake sensor: frame {self._next} is corrupt")
        if self.n_frames is not None and self._next >= self.n_frames:
            if not self.loop:
                return None
            self._next = 0
        i = self._next
        self._next += 1
        self._last = i
        self.reads += 1
        t = i / self._rate
        return Frame(
            index=i,
            depth_m=self.expected_depth(i),
            rgb=self.expected_rgb(i),
            thermal_c=self.expected_thermal(i),
            timestamps={"depth": t, "rgb": t, "thermal": t},
        )

    def truth(self) -> FrameTruth | None:
        if self._last is None:
            return None
        return FrameTruth(contact_point_sensor=np.array([0.0, 0.0, 1.0]), pressure=0.5)

    def metadata(self) -> dict[str, Any]:
        return {"sensor": "fake", "n_frames": self.n_frames, "frame_rate_hz": self._rate}

    def close(self) -> None:
        self.closed = True

    # -- analytic images ------------------------------------------------------------------
    def _grid(self, camera) -> tuple[np.ndarray, np.ndarray]:
        v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float64)
        return u, v

    def expected_depth(self, i: int) -> np.ndarray:
        """(H, W) float32 m: plane 0.9 + 0.002 u + 0.001 v + 0.001 i; NaN in a disc of radius 10 px."""
        cam = self._rig.depth_camera
        u, v = self._grid(cam)
        z = 0.9 + 0.002 * u + 0.001 * v + 0.001 * i
        z[(u - cam.width / 2) ** 2 + (v - cam.height / 2) ** 2 < 10.0**2] = np.nan
        return z.astype(np.float32)

    def expected_rgb(self, i: int) -> np.ndarray:
        """(H, W, 3) uint8: R ramps with u, G with v, B with the frame index."""
        cam = self._rig.rgb_camera
        u, v = self._grid(cam)
        r = (u * 2 + i) % 256
        g = (v * 2) % 256
        b = np.full_like(u, (40 * i) % 256)
        return np.stack([r, g, b], axis=-1).astype(np.uint8)

    def spot_center(self, i: int) -> tuple[float, float]:
        """Thermal pixel (u, v) of the hot spot's centre in frame i (moves 4 px per frame, wraps)."""
        cam = self._rig.thermal_camera
        return float((40 + 4 * i) % (cam.width - 80) + 40), cam.height / 2.0

    def expected_thermal(self, i: int) -> np.ndarray:
        """(H, W) float32 degrees C: 22 C ambient plus an 8 K Gaussian spot (sigma 12 px)."""
        cam = self._rig.thermal_camera
        u, v = self._grid(cam)
        u0, v0 = self.spot_center(i)
        t = AMBIENT_C + SPOT_C * np.exp(-((u - u0) ** 2 + (v - v0) ** 2) / (2 * SPOT_SIGMA_PX**2))
        return t.astype(np.float32)
