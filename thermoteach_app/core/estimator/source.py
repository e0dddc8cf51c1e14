"""Run the estimator over a whole source: a recording or any :class:`Sensor`, to a :class:`ContactPath`.

Per frame: fusion (module 1) -> segmentation -> :class:`ContactEstimator` (modules 2-3). The
result is in time order; processed frames without a contact are listed as gaps.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from thermoteach_app.core.contact_path import ContactPath
from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator, ContactPoint
from thermoteach_app.core.estimator.reasons import shortfall_reason, trace_fallback_note  # noqa: F401 - re-exported
from thermoteach_app.core.estimator.trace_only import TraceAccumulator
from thermoteach_app.core.frames import Frame, FrameTruth, FusedCloud, Label, Rig
from thermoteach_app.core.segmentation import SEGMENTATION_METHODS, ClassicalSegmenter, segment

Progress = Callable[[int, int | None], None]
"""Called after each frame with (frames done, total or None)."""


def _frames(source: Any, with_truth: bool) -> tuple[Iterator[tuple[Frame, FrameTruth | None]], int | None]:
    """Frames from a Recording (``frame(i)``) or a Sensor (``read()``), with their truth if asked.

    Without ``with_truth`` no truth is read at all (a recording's label images may be missing).
    """
    if hasattr(source, "frame") and hasattr(source, "__len__"):
        n = len(source)

        def rec() -> Iterator[tuple[Frame, FrameTruth | None]]:
            for i in range(n):
                yield source.frame(i), source.truth(i) if with_truth else None

        return rec(), n
    if hasattr(source, "read"):

        def sensor() -> Iterator[tuple[Frame, FrameTruth | None]]:
            while True:
                frame = source.read()
                if frame is None:
                    return
                yield frame, source.truth() if with_truth else None

        return sensor(), None
    raise TypeError(f"cannot read frames from {type(source).__name__}: need a Recording or a Sensor")


def split_cloud(
    cloud: FusedCloud, labels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A labelled cloud as the estimator's input.

    Returns the object points with a valid temperature (N, 3) m, their temperatures (N,) C,
    the hand points (M, 3) m and the object points' depth-pixel indices (N,).
    """
    obj = (labels == int(Label.OBJECT)) & cloud.thermal_valid & np.isfinite(cloud.temperature_c)
    hand = labels == int(Label.HAND)
    return (
        cloud.xyz[obj],
        cloud.temperature_c[obj].astype(np.float64),
        cloud.xyz[hand],
        cloud.pixel_index[obj],
    )


def step_labelled(
    estimator: ContactEstimator,
    frame: Frame,
    cloud: FusedCloud,
    labels: np.ndarray,
    split: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> list[ContactPoint]:
    """Feed one labelled frame to ``estimator``; returns the points it decided.

    The object points with a temperature and the hand (``split``: :func:`split_cloud` of the
    frame, made here when None), and every object point with its depth pixel as the
    fingertip's surface.
    """
    obj, temp, hand, pix = split if split is not None else split_cloud(cloud, labels)
    surface = labels == int(Label.OBJECT)  # with or without a temperature
    return estimator.step(
        frame.index,
        frame.time_s,
        obj,
        temp,
        hand,
        pix,
        surface_points=cloud.xyz[surface],
        surface_pixels=cloud.pixel_index[surface],
    )


def contact_path_from_points(
    points: list[ContactPoint],
    processed: list[int],
    rig: Rig,
    config: EstimatorConfig,
    *,
    recording: str | None = None,
    extra_parameters: dict[str, Any] | None = None,
) -> ContactPath:
    """Assemble a :class:`ContactPath` (time order, one point per frame) from the estimator's points."""
    by_frame: dict[int, ContactPoint] = {}
    for p in points:
        by_frame.setdefault(p.frame_index, p)
    ordered = [by_frame[k] for k in sorted(by_frame)]
    params: dict[str, Any] = {"estimator": config.to_dict()}
    params.update(extra_parameters or {})
    return ContactPath(
        times_s=np.array([p.time_s for p in ordered], dtype=np.float64),
        positions_sensor_m=np.array([p.position for p in ordered], dtype=np.float64).reshape(-1, 3),
        normals_sensor=np.array([p.normal for p in ordered], dtype=np.float64).reshape(-1, 3),
        confidence=np.array([p.confidence for p in ordered], dtype=np.float64),
        frame_indices=np.array([p.frame_index for p in ordered], dtype=np.int64),
        T_base_sensor=rig.T_base_sensor,
        recording=recording,
        method=config.method,
        parameters=params,
        gaps=sorted(set(processed) - set(by_frame)),
    )


#: The heat trace is followed (for the fallback) until the fingertip has given this many points.
_TRACE_UNTIL_POINTS = 10


def estimate_contact_path(
    source: Any,
    config: EstimatorConfig | None = None,
    *,
    segmentation: str = "classical",
    recording: str | None = None,
    progress: Progress | None = None,
) -> ContactPath:
    """Estimate the contact path of a stroke from a recording or a sensor.

    Parameters
    ----------
    source:
        A :class:`~thermoteach_app.core.recording.Recording` (``frame(i)``, ``truth(i)``,
        ``rig``) or any :class:`~thermoteach_app.core.sensors.base.Sensor` (read until None).
    config:
        Estimator parameters (method included); defaults if None.
    segmentation:
        ``"classical"`` or ``"truth"`` (needs per-frame truth labels).
    recording:
        Path written into the contact path as its origin.
    progress:
        Optional callback after each frame.

    Returns
    -------
    ContactPath
        Positions in the sensor frame, one point per frame that had a contact.
    """
    from thermoteach_app.core.fusion import fuse_frame

    cfg = config or EstimatorConfig()
    if segmentation not in SEGMENTATION_METHODS:
        raise ValueError(
            f"unknown segmentation {segmentation!r}; choose one of {', '.join(SEGMENTATION_METHODS)}"
        )
    rig: Rig = source.rig
    frames, total = _frames(source, with_truth=segmentation == "truth")
    estimator = ContactEstimator(cfg)
    # the heat trace alone, for a stroke whose fingertip the 3D sensor never saw (trace_only.py)
    depth_cam = rig.depth_camera
    trace = TraceAccumulator(depth_cam.width, depth_cam.height) if cfg.trace_fallback else None
    segmenter = ClassicalSegmenter()
    points: list[ContactPoint] = []
    processed: list[int] = []
    for done, (frame, truth) in enumerate(frames, start=1):
        cloud = fuse_frame(frame, rig)
        pixel_labels = None if truth is None else truth.labels
        if segmentation == "truth" and pixel_labels is None:
            raise ValueError(f"frame {frame.index} has no ground-truth labels: use segmentation 'classical'")
        labels = segment(cloud, segmentation, truth_pixel_labels=pixel_labels, segmenter=segmenter)
        split = split_cloud(cloud, labels)
        obj, temp, _, pix = split
        points += step_labelled(estimator, frame, cloud, labels, split)
        if trace is not None and len(points) >= _TRACE_UNTIL_POINTS:
            trace = None  # the fingertip works: no fallback needed (70 ms a frame at full resolution)
        if trace is not None:
            hand_pixels = cloud.pixel_index[labels == int(Label.HAND)]
            trace.update(frame.index, frame.time_s, obj, temp, pix, hand_pixels)
        processed.append(frame.index)
        if progress is not None:
            progress(done, total)
    points += estimator.finish()
    extra: dict[str, Any] = {"segmentation": segmentation, "estimator_stats": estimator.stats.to_dict()}
    if trace is not None and len(points) < 2:
        found = [
            ContactPoint(f, t, p, n, c, processed[-1], "trace") for f, t, p, n, c in trace.contact_points()
        ]
        used = len(found) >= 2
        extra["trace_fallback"] = {"fresh_heat_pixels": trace.n_fresh(), "points": len(found), "used": used}
        if used:
            points = found
    return contact_path_from_points(points, processed, rig, cfg, recording=recording, extra_parameters=extra)


def thin_contact_path(path: ContactPath, n: int) -> ContactPath:
    """``n`` points of a path at equal time steps (the paper takes 15 per 15 cm stroke).

    The step is a whole number of frame periods (the median spacing of the path's times):
    ``k = floor(span / (n - 1))`` frames, so that the points are equally spaced in time (a
    step alternating between 3 and 4 frames would alternate the step length by a third). Point
    m is the path's point nearest in time to ``t0 + m k dt``; with gaps in the path a point
    may repeat and is then dropped. A path of at most ``n`` points is returned unchanged.
    """
    if n < 2:
        raise ValueError(f"thin_contact_path: n must be at least 2, got {n}")
    if len(path) <= n:
        return path
    t = path.times_s
    dt = float(np.median(np.diff(t)))
    k = max(1, int(np.floor((t[-1] - t[0]) / dt / (n - 1) + 1e-6)))
    targets = t[0] + np.arange(n) * k * dt
    right = np.clip(np.searchsorted(t, targets), 0, len(t) - 1)
    left = np.clip(right - 1, 0, len(t) - 1)
    # the nearer of the two neighbours in time
    pick = np.unique(np.where(np.abs(t[left] - targets) <= np.abs(t[right] - targets), left, right))
    return ContactPath(
        times_s=t[pick],
        positions_sensor_m=path.positions_sensor_m[pick],
        normals_sensor=path.normals_sensor[pick],
        confidence=path.confidence[pick],
        frame_indices=path.frame_indices[pick],
        T_base_sensor=path.T_base_sensor,
        recording=path.recording,
        method=path.method,
        parameters={**path.parameters, "thinned_to": n},
        gaps=list(path.gaps),
    )
