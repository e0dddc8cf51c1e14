"""The board in the 3D sensor's data: its inner corners in 3D, sensor frame.

The corners are found in the 3D sensor's intensity image (same pixels as the depth image),
then each corner's ray is intersected with a plane fitted to the board's depth points. The
plane fit averages thousands of depth samples, so the corners are far more precise than a
depth lookup at the corner pixel (where the sensor's noise and mixed pixels sit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.detect import NOT_FOUND, Detection, DetectionConfig, detect_rgb
from thermoteach_app.core.geometry import CameraModel, Transform, undistort_pixels

FEW_DEPTH = "few_depth"


@dataclass
class Board3D:
    """The board measured by the 3D sensor.

    Attributes
    ----------
    detection:
        The corner detection in the intensity image.
    corners_sensor:
        (cols * rows, 3) float64 corners in the sensor frame (m), board order; None on failure.
    T_sensor_board:
        Board pose fitted to those corners (Kabsch), or None.
    plane_rms_m:
        RMS distance of the depth points from the fitted plane (m).
    fit_rms_m:
        RMS distance between the corners and the fitted board model (m).
    reason:
        Why it failed ("" when found).
    """

    detection: Detection
    corners_sensor: NDArray[np.float64] | None
    T_sensor_board: Transform | None
    plane_rms_m: float
    fit_rms_m: float
    reason: str = ""

    @property
    def found(self) -> bool:
        return self.corners_sensor is not None


def fit_plane(points: NDArray[np.float64], n_iter: int = 2) -> tuple[NDArray[np.float64], float, float]:
    """Least-squares plane through (N, 3) points, refitted after dropping 3-sigma outliers.

    Returns the unit normal (3,) (pointing away from the origin side: ``n . p = d`` with
    ``d > 0``), the offset ``d`` (m) and the RMS residual (m).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
        raise ValueError(f"plane fit needs (N >= 3, 3) points, got {pts.shape}")
    keep = np.ones(len(pts), bool)
    for _ in range(n_iter + 1):
        c = pts[keep].mean(axis=0)
        _, _, vt = np.linalg.svd(pts[keep] - c, full_matrices=False)
        n = vt[2]
        res = (pts - c) @ n
        rms = float(np.sqrt(np.mean(res[keep] ** 2)))
        keep = np.abs(res) <= 3.0 * max(rms, 1e-12)
    d = float(n @ c)
    if d < 0:
        n, d = -n, -d
    return n, d, rms


def kabsch(
    src: NDArray[np.float64], dst: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation R (3, 3) and translation t (3,) minimizing ``sum |R src_i + t - dst_i|^2`` (Umeyama, no scale)."""
    a, b = np.asarray(src, float), np.asarray(dst, float)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 3:
        raise ValueError(f"rigid fit needs two (N >= 3, 3) point sets, got {a.shape} and {b.shape}")
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    u, s, vt = np.linalg.svd(h)
    if s[1] < 1e-12 * max(s[0], 1e-300):
        raise ValueError("rigid fit: the points are collinear, the rotation is not determined")
    sign = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, sign]) @ u.T
    return r, cb - r @ ca


def detect_board_3d(
    intensity: NDArray,
    depth_m: NDArray,
    camera: CameraModel,
    board: ChessboardModel,
    cfg: DetectionConfig | None = None,
    min_points: int = 200,
) -> Board3D:
    """Corners of the board in 3D from the 3D sensor's intensity (H, W) and depth (H, W) m images."""
    import cv2

    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.shape != (camera.height, camera.width):
        raise ValueError(
            f"depth image {depth.shape} does not match camera {camera.name} {camera.height}x{camera.width}"
        )
    det = detect_rgb(intensity, board, cfg)
    if not det.found:
        return Board3D(det, None, None, np.nan, np.nan, det.reason)
    assert det.corners is not None
    hull = cv2.convexHull(det.corners.astype(np.float32)).reshape(-1, 2)
    mask = np.zeros(depth.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(hull).astype(np.int32), 1)
    mask &= np.isfinite(depth).astype(np.uint8)
    vv, uu = np.nonzero(mask)
    if vv.size < min_points:
        reason = (
            f"only {vv.size} depth points on the board (need {min_points}): check the 3D sensor's exposure"
        )
        return Board3D(
            Detection(det.corners, FEW_DEPTH, reason, det.image_size), None, None, np.nan, np.nan, reason
        )
    step = max(1, vv.size // 20000)
    vv, uu = vv[::step], uu[::step]
    pix = np.stack([uu, vv], axis=1).astype(np.float64)
    pix_xy = undistort_pixels(pix, camera.K, camera.dist_array)
    pts = np.concatenate([pix_xy, np.ones((len(pix_xy), 1))], axis=1) * depth[vv, uu][:, None]
    n, d, plane_rms = fit_plane(pts)
    xy = undistort_pixels(det.corners, camera.K, camera.dist_array)
    rays = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    corners = rays * (d / (rays @ n))[:, None]
    r, t = kabsch(board.object_points(), corners)
    fit_rms = float(np.sqrt(np.mean(np.sum((board.object_points() @ r.T + t - corners) ** 2, axis=1))))
    return Board3D(det, corners, Transform.from_rt(r, t, "board", camera.name), plane_rms, fit_rms)


__all__ = ["Board3D", "FEW_DEPTH", "NOT_FOUND", "detect_board_3d", "fit_plane", "kabsch"]
