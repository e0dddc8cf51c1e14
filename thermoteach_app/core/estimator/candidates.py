"""Candidate regions (paper section 5.2): the area the finger hid at frame j, observed at frame i.

``N(j)`` is the set of object points in the sphere of radius R around anchor j. At frame i
(later) the finger has moved on: the points of ``N(i)`` that have no point of ``N(j)`` within
the tolerance r_c were hidden at j (under and behind the finger) and are visible now, with
their residual heat. They form the candidate region ``C(j)``; its range is decided at j, its
positions and temperatures are read at i.

One reading of ours (the paper's Appendix SB is not public): a point of ``N(i)`` outside the
sphere of j has no neighbour in ``N(j)`` only because ``N(j)`` ends there, not because the
finger hid it; candidates are therefore restricted to the sphere of j shrunk by r_c.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree


def sphere_indices(
    points: NDArray[np.floating], center: NDArray[np.floating], radius_m: float
) -> NDArray[np.intp]:
    """Indices of the points within ``radius_m`` of ``center``.

    Parameters
    ----------
    points:
        (N, 3) points, metres.
    center:
        (3,) centre, metres, same frame.
    radius_m:
        Sphere radius, metres.

    Returns
    -------
    (K,) intp indices into ``points``, ascending.
    """
    from thermoteach_app.core.estimator._select import box_indices

    p = np.asarray(points, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64).reshape(3)
    # A box test first keeps the exact distance to the few points near the sphere.
    box = box_indices(p, c - radius_m, c + radius_m)
    d2 = np.sum((p[box] - c) ** 2, axis=1)
    return box[d2 <= radius_m * radius_m]


def median_spacing(
    points: NDArray[np.floating], *, max_samples: int = 500, seed: int = 0, tree: Any = None
) -> float:
    """Median distance from a point to its nearest neighbour, metres (NaN for fewer than 2 points).

    At most ``max_samples`` points (drawn with a fixed seed, so that the result is repeatable)
    are queried: the spacing is a bulk property and 500 samples give it to a few percent.
    ``tree`` is an optional ``cKDTree`` of ``points`` already built.
    """
    p = np.asarray(points, dtype=np.float64)
    if len(p) < 2:
        return float("nan")
    tree = tree if tree is not None else cKDTree(p)
    sample = p
    if len(p) > max_samples:
        sample = p[np.random.default_rng(seed).choice(len(p), max_samples, replace=False)]
    d, _ = tree.query(sample, k=2)
    return float(np.median(d[:, 1]))


def candidate_mask(
    current_points: NDArray[np.floating],
    previous_points: NDArray[np.floating],
    previous_anchor: NDArray[np.floating],
    *,
    radius_m: float,
    tolerance_m: float,
    previous_tree: Any = None,
) -> NDArray[np.bool_]:
    """Which points of ``N(i)`` form the candidate region ``C(j)``.

    Parameters
    ----------
    current_points:
        (K, 3) the points of ``N(i)``, metres.
    previous_points:
        (L, 3) the points of ``N(j)``, metres, same frame (a static object and sensor).
    previous_anchor:
        (3,) anchor j, the centre of ``N(j)``.
    radius_m:
        Radius R of the spheres.
    tolerance_m:
        r_c: a point with a point of ``N(j)`` closer than this "overlaps" it.
    previous_tree:
        Optional ``cKDTree`` of ``previous_points`` already built.

    Returns
    -------
    (K,) bool: True for points of ``N(i)`` inside the sphere of j shrunk by r_c that have no
    point of ``N(j)`` within r_c.
    """
    cur = np.asarray(current_points, dtype=np.float64).reshape(-1, 3)
    prev = np.asarray(previous_points, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(previous_anchor, dtype=np.float64).reshape(3)
    if tolerance_m <= 0 or radius_m <= tolerance_m:
        raise ValueError(f"need 0 < tolerance_m < radius_m, got {tolerance_m}, {radius_m}")
    inside = np.sum((cur - a) ** 2, axis=1) < (radius_m - tolerance_m) ** 2
    mask = np.zeros(len(cur), dtype=bool)
    if not inside.any():
        return mask
    if len(prev) == 0:
        mask[inside] = True
        return mask
    idx = np.flatnonzero(inside)
    tree = previous_tree if previous_tree is not None else cKDTree(prev)
    dist, _ = tree.query(cur[idx], k=1, distance_upper_bound=tolerance_m)
    mask[idx[~np.isfinite(dist)]] = True
    return mask


def tolerance_for(
    previous_points: NDArray[np.floating], floor_m: float, spacings: float, tree: Any = None
) -> float:
    """The tolerance r_c: ``max(floor_m, spacings * median spacing of N(j))``, metres."""
    s = median_spacing(previous_points, tree=tree)
    if not np.isfinite(s):
        return float(floor_m)
    return float(max(floor_m, spacings * s))


def voxel_subsample(points: NDArray[np.floating], voxel_m: float) -> NDArray[np.intp]:
    """Indices (ascending) of one point per occupied cube of edge ``voxel_m`` (the first in order).

    Deterministic for the same input. Parameters: ``points`` (N, 3) metres; ``voxel_m`` > 0.
    """
    from thermoteach_app.core.estimator._select import bounds

    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.empty(0, dtype=np.intp)
    keys = np.floor((p - bounds(p)[0]) / voxel_m).astype(np.int64)
    n = keys.max(axis=0) + 1
    if float(n[0]) * float(n[1]) * float(n[2]) < 2.0**62:
        # one int64 key per cube: the stable sort of np.unique keeps each cube's first point,
        # as the row-wise unique does, at a fifth of its cost
        _, first = np.unique((keys[:, 0] * n[1] + keys[:, 1]) * n[2] + keys[:, 2], return_index=True)
    else:
        _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)
