"""Screen-space picking of waypoints: project them with the camera, then nearest point or box.

Pure numpy over the camera's 4x4 composite projection (world -> normalized device
coordinates), so the selection logic is tested without a display. Widget coordinates are Qt's:
logical pixels, origin top left.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

#: A click selects the nearest waypoint drawn within this many pixels of the pointer.
PICK_RADIUS_PX = 12.0


def project(points_m: ArrayLike, world_to_ndc: ArrayLike, width: float, height: float) -> F64:
    """(N, 2) widget coordinates (px, y down) of world points; NaN behind the camera.

    Parameters
    ----------
    points_m:
        (N, 3) points, world frame.
    world_to_ndc:
        (4, 4) the camera's composite projection (VTK's
        ``GetCompositeProjectionTransformMatrix(aspect, -1, 1)``).
    width, height:
        Size of the view in widget pixels.
    """
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    m = np.asarray(world_to_ndc, dtype=np.float64).reshape(4, 4)
    h = np.c_[p, np.ones(len(p))] @ m.T
    w = h[:, 3]
    out = np.full((len(p), 2), np.nan)
    front = w > 1e-12
    ndc = h[front, :2] / w[front, None]
    out[front, 0] = (ndc[:, 0] + 1.0) * 0.5 * width
    out[front, 1] = (1.0 - ndc[:, 1]) * 0.5 * height
    return out


def nearest(screen_xy: ArrayLike, x: float, y: float, radius_px: float = PICK_RADIUS_PX) -> int:
    """Index of the projected point nearest (x, y) within ``radius_px``; -1 if none."""
    s = np.asarray(screen_xy, dtype=np.float64).reshape(-1, 2)
    if not len(s):
        return -1
    d = np.hypot(s[:, 0] - x, s[:, 1] - y)
    d[~np.isfinite(d)] = np.inf
    i = int(np.argmin(d))
    return i if d[i] <= radius_px else -1


def in_box(screen_xy: ArrayLike, x0: float, y0: float, x1: float, y1: float) -> NDArray[np.int64]:
    """Indices of the projected points inside the box with corners (x0, y0) and (x1, y1)."""
    s = np.asarray(screen_xy, dtype=np.float64).reshape(-1, 2)
    lo_x, hi_x = sorted((x0, x1))
    lo_y, hi_y = sorted((y0, y1))
    with np.errstate(invalid="ignore"):
        inside = (s[:, 0] >= lo_x) & (s[:, 0] <= hi_x) & (s[:, 1] >= lo_y) & (s[:, 1] <= hi_y)
    return np.flatnonzero(inside)


#: A drag follows the surface point drawn within this many pixels of the pointer.
SURFACE_RADIUS_PX = 6.0
#: Points this much farther from the camera than the nearest under the pointer are behind the surface.
SURFACE_DEPTH_BAND_M = 0.005


def surface_point(
    points_m: ArrayLike,
    world_to_ndc: ArrayLike,
    width: float,
    height: float,
    x: float,
    y: float,
    radius_px: float = SURFACE_RADIUS_PX,
    depth_band_m: float = SURFACE_DEPTH_BAND_M,
) -> int:
    """Index of the point seen under widget point (x, y); -1 if none.

    Of the points drawn within 2 px of (x, y) (else 4 px, else ``radius_px``), those within
    ``depth_band_m`` of the nearest to the camera are the surface in front (not one behind
    it); of those, the one drawn nearest the pointer (on a slanted surface the nearest to the
    camera lies off the pointer, toward the camera). Same conventions as :func:`project`; the depth is the perspective
    divisor ``w`` (the distance along the view axis, metres).
    """
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        return -1
    m = np.asarray(world_to_ndc, dtype=np.float64).reshape(4, 4)
    h = np.c_[p, np.ones(len(p))] @ m.T
    w = h[:, 3]
    front = w > 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = (h[:, 0] / w + 1.0) * 0.5 * width
        sy = (1.0 - h[:, 1] / w) * 0.5 * height
    d_px = np.hypot(sx - x, sy - y)
    for r in (min(2.0, radius_px), min(4.0, radius_px), radius_px):
        # the smallest ring that holds a point: a slanted surface spans little depth in it
        idx = np.flatnonzero(front & (d_px <= r))
        if len(idx):
            break
    else:
        return -1
    surface = idx[w[idx] <= w[idx].min() + depth_band_m]
    return int(surface[np.argmin(d_px[surface])])
