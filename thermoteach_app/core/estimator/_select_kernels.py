"""Compiled (numba) kernels of :mod:`thermoteach_app.core.estimator._select`.

Module-level functions, so that numba's disk cache (``cache=True``) holds: kernels defined in
a closure, calling each other through closure cells, were compiled again in every new process
(1.6 s for ``near``, 4.0 s for ``components``). Private: call them through ``_select``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def box(points, lo, hi):  # pragma: no cover - compiled
    n = points.shape[0]
    out = np.empty(n, np.int64)
    k = 0
    for i in range(n):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]:
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True, nogil=True)
def bounds(points, index):  # pragma: no cover - compiled
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    n = points.shape[0] if index.shape[0] == 0 else index.shape[0]
    for t in range(n):
        i = t if index.shape[0] == 0 else index[t]
        for a in range(3):
            v = points[i, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi[a]:
                hi[a] = v
    return lo, hi


@njit(cache=True, nogil=True)
def nearest(points, queries):  # pragma: no cover - compiled
    out = np.full(queries.shape[0], np.inf)
    for q in range(queries.shape[0]):
        best = np.inf
        qx, qy, qz = queries[q, 0], queries[q, 1], queries[q, 2]
        for i in range(points.shape[0]):
            dx = points[i, 0] - qx
            dy = points[i, 1] - qy
            dz = points[i, 2] - qz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < best:
                best = d2
        out[q] = np.sqrt(best)
    return out


@njit(cache=True, nogil=True)
def axis_cell(v, lo, cell, n):  # pragma: no cover - compiled
    c = np.int64(np.floor((v - lo) / cell))
    return min(max(c, 0), n - 1)


@njit(cache=True, nogil=True)
def cell_of(p, lo, cell, dims):  # pragma: no cover - compiled
    return (
        axis_cell(p[0], lo[0], cell, dims[0]),
        axis_cell(p[1], lo[1], cell, dims[1]),
        axis_cell(p[2], lo[2], cell, dims[2]),
    )


@njit(cache=True, nogil=True)
def dilate(occ):  # pragma: no cover - compiled
    nx, ny, nz = occ.shape
    out = np.zeros_like(occ)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if occ[i, j, k]:
                    for a in range(max(i - 1, 0), min(i + 2, nx)):
                        for b in range(max(j - 1, 0), min(j + 2, ny)):
                            for c in range(max(k - 1, 0), min(k + 2, nz)):
                                out[a, b, c] = True
    return out


@njit(cache=True, nogil=True)
def near(obj, obj_idx, hand, hand_idx, lo, cell, dims):  # pragma: no cover - compiled
    occ = np.zeros((dims[0], dims[1], dims[2]), np.bool_)
    for t in range(hand_idx.shape[0]):
        c = cell_of(hand[hand_idx[t]], lo, cell, dims)
        occ[c[0], c[1], c[2]] = True
    reach_hand = dilate(occ)
    keep_obj = np.empty(obj_idx.shape[0], np.int64)
    occ_obj = np.zeros_like(occ)
    k = 0
    for t in range(obj_idx.shape[0]):
        c = cell_of(obj[obj_idx[t]], lo, cell, dims)
        if reach_hand[c[0], c[1], c[2]]:
            keep_obj[k] = obj_idx[t]
            k += 1
            occ_obj[c[0], c[1], c[2]] = True
    reach_obj = dilate(occ_obj)
    keep_hand = np.empty(hand_idx.shape[0], np.int64)
    m = 0
    for t in range(hand_idx.shape[0]):
        c = cell_of(hand[hand_idx[t]], lo, cell, dims)
        if reach_obj[c[0], c[1], c[2]]:
            keep_hand[m] = hand_idx[t]
            m += 1
    return keep_obj[:k], keep_hand[:m]


@njit(cache=True, nogil=True)
def find(parent, i):  # pragma: no cover - compiled
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(cache=True, nogil=True)
def components(points, link, lo, cell, dims):  # pragma: no cover - compiled
    n = points.shape[0]
    cid = np.empty(n, np.int64)
    for i in range(n):
        cx, cy, cz = cell_of(points[i], lo, cell, dims)
        cid[i] = (cx * dims[1] + cy) * dims[2] + cz
    order = np.argsort(cid, kind="mergesort")
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    parent = np.arange(n)
    r2 = link * link
    for i in range(n):
        cx, cy, cz = cell_of(points[i], lo, cell, dims)
        for a in range(max(cx - 1, 0), min(cx + 2, dims[0])):
            for b in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                for c in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                    q = (a * dims[1] + b) * dims[2] + c
                    for t in range(start[q], start[q + 1]):
                        j = order[t]
                        if j <= i:
                            continue
                        dx = points[i, 0] - points[j, 0]
                        dy = points[i, 1] - points[j, 1]
                        dz = points[i, 2] - points[j, 2]
                        if dx * dx + dy * dy + dz * dz <= r2:
                            ri, rj = find(parent, i), find(parent, j)
                            if ri < rj:
                                parent[rj] = ri
                            elif rj < ri:
                                parent[ri] = rj
    roots = np.empty(n, np.int64)
    for i in range(n):
        roots[i] = find(parent, i)
    return roots
