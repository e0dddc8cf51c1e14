"""The fused XYZ-RGB-T cloud of the live preview: thinned for display, labelled, optionally with the Laplacian.

:class:`LiveCloud` is Qt-free and works like :class:`~thermoteach_app.core.live_estimate.LiveEstimate`:
the thread that reads the sensor offers each frame with :meth:`LiveCloud.submit` (only the
newest is kept, so a slow fusion skips frames and never delays the stream); a worker calls
:meth:`LiveCloud.process_pending`, which fuses the frame (module 1), segments it (hand,
object, background) and makes a :class:`CloudSnapshot` for the 3D view. While a take records,
the live estimate already fuses and segments each frame it estimates: it hands its cloud over
with :meth:`LiveCloud.submit_fused` instead, so no frame is fused twice.

The snapshot carries at most ``max_points`` points (every k-th point of the fused cloud, which
follows the depth image's rows: an even thinning), the hand's always kept whole, since it is
what the technician watches. With ``laplacian`` set it also carries the surface Laplacian of
the temperature on the object's points (:func:`~thermoteach_app.core.estimator.laplacian.surface_laplacian`,
GFDM, K/m^2), the quantity the divergence estimator reads the trace from.

Events (psygnal)
----------------
``cloud_changed(snapshot)``
    Emitted by :meth:`LiveCloud.publish` (in the thread that owns the views) with a
    :class:`CloudSnapshot`.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from thermoteach_app.core.frames import Frame, FrameTruth, FusedCloud, Label, Rig

#: Points a snapshot carries at most: 80k draw at well over 20 frames per second in VTK.
DEFAULT_MAX_POINTS = 80_000


@dataclass(frozen=True)
class CloudSnapshot:
    """One frame's cloud as the 3D view shows it.

    Attributes
    ----------
    frame_index, time_s:
        The frame it was fused from.
    xyz_sensor_m:
        (N, 3) float32 points, metres, 3D sensor frame.
    rgb:
        (N, 3) uint8 colour (zeros where the RGB camera did not see the point).
    temperature_c:
        (N,) float32 degrees C, NaN where the thermal camera did not see the point.
    labels:
        (N,) int8 :class:`~thermoteach_app.core.frames.Label` (hand, object, background).
    laplacian_k_per_m2:
        (N,) float32 surface Laplacian of the temperature on the object's points, K/m^2 (NaN on
        the hand, the background and unresolved points), or None when not asked for.
    n_fused:
        Points of the fused cloud before thinning.
    stage_s:
        Seconds per stage: ``fusion``, ``segmentation``, ``laplacian`` (what ran).
    """

    frame_index: int
    time_s: float
    xyz_sensor_m: NDArray[np.float32]
    rgb: NDArray[np.uint8]
    temperature_c: NDArray[np.float32]
    labels: NDArray[np.int8]
    laplacian_k_per_m2: NDArray[np.float32] | None
    n_fused: int
    stage_s: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.xyz_sensor_m.shape[0])


def thin_indices(labels: NDArray[np.integer], max_points: int) -> NDArray[np.intp]:
    """Indices of a cloud's points to keep: every hand point and every k-th of the others.

    ``k`` is the smallest stride that brings the total to at most ``max_points`` (the hand's
    points count; a hand larger than ``max_points`` is strided too). Ascending.
    """
    if max_points < 1:
        raise ValueError(f"max_points must be at least 1, got {max_points}")
    lab = np.asarray(labels)
    n = lab.shape[0]
    if n <= max_points:
        return np.arange(n)
    hand = np.flatnonzero(lab == int(Label.HAND))
    if hand.size >= max_points:
        return hand[:: math.ceil(hand.size / max_points)]
    rest = np.flatnonzero(lab != int(Label.HAND))
    stride = math.ceil(rest.size / (max_points - hand.size))
    return np.sort(np.concatenate([hand, rest[::stride]]))


def cloud_snapshot(
    frame_index: int,
    cloud: FusedCloud,
    labels: NDArray[np.integer],
    *,
    max_points: int = DEFAULT_MAX_POINTS,
    laplacian: bool = False,
    laplacian_radius_m: float = 0.005,
    stage_s: dict[str, float] | None = None,
) -> CloudSnapshot:
    """The :class:`CloudSnapshot` of a fused, labelled cloud (see the module docstring).

    The Laplacian is computed on the thinned object points with a radius of at least
    ``laplacian_radius_m`` and three times their median spacing (thinning by k widens the
    spacing by about sqrt(k); the GFDM stencil needs a dozen neighbours).
    """
    lab = np.asarray(labels)
    if lab.shape != (len(cloud),):
        raise ValueError(f"labels must be ({len(cloud)},) like the cloud, got {lab.shape}")
    keep = thin_indices(lab, max_points)
    xyz = cloud.xyz[keep].astype(np.float32)
    temp = np.where(cloud.thermal_valid[keep], cloud.temperature_c[keep], np.nan).astype(np.float32)
    lab_k = lab[keep].astype(np.int8)
    stages = dict(stage_s or {})
    lap = None
    if laplacian:
        from thermoteach_app.core.estimator.candidates import median_spacing
        from thermoteach_app.core.estimator.laplacian import surface_laplacian

        t0 = time.perf_counter()
        lap = np.full(len(keep), np.nan, dtype=np.float32)
        on = np.flatnonzero((lab_k == int(Label.OBJECT)) & np.isfinite(temp))
        if on.size >= 20:
            pts = xyz[on].astype(np.float64)
            radius = max(laplacian_radius_m, 3.0 * median_spacing(pts))
            lap[on] = surface_laplacian(pts, temp[on].astype(np.float64), radius=radius)
        stages["laplacian"] = time.perf_counter() - t0
    return CloudSnapshot(
        frame_index=int(frame_index),
        time_s=float(cloud.time_s),
        xyz_sensor_m=xyz,
        rgb=cloud.rgb[keep].copy(),
        temperature_c=temp,
        labels=lab_k,
        laplacian_k_per_m2=lap,
        n_fused=len(cloud),
        stage_s=stages,
    )


class LiveCloud:
    """The live preview's clouds, one frame at a time, skipping to keep up (see the module docstring).

    Parameters
    ----------
    rig:
        The rig of the frames (fusion).
    segmentation:
        ``"classical"``, ``"truth"`` to use the simulator's labels when a frame has them, or
        ``"network"`` (the shipped RandLA-Net around the last frame's hand).
    max_points:
        Points a snapshot carries at most.

    Attributes
    ----------
    laplacian:
        Compute the object's surface Laplacian in each snapshot (the view shows it); set from
        any thread, read at the next frame.
    """

    cloud_changed = Signal(object)

    def __init__(
        self, rig: Rig, segmentation: str = "classical", max_points: int = DEFAULT_MAX_POINTS
    ) -> None:
        if max_points < 1:
            raise ValueError(f"max_points must be at least 1, got {max_points}")
        from thermoteach_app.core.live_estimate import live_segmenter

        self.rig = rig
        self.segmentation = segmentation
        self.max_points = int(max_points)
        self.laplacian = False
        self._segmenter = live_segmenter(segmentation)
        self._lock = threading.Lock()
        self._pending: tuple[Any, ...] | None = None
        self._done = 0
        self._skipped = 0
        self.wakeup = threading.Event()

    @property
    def frames_done(self) -> int:
        return self._done

    @property
    def frames_skipped(self) -> int:
        """Frames replaced by a newer one before their turn."""
        return self._skipped

    def submit(self, frame: Frame, truth: FrameTruth | None = None) -> None:
        """Offer a raw frame (any thread); it replaces one still waiting, which counts as skipped."""
        self._offer(("raw", frame, truth))

    def submit_fused(
        self, frame_index: int, cloud: FusedCloud, labels: NDArray[np.integer], stage_s: dict[str, float]
    ) -> None:
        """Offer a frame another stage already fused and segmented (the live estimate's)."""
        self._offer(("fused", frame_index, cloud, labels, stage_s))

    def _offer(self, item: tuple[Any, ...]) -> None:
        with self._lock:
            if self._pending is not None:
                self._skipped += 1
            self._pending = item
        self.wakeup.set()

    def process_pending(self) -> CloudSnapshot | None:
        """The snapshot of the newest offered frame (the worker's thread); None when none waits."""
        with self._lock:
            item, self._pending = self._pending, None
            self.wakeup.clear()
        if item is None:
            return None
        if item[0] == "fused":
            _, index, cloud, labels, stages = item
        else:
            from thermoteach_app.core.live_estimate import fuse_and_label

            _, frame, truth = item
            cloud, labels, stages = fuse_and_label(frame, truth, self.rig, self.segmentation, self._segmenter)
            index = frame.index
        snap = cloud_snapshot(
            index, cloud, labels, max_points=self.max_points, laplacian=self.laplacian, stage_s=stages
        )
        with self._lock:
            self._done += 1
        return snap

    def publish(self, snapshot: CloudSnapshot) -> None:
        """Emit ``cloud_changed`` (call it in the thread that owns the views)."""
        self.cloud_changed.emit(snapshot)
