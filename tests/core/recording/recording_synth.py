"""Synthetic frames, ground truth and a fake sensor for the recording tests (and the kill-test child).

Every value is a closed-form function of the frame index, so a test (or another process) can
regenerate exactly what was written.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from thermoteach_app.core.frames import Frame, FrameTruth, Label, Rig, StrokeTruth
from thermoteach_app.core.sensors.simulated.rig import default_rig

DT_S = 1.0 / 30.0
#: Frames in the `rec_path` fixture's recording (conftest.py).
N_FRAMES = 6


def small_rig() -> Rig:
    return default_rig(depth_scale=0.1, rgb_scale=0.1)


def synthetic_frame(rig: Rig, i: int) -> Frame:
    """Frame ``i``: a tilted depth plane with a moving hole, a thermal gradient, random colour."""
    dc, rc, tc = rig.depth_camera, rig.rgb_camera, rig.thermal_camera
    v, u = np.mgrid[0 : dc.height, 0 : dc.width].astype(np.float64)
    depth = 0.95 + 1.7e-4 * u + 2.3e-4 * v + 1e-3 * np.sin(0.37 * i)
    hole = (u - (10 + 3 * i) % dc.width) ** 2 + (v - dc.height / 2) ** 2 < 25.0
    depth[hole] = np.nan
    tv, tu = np.mgrid[0 : tc.height, 0 : tc.width].astype(np.float64)
    thermal = (
        22.0
        + 0.0123 * tu
        - 0.00871 * tv
        + 0.05 * i
        + 3.0 * np.exp(-((tu - 160) ** 2 + (tv - 128) ** 2) / 200)
    )
    thermal[0, i % tc.width] = np.nan
    rgb = np.random.default_rng(1000 + i).integers(0, 256, (rc.height, rc.width, 3), dtype=np.uint8)
    t = i * DT_S
    return Frame(
        index=i,
        depth_m=depth.astype(np.float32),
        rgb=rgb,
        thermal_c=thermal.astype(np.float32),
        timestamps={"depth": t + 0.0011, "rgb": t + 0.0023, "thermal": t},
    )


def synthetic_truth(rig: Rig, i: int) -> FrameTruth:
    """Truth ``i``: a contact point moving along x (None every fourth frame: lifted), hand labels."""
    dc = rig.depth_camera
    labels = np.full((dc.height, dc.width), Label.BACKGROUND, dtype=np.int8)
    labels[dc.height // 2 :, :] = Label.OBJECT
    labels[: dc.height // 3, i % dc.width :] = Label.HAND
    labels[0, :3] = Label.UNKNOWN
    lifted = i % 4 == 3
    cp = None if lifted else np.array([0.01 * i - 0.05, 0.02 + 1e-5 * i, 1.0 + 1.0 / 3.0])
    return FrameTruth(contact_point_sensor=cp, labels=labels, pressure=0.0 if lifted else 0.5 + 0.01 * i)


def synthetic_stroke() -> StrokeTruth:
    s = np.linspace(0.0, 1.0, 57)
    poly = np.stack([0.15 * s - 0.075, 0.01 * np.sin(3 * s), 1.0 + 0.0 * s], axis=1)
    return StrokeTruth(polyline_sensor=poly, times_s=3.0 * s, extra={"shape": "line", "speed_m_s": 0.05})


class FakeSensor:
    """A :class:`Sensor` over the synthetic frames; ``n_frames=None`` never ends."""

    def __init__(self, n_frames: int | None, *, with_truth: bool = True) -> None:
        self._rig = small_rig()
        self._n = n_frames
        self._i = 0
        self._with_truth = with_truth
        self._truth: FrameTruth | None = None

    @property
    def rig(self) -> Rig:
        return self._rig

    @property
    def frame_rate_hz(self) -> float:
        return 1.0 / DT_S

    def read(self) -> Frame | None:
        if self._n is not None and self._i >= self._n:
            self._truth = None
            return None
        f = synthetic_frame(self._rig, self._i)
        self._truth = synthetic_truth(self._rig, self._i) if self._with_truth else None
        self._i += 1
        return f

    def truth(self) -> FrameTruth | None:
        return self._truth

    def stroke_truth(self) -> StrokeTruth | None:
        return synthetic_stroke() if self._with_truth else None

    def metadata(self) -> dict[str, Any]:
        return {"kind": "fake", "model": "synthetic analytic frames", "seed": 1000, "nested": {"a": [1, 2]}}

    def close(self) -> None:
        pass
