"""Typed building blocks of the fusion: back-projection, projection, z-buffer, visibility, sampling.

Units and frames: metres; the depth camera's optical frame is ``"sensor"``; pixel coordinates
follow OpenCV (origin at the centre of the top-left pixel). A point lies inside an image of
size (h, w) when ``-0.5 <= u < w - 0.5`` and ``-0.5 <= v < h - 0.5`` (it falls on a pixel).
"""

from __future__ import annotations

import math
from functools import lru_cache
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.fusion.config import PixelBox, Region
from thermoteach_app.core.geometry import CameraModel, Transform

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]


def _kernels() -> ModuleType:
    # numba is imported on first use only: it costs about half a second at start-up.
    from thermoteach_app.core.fusion import kernels

    return kernels


@lru_cache(maxsize=8)
def camera_rays(camera: CameraModel) -> F32:
    """Unit-depth rays (H*W, 3) float32 through every pixel of ``camera``, distortion removed, cached.

    float32 halves the memory traffic per frame; its rounding (6e-8 relative) is 0.06 um at 1 m.
    """
    rays = camera.pixel_rays().reshape(-1, 3).astype(np.float32)
    rays.setflags(write=False)
    return rays


def region_box(region: Region | None, shape: tuple[int, int]) -> tuple[PixelBox, NDArray[np.bool_] | None]:
    """The bounding box of a region of an (H, W) depth image and its mask (None for a box region).

    Raises
    ------
    ValueError
        A mask of the wrong shape or dtype, or a box that is empty or leaves the image.
    """
    h, w = shape
    if region is None:
        return PixelBox(0, h, 0, w), None
    if isinstance(region, PixelBox):
        r0, r1, c0, c1 = (int(x) for x in region)
        if not (0 <= r0 < r1 <= h and 0 <= c0 < c1 <= w):
            raise ValueError(f"region box {tuple(region)} is empty or outside the {h}x{w} depth image")
        return PixelBox(r0, r1, c0, c1), None
    mask = np.ascontiguousarray(region)
    if mask.dtype != np.bool_ or mask.shape != (h, w):
        raise ValueError(
            f"region must be a PixelBox or a ({h}, {w}) bool mask of the depth image, got {mask.shape} {mask.dtype}"
        )
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return PixelBox(0, 0, 0, 0), mask
    return PixelBox(int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1), mask


def grow_box(box: PixelBox, margin: int, shape: tuple[int, int]) -> PixelBox:
    """``box`` grown by ``margin`` pixels on every side, clipped to an (H, W) image."""
    h, w = shape
    return PixelBox(
        max(0, box.row0 - margin),
        min(h, box.row1 + margin),
        max(0, box.col0 - margin),
        min(w, box.col1 + margin),
    )


def backproject_region(
    depth_m: NDArray[np.floating],
    depth_camera: CameraModel,
    box: PixelBox,
    inner: PixelBox | None = None,
    mask: NDArray[np.bool_] | None = None,
) -> tuple[F64, NDArray[np.int64], F32, int]:
    """Back-project the valid depth pixels of ``box``, the region's (``inner`` and ``mask``) first.

    Returns
    -------
    xyz:
        (M, 3) float64 points in the ``"sensor"`` frame, metres.
    pixel_index:
        (M,) int64 flat index ``row * W + col`` of each point's depth pixel.
    depth_slope_rel:
        (M,) float32 depth change per depth pixel at each point divided by its depth (1/px),
        from its valid grid neighbours: per axis the smaller one-sided difference, so a depth
        edge on one side of the point does not count.
    n_region:
        Points ``[0, n_region)`` lie in ``inner`` (default: the whole box) and in ``mask`` if
        given, in row-major pixel order; the others follow (occluder candidates).
    """
    shape = (depth_camera.height, depth_camera.width)
    if depth_m.shape != shape:
        raise ValueError(f"depth_m shape {depth_m.shape} != depth camera {depth_camera.name} size {shape}")
    depth = np.ascontiguousarray(depth_m, dtype=np.float32)
    inner = box if inner is None else inner
    use_mask = mask is not None
    m = mask if mask is not None else np.zeros((1, 1), np.bool_)
    inner_arr = np.array(inner, dtype=np.int64)
    xyz, pix, slope, n_in = _kernels().backproject(
        depth, camera_rays(depth_camera), *box, inner_arr, m, use_mask
    )
    return xyz, pix, slope, int(n_in)


def depth_to_points_sensor(
    depth_m: NDArray[np.floating], depth_camera: CameraModel, region: Region | None = None
) -> tuple[F64, NDArray[np.int64]]:
    """Back-project a z-depth image (H, W) in metres to points in the ``"sensor"`` frame.

    Pixels with NaN, infinite or non-positive depth give no point.

    Returns
    -------
    xyz:
        (N, 3) float64 points, metres, sensor frame, in row-major pixel order.
    pixel_index:
        (N,) int64 flat depth-pixel index ``row * W + col`` of each point.
    """
    box, mask = region_box(region, (depth_camera.height, depth_camera.width))
    if box.row1 <= box.row0:
        return np.empty((0, 3)), np.empty(0, np.int64)
    xyz, pix, _, n_in = backproject_region(depth_m, depth_camera, box, None, mask)
    return xyz[:n_in], pix[:n_in]


def project_to_camera(points_src: ArrayLike, T_cam_src: Transform, camera: CameraModel) -> tuple[F64, F64]:  # noqa: N803
    """Transform (N, 3) points into ``camera``'s optical frame and project them with its distortion.

    The same model as :func:`thermoteach_app.core.geometry.project_points` (OpenCV's), in one
    compiled pass without temporaries.

    Returns
    -------
    uv:
        (N, 2) float64 pixel coordinates; NaN where the point is not in front of the camera.
    z:
        (N,) float64 depth of each point along the camera's optical axis, metres.
    """
    pts = np.ascontiguousarray(points_src, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    uv = np.empty((pts.shape[0], 2))
    z = np.empty(pts.shape[0])
    project_into(pts, T_cam_src, camera, uv, z)
    return uv, z


def project_into(
    points_src: F64,
    T_cam_src: Transform,  # noqa: N803
    camera: CameraModel,
    uv: NDArray[np.floating],
    z: NDArray[np.floating],
) -> None:
    """:func:`project_to_camera` writing into preallocated ``uv`` (N, 2) and ``z`` (N,) (float32 or float64)."""
    _kernels().project(points_src, camera_params(T_cam_src, camera), uv, z)


def camera_params(T_cam_src: Transform, camera: CameraModel) -> tuple[float, ...]:  # noqa: N803
    """The 26 numbers the compiled projection takes: rotation, translation, intrinsics, distortion, flags."""
    if T_cam_src.dst != camera.name:
        raise ValueError(f"transform {T_cam_src.name} does not map into camera frame {camera.name!r}")
    d = camera.dist_array
    distorted = float(np.any(d != 0.0))
    rational = float(np.any(d[5:] != 0.0))
    c = camera
    values = [
        *T_cam_src.rotation.ravel(),
        *T_cam_src.translation,
        c.fx,
        c.fy,
        c.cx,
        c.cy,
        *d,
        distorted,
        rational,
    ]
    return tuple(float(x) for x in values)


def auto_splat_radius(camera: CameraModel, depth_camera: CameraModel, oblique_factor: float = 1.5) -> int:
    """Radius (camera pixels) of the z-buffer's minimum filter that closes the gaps between points.

    Neighbouring depth points fall about ``s = oblique_factor * f_camera / f_depth`` camera
    pixels apart (cameras at about the same distance from the object). A pixel then has a
    splatted point within ``s / 2`` of its centre, so a filter of radius ``ceil(s / 2 - 0.5)``
    finds every surface that covers it. At least 1, so that sub-pixel rounding leaves no hole.
    """
    ratio = max(camera.fx / depth_camera.fx, camera.fy / depth_camera.fy)
    return max(1, math.ceil(0.5 * oblique_factor * ratio - 0.5))


def min_depth_image(uv: ArrayLike, z: ArrayLike, camera: CameraModel, splat_radius_px: int) -> F32:
    """Z-buffer (h, w) float32: the minimum point depth (m) per pixel, minimum-filtered.

    ``uv`` (N, 2) pixel coordinates and ``z`` (N,) camera depths in metres of the points (as
    returned by :func:`project_to_camera`). Each point is splatted into the pixel it falls on;
    the (2 r + 1)^2 minimum filter then spreads every surface over the gaps between its points.
    Pixels no point reaches are +inf.
    """
    # float32 like the fusion's own path, so that the compiled loops exist once.
    uv32 = np.ascontiguousarray(uv, dtype=np.float32)
    z32 = np.ascontiguousarray(z, dtype=np.float32)
    if uv32.shape != (z32.shape[0], 2):
        raise ValueError(f"uv must be ({z32.shape[0]}, 2), got {uv32.shape}")
    k = _kernels()
    zbuf = np.full((camera.height, camera.width), np.inf, np.float32)
    bbox = k.splat_min(uv32, z32, zbuf)
    if splat_radius_px <= 0:
        return zbuf
    out = np.full_like(zbuf, np.inf)
    k.min_filter_into(zbuf, int(splat_radius_px), *bbox, out)
    return out


def visible_mask_zbuffer(
    points_cam: ArrayLike,
    camera: CameraModel,
    tolerance_m: float,
    *,
    relative_tolerance: float = 0.0,
    splat_radius_px: int = 1,
) -> NDArray[np.bool_]:
    """Which of a camera's points it sees: inside its image and not hidden by a nearer point.

    Parameters
    ----------
    points_cam:
        (N, 3) points in ``camera``'s optical frame, metres. They are also the occluders.
    camera:
        The camera (intrinsics and distortion).
    tolerance_m, relative_tolerance:
        A point is visible when its depth is at most the z-buffer's depth at its pixel plus
        ``max(tolerance_m, relative_tolerance * z)``.
    splat_radius_px:
        Radius of the z-buffer's minimum filter (see :func:`min_depth_image`).

    Returns
    -------
    (N,) bool.
    """
    pts = np.ascontiguousarray(points_cam, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points_cam must have shape (N, 3), got {pts.shape}")
    n = pts.shape[0]
    uv = np.empty((n, 2), np.float32)
    z = np.empty(n, np.float32)
    project_into(pts, Transform.identity(camera.name, camera.name), camera, uv, z)
    zbuf = min_depth_image(uv, z, camera, splat_radius_px)
    values = np.empty(n, np.float32)
    valid = np.empty(n, np.bool_)
    dummy = np.zeros((camera.height, camera.width), np.float32)
    slope = np.zeros(n, np.float32)
    tol, rel = float(tolerance_m), float(relative_tolerance)
    _kernels().sample_scalar(uv, z, n, zbuf, True, tol, rel, slope, 0.0, 0.0, dummy, values, valid)
    return valid


def sample_bilinear(image: NDArray[np.generic], uv: ArrayLike) -> F64:
    """Bilinear interpolation of an (h, w) or (h, w, C) image at (N, 2) pixel coordinates.

    Within half a pixel of the border the edge pixels are repeated. Points outside the image
    (see the module docstring) and points next to a NaN pixel give NaN.

    Returns
    -------
    (N,) or (N, C) float64.
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3):
        raise ValueError(f"image must be (h, w) or (h, w, C), got {img.shape}")
    img3 = img[..., None] if img.ndim == 2 else img
    img3 = np.ascontiguousarray(img3, dtype=np.float64)  # one compiled variant for every dtype
    pts = np.ascontiguousarray(uv, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"uv must have shape (N, 2), got {pts.shape}")
    n = pts.shape[0]
    values = np.empty((n, img3.shape[2]))
    valid = np.empty(n, np.bool_)
    zero = np.zeros(n)
    zbuf = np.zeros((1, 1), np.float32)
    slope = np.zeros(n, np.float32)
    k = _kernels()
    k.sample_generic(pts, zero, n, zbuf, False, 0.0, 0.0, slope, 0.0, 0.0, img3, values, valid)
    return values[:, 0] if img.ndim == 2 else values
