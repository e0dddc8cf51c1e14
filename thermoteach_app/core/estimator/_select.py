"""Compiled (numba) selection of points in an axis-aligned box: one pass, no temporaries.

A whole object cloud has about 10^5 points; numpy's six comparisons and their boolean
temporaries cost about 5 ms per box there, this loop about 0.3 ms. Compiled on first use and
cached on disk.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _kernel():  # noqa: ANN202 - the compiled function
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

    return box


_BOX = None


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
    global _BOX
    if _BOX is None:
        _BOX = _kernel()
    p = np.ascontiguousarray(points, dtype=np.float64)
    return _BOX(p, np.asarray(lo, dtype=np.float64).reshape(3), np.asarray(hi, dtype=np.float64).reshape(3))
