"""A contact path's structure: strokes separated by lift-offs, and the places the finger rests.

Pure functions over the contact path's arrays (times in seconds, positions in metres, one
frame). :func:`split_segments` cuts the path where the finger was lifted (a gap in time or in
space); :func:`merge_stalls` turns every run of points that stay within a small radius (a
finger at rest, or near-duplicate estimates of a slow finger) into one point, so that neither
the resampling nor the roll chatters on the estimator's noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def split_segments(
    times_s: ArrayLike,
    positions_m: ArrayLike,
    max_gap_s: float | None = 0.5,
    max_gap_m: float | None = 0.02,
) -> list[NDArray[np.int64]]:
    """Index arrays of the strokes of a contact path, cut where the finger was lifted.

    Parameters
    ----------
    times_s:
        (N,) increasing times, or None (no cut in time).
    positions_m:
        (N, 3) points, metres.
    max_gap_s:
        A step longer than this in time is a lift-off: 0.5 s, five frames at 10 Hz (a lift and
        re-touch takes longer; a missed frame or two of a finger in contact is shorter).
        None: never.
    max_gap_m:
        A step longer than this in space is a lift-off too: 20 mm, more than a finger moves
        between two frames (80 mm/s at 10 Hz is 8 mm) even with one frame missed. None: never.

    Returns
    -------
    Index arrays (each increasing, together covering 0..N-1 in order); empty list for N = 0.
    """
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
    n = p.shape[0]
    if n == 0:
        return []
    cut = np.zeros(max(n - 1, 0), dtype=bool)
    if times_s is not None and max_gap_s is not None:
        t = np.asarray(times_s, dtype=np.float64).reshape(n)
        cut |= np.diff(t) > max_gap_s
    if max_gap_m is not None:
        cut |= np.linalg.norm(np.diff(p, axis=0), axis=1) > max_gap_m
    bounds = np.concatenate([[0], np.flatnonzero(cut) + 1, [n]])
    return [np.arange(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def describe_lift(lift: dict) -> str:
    """A lift-off of the planner's ``source["lifts"]`` in words, for the technician.

    "after frame 12, before frame 18 (0.60 s, 30.2 mm without a contact point)".
    """
    gap = f"{lift['gap_s']:.2f} s, " if lift.get("gap_s") is not None else ""
    return (
        f"after frame {lift['after_frame']}, before frame {lift['before_frame']} "
        f"({gap}{1000 * lift['gap_m']:.1f} mm without a contact point)"
    )


@dataclass(frozen=True)
class MergedPoints:
    """Points after :func:`merge_stalls`.

    Attributes
    ----------
    positions_m:
        (M, 3) cluster centroids, metres.
    normals:
        (M, 3) unit mean normals.
    times_s:
        (M,) mean time of each cluster.
    duration_s:
        (M,) time from the cluster's first to its last point (0 for a single point).
    groups:
        (N,) index of the cluster each input point went into.
    """

    positions_m: F64
    normals: F64
    times_s: F64
    duration_s: F64
    groups: NDArray[np.int64]


def merge_stalls(
    times_s: ArrayLike,
    positions_m: ArrayLike,
    normals: ArrayLike,
    radius_m: float = 0.0015,
    stall_speed_m_s: float = 0.02,
) -> MergedPoints:
    """Merge each run of consecutive points that stays within ``radius_m`` of its centroid.

    A finger at rest gives a run of estimates scattered by the estimator's noise; a slow finger
    gives near-duplicates. Either becomes one point (the run's centroid and mean normal), which
    carries the run's duration (a stall's dwell). 1.5 mm: about three times the estimator's
    jitter at rest, and under the 2 mm contact accuracy, so a merged point stays on the stroke.

    Parameters
    ----------
    times_s:
        (N,) increasing times (seconds).
    positions_m:
        (N, 3) points, metres.
    normals:
        (N, 3) unit normals.
    radius_m:
        Merge radius; 0 merges only exact duplicates.
    stall_speed_m_s:
        A point more than ``radius_m`` from the one before it, reached faster than this
        (20 mm/s, twice the slowest teaching stroke), is no stall and joins no run: the two
        samples either side of a sharp corner lie close together in space (3 mm apart for
        2.5 mm either side of a 106 degree turn at 50 mm/s) and merging them cut the corner.
    """
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n = p.shape[0]
    if t.shape != (n,) or nrm.shape != (n, 3):
        raise ValueError(f"times {t.shape}, positions {p.shape} and normals {nrm.shape} do not match")
    groups = np.zeros(n, dtype=np.int64)
    starts = [0]
    total = p[0].copy() if n else np.zeros(3)
    count = 1
    for i in range(1, n):
        centroid = (total + p[i]) / (count + 1)
        members = p[starts[-1] : i + 1]
        step = float(np.linalg.norm(p[i] - p[i - 1]))
        dt = float(t[i] - t[i - 1])
        moving = step > radius_m and step > stall_speed_m_s * dt
        if not moving and np.all(np.linalg.norm(members - centroid, axis=1) <= radius_m):
            total += p[i]
            count += 1
        else:
            starts.append(i)
            total, count = p[i].copy(), 1
        groups[i] = len(starts) - 1
    bounds = np.array([*starts, n])
    m = len(starts)
    pos = np.empty((m, 3))
    nr = np.empty((m, 3))
    tm = np.empty(m)
    dur = np.empty(m)
    for k in range(m):
        a, b = bounds[k], bounds[k + 1]
        pos[k] = p[a:b].mean(axis=0)
        v = nrm[a:b].sum(axis=0)
        nr[k] = v / np.linalg.norm(v)
        tm[k] = t[a:b].mean()
        dur[k] = t[b - 1] - t[a]
    return MergedPoints(pos, nr, tm, dur, groups)
