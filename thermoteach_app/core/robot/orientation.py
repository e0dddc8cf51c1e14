"""Tool orientation from surface normals: tool z into the surface, smooth roll about it.

Paper section 7: the tool moves perpendicular to the surface. The tool's z axis is the
inverted surface normal (normals point out of the surface, toward the sensor side); the
rotation about the tool axis is free, and is chosen so that it changes smoothly along the path.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.geometry import as_points3, pca_normals

F64 = NDArray[np.float64]
RollMode = Literal["path", "fixed"]


def estimate_normals(
    points: ArrayLike,
    queries: ArrayLike,
    radius_m: float = 0.01,
    viewpoint: ArrayLike = (0.0, 0.0, 0.0),
    min_neighbours: int = 6,
) -> F64:
    """Surface normals at query positions by PCA of the object's points around each one.

    Parameters
    ----------
    points:
        (M, 3) object points, metres, any frame (the sensor frame in practice).
    queries:
        (N, 3) positions where a normal is wanted (contact points), same frame.
    radius_m:
        Neighbourhood radius. 10 mm: about 10 point spacings of a sub-millimetre 3D sensor, wide
        enough to average its noise, narrow enough to follow a finger-sized curvature.
    viewpoint:
        (3,) a point on the outer side of the surface; normals are flipped toward it. The
        sensor's origin (the default, in the sensor frame) sees the surface from outside.
    min_neighbours:
        Fewer neighbours than this gives a NaN normal (not enough support for a plane).

    Returns
    -------
    (N, 3) unit normals, pointing out of the surface toward ``viewpoint``; NaN rows where the
    neighbourhood is too small.
    """
    return pca_normals(
        as_points3(points, "points", finite=True),
        as_points3(queries, "queries", finite=True),
        radius_m,
        viewpoint=viewpoint,
        min_neighbours=min_neighbours,
    )


def _project_unit(v: F64, z: F64) -> tuple[F64, NDArray[np.bool_]]:
    """Component of rows ``v`` orthogonal to unit rows ``z``, normalized; flag of degenerate rows."""
    p = v - np.sum(v * z, axis=1, keepdims=True) * z
    n = np.linalg.norm(p, axis=1)
    good = n > 1e-6
    p[good] /= n[good, None]
    return p, good


def tool_rotations(
    normals: ArrayLike,
    positions: ArrayLike | None = None,
    mode: RollMode = "path",
    reference_x: ArrayLike = (1.0, 0.0, 0.0),
) -> F64:
    """TCP orientations ``R_base_tcp`` (N, 3, 3) with the tool z axis into the surface.

    Parameters
    ----------
    normals:
        (N, 3) unit surface normals (out of the surface), base frame.
    positions:
        (N, 3) waypoint positions, metres; needed for ``mode="path"``.
    mode:
        ``"path"``: the tool x axis follows the direction of travel projected onto the tangent
        plane (the tool "leads" with its x axis, as a brush or glue nozzle would).
        ``"fixed"``: the tool x axis is ``reference_x`` projected onto the tangent plane, so the
        tool keeps its heading whatever the path does.
    reference_x:
        (3,) base-frame direction for ``mode="fixed"``, and the fallback where the direction of
        travel is undefined (a single point, or travel along the normal).

    Returns
    -------
    (N, 3, 3) rotation matrices; columns are the tool's x, y, z axes in the base frame. The roll
    about z never jumps by more than the path turns: rows where the reference degenerates carry
    the neighbouring x axis over.
    """
    nrm = as_points3(normals, "normals", finite=True)
    n = nrm.shape[0]
    z = -nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    ref = np.asarray(reference_x, dtype=np.float64).reshape(3)
    if mode == "path":
        if positions is None:
            raise ValueError("mode='path' needs the waypoint positions")
        p = as_points3(positions, "positions", finite=True)
        if p.shape[0] != n:
            raise ValueError(f"positions has {p.shape[0]} rows, normals {n}")
        if n >= 2:
            tangent = np.gradient(p, axis=0)
        else:
            tangent = np.broadcast_to(ref, (n, 3)).copy()
        x, good = _project_unit(tangent, z)
    elif mode == "fixed":
        x, good = _project_unit(np.broadcast_to(ref, (n, 3)).copy(), z)
    else:
        raise ValueError(f"unknown roll mode {mode!r}; use 'path' or 'fixed'")
    if not good.all():
        fallback, fgood = _project_unit(np.broadcast_to(ref, (n, 3)).copy(), z)
        alt, agood = _project_unit(np.broadcast_to(np.array([0.0, 1.0, 0.0]), (n, 3)).copy(), z)
        fallback[~fgood] = alt[~fgood]
        if good.any():
            # Carry the nearest good heading over the degenerate rows (continuity of the roll).
            idx = np.arange(n)
            good_idx = idx[good]
            nearest = good_idx[np.clip(np.searchsorted(good_idx, idx), 0, len(good_idx) - 1)]
            x_c, c_good = _project_unit(x[nearest], z)
            x = np.where(c_good[:, None], x_c, fallback)
        else:
            x = fallback
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)
