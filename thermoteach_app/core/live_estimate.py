"""The contact estimate while a take is recorded: frame by frame, keeping up by skipping.

:class:`LiveEstimate` is Qt-free. The thread that reads the sensor hands it every frame with
:meth:`LiveEstimate.submit` (it only keeps the newest one: submitting costs nothing and never
delays the recording); a worker calls :meth:`LiveEstimate.process_pending`, which fuses,
segments and steps the :class:`~thermoteach_app.core.estimator.pipeline.ContactEstimator` on
the newest frame and counts the frames it had to skip. The estimator pairs frames by time, so
it works on every n-th frame too; the final contact path is still computed from every frame
after Stop (:mod:`thermoteach_app.core.teach_processing`).

Events (psygnal)
----------------
``points_changed(snapshot)``
    Emitted by :meth:`publish` (in the thread that owns the views) with a :class:`LivePoints`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from thermoteach_app.core.frames import Frame, FrameTruth, FusedCloud, Rig

if TYPE_CHECKING:
    from thermoteach_app.core.estimator.config import EstimatorConfig
    from thermoteach_app.core.estimator.pipeline import ContactPoint


@dataclass(frozen=True)
class LivePoints:
    """The contact points estimated so far in a take, and what the estimate cost.

    Attributes
    ----------
    positions_sensor_m:
        (N, 3) contact points, metres, 3D sensor frame, in frame order.
    confidences:
        (N,) in [0, 1].
    frame_indices:
        (N,) the frame of each point.
    frames_done, frames_skipped:
        Frames estimated, and frames that arrived while one was being estimated and were
        replaced by a newer one before their turn.
    stage_s:
        Seconds the last frame took per stage: ``fusion``, ``segmentation``, ``estimator``.
    """

    positions_sensor_m: NDArray[np.float64]
    confidences: NDArray[np.float64]
    frame_indices: NDArray[np.int64]
    frames_done: int
    frames_skipped: int
    stage_s: dict[str, float] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(len(self.positions_sensor_m))


def project_to_camera(points_sensor_m: NDArray[np.floating], rig: Rig, camera: str) -> NDArray[np.float64]:
    """Pixel coordinates (N, 2) of 3D-sensor-frame points in the ``"rgb"`` or ``"thermal"`` image.

    NaN for points behind the camera. Uses the rig's intrinsics, distortion and extrinsics.
    """
    pts = np.asarray(points_sensor_m, dtype=np.float64).reshape(-1, 3)
    if camera == "rgb":
        model, T_cam_sensor = rig.rgb_camera, rig.T_rgb_sensor
    elif camera == "thermal":
        model, T_cam_sensor = rig.thermal_camera, rig.T_thermal_sensor
    else:
        raise ValueError(f"camera must be 'rgb' or 'thermal', got {camera!r}")
    if len(pts) == 0:
        return np.empty((0, 2))
    uv, _ = model.project(T_cam_sensor.apply(pts))
    return uv


LIVE_SEGMENTATIONS: tuple[str, ...] = ("classical", "truth", "network")
"""The segmentations of the live stages (:class:`LiveEstimate`, ``LiveCloud``)."""


def live_segmenter(segmentation: str) -> Any:
    """The stream's segmenter for ``segmentation`` (one of :data:`LIVE_SEGMENTATIONS`).

    A ``ClassicalSegmenter`` (its background model grows over the stream; also the fallback of
    ``"truth"`` for frames without labels), or for ``"network"`` a ``TrackingSegmenter`` of the
    shipped weights (torch is imported only then).
    """
    if segmentation not in LIVE_SEGMENTATIONS:
        raise ValueError(f"segmentation must be one of {', '.join(LIVE_SEGMENTATIONS)}, got {segmentation!r}")
    if segmentation == "network":
        from thermoteach_app.core.segmentation.network import TrackingSegmenter

        return TrackingSegmenter()
    from thermoteach_app.core.segmentation import ClassicalSegmenter

    return ClassicalSegmenter()


def fuse_and_label(
    frame: Frame, truth: FrameTruth | None, rig: Rig, segmentation: str, segmenter: Any
) -> tuple[FusedCloud, NDArray[np.int8], dict[str, float]]:
    """Fuse a frame (module 1) and label its points; the cloud, the labels and the seconds per stage.

    ``segmentation`` ``"truth"`` uses the simulator's labels when the frame has them, else (and
    for ``"classical"``) the stream's ``segmenter`` (a ``ClassicalSegmenter``, whose background
    model grows frame by frame): the rule of the processing after Stop. ``"network"``: the
    stream's ``segmenter`` is a :class:`~thermoteach_app.core.segmentation.network.TrackingSegmenter`
    (the network around the last frame's hand, the whole cloud every few frames).
    """
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import segment

    t0 = time.perf_counter()
    cloud = fuse_frame(frame, rig)
    t1 = time.perf_counter()
    labels_px = None if truth is None else truth.labels
    if segmentation == "network":
        labels = segmenter(cloud)
    else:
        method = "truth" if segmentation == "truth" and labels_px is not None else "classical"
        labels = segment(cloud, method, truth_pixel_labels=labels_px, segmenter=segmenter)
    return cloud, labels, {"fusion": t1 - t0, "segmentation": time.perf_counter() - t1}


class LiveEstimate:
    """Frame-by-frame contact estimation of one take (see the module docstring).

    Parameters
    ----------
    rig:
        The rig of the frames (fusion).
    config:
        The estimator's parameters (default: the product's).
    segmentation:
        ``"classical"``, ``"truth"`` to use the simulator's labels when a frame has them
        (the same rule as the processing after Stop; the classical one for frames without),
        or ``"network"`` (the shipped RandLA-Net, :func:`live_segmenter`).
    """

    points_changed = Signal(object)

    def __init__(
        self, rig: Rig, config: EstimatorConfig | None = None, segmentation: str = "classical"
    ) -> None:
        from thermoteach_app.core.estimator.config import EstimatorConfig
        from thermoteach_app.core.estimator.pipeline import ContactEstimator

        self.rig = rig
        self.config = config or EstimatorConfig()
        self.segmentation = segmentation
        self._estimator = ContactEstimator(self.config)
        self._segmenter = live_segmenter(segmentation)
        self._lock = threading.Lock()
        self._pending: tuple[Frame, FrameTruth | None] | None = None
        self._points: list[ContactPoint] = []
        self._done = 0
        self._skipped = 0
        self._stage: dict[str, float] = {}
        self.wakeup = threading.Event()
        #: Called in the worker with (frame index, fused cloud, labels, stage seconds) of each
        #: frame estimated (the live 3D view: :meth:`LiveCloud.submit_fused`), or None.
        self.on_fused: Callable[[int, FusedCloud, NDArray[np.int8], dict[str, float]], None] | None = None

    def submit(self, frame: Frame, truth: FrameTruth | None = None) -> None:
        """Offer a frame (any thread): it replaces a frame still waiting, which counts as skipped."""
        with self._lock:
            if self._pending is not None:
                self._skipped += 1
            self._pending = (frame, truth)
        self.wakeup.set()

    def process_pending(self) -> LivePoints | None:
        """Estimate the newest submitted frame (the worker's thread); None when none waits."""
        with self._lock:
            item, self._pending = self._pending, None
            self.wakeup.clear()
        if item is None:
            return None
        from thermoteach_app.core.estimator.source import step_labelled

        frame, truth = item
        cloud, labels, stages = fuse_and_label(frame, truth, self.rig, self.segmentation, self._segmenter)
        t2 = time.perf_counter()
        new = step_labelled(self._estimator, frame, cloud, labels)
        stages["estimator"] = time.perf_counter() - t2
        with self._lock:
            self._points += new
            self._done += 1
            self._stage = stages
        on_fused = self.on_fused
        if on_fused is not None:
            on_fused(frame.index, cloud, labels, dict(stages))
        return self.snapshot()

    def finish(self) -> LivePoints:
        """Estimate the frame still waiting, decide what is pending (end of the take); the snapshot."""
        self.process_pending()
        new = self._estimator.finish()
        with self._lock:
            self._points += new
        return self.snapshot()

    def snapshot(self) -> LivePoints:
        """The points so far (a copy)."""
        with self._lock:
            pts = sorted(self._points, key=lambda p: p.frame_index)
            done, skipped, stage = self._done, self._skipped, dict(self._stage)
        return LivePoints(
            np.array([p.position for p in pts], dtype=np.float64).reshape(-1, 3),
            np.array([p.confidence for p in pts], dtype=np.float64),
            np.array([p.frame_index for p in pts], dtype=np.int64),
            done,
            skipped,
            stage,
        )

    @property
    def stats(self) -> dict[str, int]:
        """The estimator's counters (:class:`~thermoteach_app.core.estimator.pipeline.EstimatorStats`)."""
        return self._estimator.stats.to_dict()

    def publish(self, snapshot: LivePoints) -> None:
        """Emit ``points_changed`` (call it in the thread that owns the views)."""
        self.points_changed.emit(snapshot)
