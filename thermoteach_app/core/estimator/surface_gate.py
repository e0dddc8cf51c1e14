"""Keep a region's analysis to points on the object's surface: the depth seen by the same pixel.

The candidate region of frame j (``candidates.py``) is the set of points seen at frame i that
no point of frame j's neighbourhood hid: it assumes that every object point of frame i lies on
the static surface. A hand point labelled object breaks that: it stands in front of the surface,
so no point of frame j lies near it and it passes as freshly uncovered surface, 30-33 C warm.
The classical segmentation does this where it loses the finger (its component cut from the
hand's at a depth hole, then dropped as a phantom) and where a depth edge leaves mixed pixels at
the hand's silhouette. On the stroke corpus such points, 4-7 mm in front of the plate, drew the
contact point 7-8 mm sideways (``arc-plate-20``: 8.5 mm with the classical labels, 1.4 mm with
the true ones).

The sensor and the object are static, so a depth pixel that saw the object's surface at frame j
sees the same spot at frame i unless something came in front of it. A point of frame i nearer to
the sensor than its own pixel's object point of frame j (by more than the tolerance) is not the
surface. A pixel that frame j did not see as object (hidden by the finger then: the spot the
region is about) cannot be tested and is kept. This needs no fit of the surface, so it holds on
any curvature and whatever share of the neighbourhood is mislabelled (a robust quadratic fit to
frame j's points broke down where a lost fingertip made a quarter of them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.estimator.fingertip import SurfacePatch, fit_surface_patch


@dataclass(frozen=True)
class PixelDepths:
    """The object points of a frame by depth pixel: sorted pixel indices and their ranges (m)."""

    pixels: NDArray[np.int64]
    ranges_m: NDArray[np.float64]

    @classmethod
    def of(cls, points: NDArray[np.floating], pixels: NDArray[np.integer]) -> PixelDepths:
        """From (N, 3) points (metres, sensor frame: the sensor at the origin) and their (N,) pixels."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        px = np.asarray(pixels, dtype=np.int64).reshape(-1)
        if len(px) != len(p):
            raise ValueError(f"{len(px)} pixels for {len(p)} points")
        order = np.argsort(px, kind="stable")
        return cls(px[order], np.linalg.norm(p[order], axis=1))


def in_front_of(
    points: NDArray[np.floating],
    pixels: NDArray[np.integer] | None,
    reference: PixelDepths | None,
    tolerance_m: float,
) -> NDArray[np.bool_]:
    """(N,) True where a point is nearer to the sensor than its pixel's reference point by > tolerance.

    Parameters
    ----------
    points:
        (N, 3) points of the current frame, metres, sensor frame.
    pixels:
        (N,) their depth-pixel indices, or None (nothing can be tested: all False).
    reference:
        The object points of an earlier frame by pixel (:class:`PixelDepths`), or None.
    tolerance_m:
        Depth noise allowance, metres (<= 0: all False).

    >>> ref = PixelDepths.of(np.array([[0.0, 0.0, 1.0], [0.0, 0.01, 1.0]]), np.array([7, 8]))
    >>> now = np.array([[0.0, 0.0, 0.995], [0.0, 0.01, 1.0005], [0.0, 0.02, 0.9]])
    >>> in_front_of(now, np.array([7, 8, 9]), ref, 0.0015).tolist()
    [True, False, False]
    """
    return depth_test(points, pixels, reference, tolerance_m)[0]


def depth_test(
    points: NDArray[np.floating],
    pixels: NDArray[np.integer] | None,
    reference: PixelDepths | None,
    tolerance_m: float,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(in front, tested): :func:`in_front_of`, and where the pixel was seen in the reference."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(p), dtype=bool)
    seen = np.zeros(len(p), dtype=bool)
    if pixels is None or reference is None or tolerance_m <= 0 or len(p) == 0 or len(reference.pixels) == 0:
        return out, seen
    px = np.asarray(pixels, dtype=np.int64).reshape(-1)
    k = np.clip(np.searchsorted(reference.pixels, px), 0, len(reference.pixels) - 1)
    seen = reference.pixels[k] == px
    out[seen] = np.linalg.norm(p[seen], axis=1) < reference.ranges_m[k[seen]] - tolerance_m
    return out, seen


def reference_surface(points: NDArray[np.floating], min_points: int = 20) -> SurfacePatch | None:
    """The surface around an anchor: a robust quadratic fitted to its frame's object points (N, 3).

    For the points :func:`depth_test` cannot test (their pixel hidden in the reference frame).
    The normal's sign is irrelevant here (only the distance from the surface is used).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) < min_points:
        return None
    return fit_surface_patch(p, np.zeros(3), min_points=min_points)


def off_surface(
    points: NDArray[np.floating], surface: SurfacePatch | None, tolerance_m: float
) -> NDArray[np.bool_]:
    """(N,) True where a point lies farther than the tolerance (or 3 fit RMS) from the surface patch."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if surface is None or tolerance_m <= 0 or len(p) == 0:
        return np.zeros(len(p), dtype=bool)
    return np.abs(surface.height(p)) > max(float(tolerance_m), 3.0 * float(surface.rms_m))
