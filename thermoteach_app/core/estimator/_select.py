"""Compiled (numba) selection of points: in an axis-aligned box, and near another point set.

A whole object cloud has about 10^5 points; numpy's six comparisons and their boolean
temporaries cost about 5 ms per box there, this loop about 0.3 ms. Compiled on first use and
cached on disk.

:func:`near_candidates` is the exact coarse step of the hand/object distance search: a grid of
cells at least ``reach`` wide, so that two points closer than ``reach`` lie in the same or in
adjacent cells (26 neighbours). An object point is kept when a cell next to its own holds a hand
point, a hand point when a cell next to its own holds a kept object point: every pair closer
than ``reach`` survives, and the k-d tree is then built on a few thousand hand points instead
of all of them (a whole hand: 3.4e4 points, 10 ms of tree build and queries).

Also here: :func:`bounds` (a bounding box in one pass), :func:`nearest_distances` (brute force
for a few queries) and :func:`linked_roots` (single-linkage clusters on the same kind of grid).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Cells per axis at most (the grid is re-sized to coarser cells beyond: still exact).
_MAX_CELLS_PER_AXIS = 64


_KERNELS: dict = {}
_ALL = np.empty(0, np.int64)


def _compiled(name: str):  # noqa: ANN202 - a compiled function
    """The compiled kernel ``name`` (compiled, or loaded from numba's disk cache, on first use)."""
    if not _KERNELS:
        from thermoteach_app.core.estimator import _select_kernels as k

        _KERNELS.update(box=k.box, bounds=k.bounds, nearest=k.nearest, near=k.near, components=k.components)
    return _KERNELS[name]


def bounds(
    points: NDArray[np.float64], index: NDArray[np.int64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Corners ``lo, hi`` ((3,) each, metres) of the bounding box of ``points[index]``.

    Parameters
    ----------
    points:
        (N, 3) float64, metres; N >= 1.
    index:
        Optional (n,) indices into ``points``, n >= 1 (None: all points). The same values as
        ``points[index].min(axis=0)`` and ``.max(axis=0)`` in one pass without a copy (numpy's
        reduction along the first axis of an (N, 3) array costs 1.4 ms for 3e4 points).
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if len(p) == 0 or (index is not None and len(index) == 0):
        raise ValueError("bounds: no points")
    return _compiled("bounds")(p, _ALL if index is None else np.ascontiguousarray(index, dtype=np.int64))


def box_indices(
    points: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Indices (ascending) of the points with ``lo <= p <= hi`` on every axis.

    Parameters
    ----------
    points:
        (N, 3) float64, metres.
    lo, hi:
        (3,) corners of the box, same frame.
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    return _compiled("box")(
        p, np.asarray(lo, dtype=np.float64).reshape(3), np.asarray(hi, dtype=np.float64).reshape(3)
    )


def nearest_distances(points: NDArray[np.float64], queries: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance (metres) from each query to its nearest point, by brute force (inf without points).

    For a handful of queries against a whole hand (3e4 points: 0.05 ms a query) this beats
    building a k-d tree (7 ms). Parameters: ``points`` (N, 3) and ``queries`` (Q, 3) float64,
    metres, same frame. Returns (Q,) float64.
    """
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    q = np.ascontiguousarray(queries, dtype=np.float64).reshape(-1, 3)
    return _compiled("nearest")(p, q)


def near_candidates(
    a_points: NDArray[np.float64],
    a_index: NDArray[np.int64],
    b_points: NDArray[np.float64],
    b_index: NDArray[np.int64],
    reach_m: float,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Subsets of two point sets that hold every pair closer than ``reach_m`` (a superset).

    Parameters
    ----------
    a_points, b_points:
        (N, 3) and (M, 3) float64, metres, same frame.
    a_index, b_index:
        (n,) and (m,) indices of the points of each set to consider (ascending: the result
        keeps their order).
    reach_m:
        Distance, metres, > 0.

    Returns
    -------
    a_keep, b_keep:
        The entries of ``a_index`` with a point of ``b_index`` possibly closer than ``reach_m``,
        and the entries of ``b_index`` possibly closer than that to a kept point of ``a``.
        Never a false negative: any pair (i, j) with ``|a_i - b_j| < reach_m`` has
        ``i in a_keep`` and ``j in b_keep``.
    """
    a = np.ascontiguousarray(a_points, dtype=np.float64)
    b = np.ascontiguousarray(b_points, dtype=np.float64)
    ai = np.ascontiguousarray(a_index, dtype=np.int64)
    bi = np.ascontiguousarray(b_index, dtype=np.int64)
    if not reach_m > 0:
        raise ValueError(f"near_candidates: reach_m must be > 0 metres, got {reach_m}")
    if ai.size == 0 or bi.size == 0:
        return ai[:0], bi[:0]
    alo, ahi = bounds(a, ai)
    blo, bhi = bounds(b, bi)
    lo, hi = np.minimum(alo, blo), np.maximum(ahi, bhi)
    # a hair wider than reach: rounding of (p - lo) / cell can never split a closer pair by two cells
    cell = max(reach_m * (1.0 + 1e-6), float((hi - lo).max()) / (_MAX_CELLS_PER_AXIS - 1))
    dims = (np.floor((hi - lo) / cell).astype(np.int64) + 1).clip(1, _MAX_CELLS_PER_AXIS)
    return _compiled("near")(a, ai, b, bi, lo, cell, dims)


def linked_roots(points: NDArray[np.float64], link_m: float) -> NDArray[np.int64]:
    """Single-linkage clusters: for each point the smallest index of its cluster.

    Two points belong to one cluster when a chain of points joins them whose steps are at most
    ``link_m`` long (the pairs of ``cKDTree.query_pairs(link_m)``), found on a grid of cells
    ``link_m`` wide with a union-find instead of a list of all pairs (a ring of 500 points at
    the sensor's 0.6 mm has 4e4 pairs within 4 mm).

    Parameters
    ----------
    points:
        (N, 3) float64, metres.
    link_m:
        Longest step, metres, > 0.

    Returns
    -------
    (N,) int64 indices into ``points``: the cluster's smallest index (so that clusters are
    numbered in the order of their first point, as ``scipy.sparse.csgraph.connected_components``
    numbers them).
    """
    if not link_m > 0:
        raise ValueError(f"linked_roots: link_m must be > 0 metres, got {link_m}")
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return np.empty(0, np.int64)
    lo, hi = bounds(p)
    cell = max(link_m * (1.0 + 1e-6), float((hi - lo).max()) / (_MAX_CELLS_PER_AXIS - 1))
    dims = (np.floor((hi - lo) / cell).astype(np.int64) + 1).clip(1, _MAX_CELLS_PER_AXIS)
    return _compiled("components")(p, float(link_m), lo, cell, dims)
