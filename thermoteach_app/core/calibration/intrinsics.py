"""Intrinsic calibration of one camera, outlier-view rejection and the coverage of the views."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.errors import ThermoTeachError


class CalibrationError(ThermoTeachError):
    """A calibration step that cannot run on the views given (too few, degenerate)."""


@dataclass(frozen=True)
class IntrinsicsConfig:
    """How intrinsics are estimated and views rejected.

    Attributes
    ----------
    min_views:
        Fewest views a calibration runs on. Default 4: the 5-parameter distortion model and
        the focal lengths need several tilted views to separate.
    outlier_factor, outlier_floor_px:
        A view is rejected when its RMS exceeds ``outlier_factor`` times the median of all
        views and also ``outlier_floor_px``. Defaults 3 and 0.5 px: a good view is 0.1 to
        0.3 px (method notes), a moved or mis-detected one several px.
    max_rejected_frac:
        At most this share of the views is rejected. Default 0.3: beyond that the capture,
        not single views, is at fault.
    working_distance_m:
        Distance at which pixel errors are converted to millimetres. Default 1.0 m (the
        object's distance in the paper's cell).
    tilt_target_deg:
        Coverage asks for views tilted at least this far each way. Default 20 degrees.
    fix_k3:
        Keep the sixth-order radial term at 0. Default False (OpenCV's plain 5-parameter
        model, which the real-photograph reference uses); the rig session switches it on: on
        lenses under about 60 degrees k3 is barely observable and trades against the focal
        length (simulated 24 degree thermal camera: k3 came out 8 to 12 instead of 0).
    """

    min_views: int = 4
    outlier_factor: float = 3.0
    outlier_floor_px: float = 0.5
    max_rejected_frac: float = 0.3
    working_distance_m: float = 1.0
    tilt_target_deg: float = 20.0
    fix_k3: bool = False


@dataclass
class Coverage:
    """How much of the image and of the tilt range the views span.

    Attributes
    ----------
    area_fraction:
        Share of the image inside at least one view's board (0..1).
    cells:
        (3, 3) bool, image split in thirds (row 0 = top): cell reached by the boards.
    tilt_lr_deg, tilt_ud_deg:
        (min, max) of the board normal's angle to the optical axis: positive ``tilt_lr`` when
        the board faces the camera's right side (x), positive ``tilt_ud`` when it faces down (y).
    hint:
        What the next view should do.
    """

    area_fraction: float
    cells: NDArray[np.bool_]
    tilt_lr_deg: tuple[float, float]
    tilt_ud_deg: tuple[float, float]
    hint: str


@dataclass
class IntrinsicsResult:
    """One camera's calibration.

    Attributes
    ----------
    camera:
        The calibrated model (OpenCV 5-parameter distortion).
    rms_px:
        Overall RMS reprojection error of the kept views (pixels).
    rms_mm:
        The same at the working distance, in millimetres on the object.
    per_view_rms_px:
        View id -> RMS of every view, kept or rejected, under the final model.
    rejected:
        View id -> reason, for the views left out.
    poses:
        View id -> board pose ``T_<camera>_board`` of the kept views.
    coverage:
        Coverage of the kept views and the hint for the next one.
    corners:
        View id -> (N, 2) corners px of the kept views (for
        :func:`~thermoteach_app.core.calibration.uncertainty.model_error_map`).
    """

    camera: CameraModel
    rms_px: float
    rms_mm: float
    per_view_rms_px: dict[str, float]
    rejected: dict[str, str]
    poses: dict[str, Transform] = field(default_factory=dict)
    coverage: Coverage | None = None
    corners: dict[str, NDArray[np.float64]] = field(default_factory=dict)


_CELL_NAMES = [
    ["top left corner", "top edge", "top right corner"],
    ["left edge", "centre", "right edge"],
    ["bottom left corner", "bottom edge", "bottom right corner"],
]


def _tilts(poses: list[Transform]) -> NDArray[np.float64]:
    out = []
    for p in poses:
        n = -p.rotation[:, 2]  # board normal towards the camera
        out.append([np.degrees(np.arctan2(n[0], -n[2])), np.degrees(np.arctan2(n[1], -n[2]))])
    return np.array(out).reshape(-1, 2)


def coverage(
    corners: list[NDArray[np.float64]],
    poses: list[Transform],
    image_size: tuple[int, int],
    tilt_target_deg: float = 20.0,
) -> Coverage:
    """Coverage of views: board corners (N, 2) px per view, their poses ``T_cam_board``, image (w, h)."""
    import cv2

    w, h = image_size
    scale = 8
    mask = np.zeros((max(1, h // scale), max(1, w // scale)), np.uint8)
    for c in corners:
        hull = cv2.convexHull((np.asarray(c) / scale).astype(np.float32))
        cv2.fillConvexPoly(mask, np.round(hull.reshape(-1, 2)).astype(np.int32), 1)
    mh, mw = mask.shape
    cells = np.zeros((3, 3), bool)
    cell_frac = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            sub = mask[i * mh // 3 : (i + 1) * mh // 3, j * mw // 3 : (j + 1) * mw // 3]
            cell_frac[i, j] = sub.mean() if sub.size else 0.0
            cells[i, j] = cell_frac[i, j] >= 0.3
    tilts = _tilts(poses)
    lr = (float(tilts[:, 0].min()), float(tilts[:, 0].max())) if len(tilts) else (0.0, 0.0)
    ud = (float(tilts[:, 1].min()), float(tilts[:, 1].max())) if len(tilts) else (0.0, 0.0)
    if not cells.all():
        i, j = np.unravel_index(np.argmin(np.where(cells, np.inf, cell_frac)), cells.shape)
        hint = f"cover the {_CELL_NAMES[i][j]} of the image"
    elif lr[0] > -tilt_target_deg:
        hint = f"tilt the board left (to face the camera's left side by {tilt_target_deg:.0f} degrees)"
    elif lr[1] < tilt_target_deg:
        hint = f"tilt the board right (to face the camera's right side by {tilt_target_deg:.0f} degrees)"
    elif ud[0] > -tilt_target_deg:
        hint = f"tilt the board up (top edge away from the camera) by {tilt_target_deg:.0f} degrees"
    elif ud[1] < tilt_target_deg:
        hint = f"tilt the board down (bottom edge away from the camera) by {tilt_target_deg:.0f} degrees"
    else:
        hint = "coverage is good: more views only to replace rejected ones"
    return Coverage(float(mask.mean()), cells, lr, ud, hint)


def _per_view_rms(obj, img_pts, rvecs, tvecs, K, dist) -> list[float]:  # noqa: N803
    import cv2

    out = []
    for ip, rv, tv in zip(img_pts, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(obj, rv, tv, K, dist)
        out.append(float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - ip.reshape(-1, 2)) ** 2, axis=1)))))
    return out


def _pose(rvec: NDArray, tvec: NDArray, cam: str) -> Transform:
    return Transform.from_rotvec(np.asarray(rvec).ravel(), np.asarray(tvec).ravel(), "board", cam)


def calibrate_intrinsics(
    corners: Mapping[str, NDArray[np.float64]],
    board: ChessboardModel,
    image_size: tuple[int, int],
    name: str = "camera",
    cfg: IntrinsicsConfig | None = None,
) -> IntrinsicsResult:
    """Calibrate a camera from detected corners.

    Parameters
    ----------
    corners:
        View id -> (cols * rows, 2) pixel coordinates in board order.
    board:
        The board the corners belong to.
    image_size:
        (width, height) in pixels.
    name:
        Frame name of the camera (``"rgb"``, ``"thermal"``).
    """
    import cv2

    cfg = cfg or IntrinsicsConfig()
    obj = board.object_points().astype(np.float32)
    ids = list(corners)
    for vid in ids:
        c = np.asarray(corners[vid])
        if c.shape != (board.n_corners, 2):
            raise CalibrationError(f"view {vid}: corners must be ({board.n_corners}, 2), got {c.shape}")
    if len(ids) < cfg.min_views:
        raise CalibrationError(f"camera {name}: {len(ids)} usable views, need at least {cfg.min_views}")
    pts = {v: np.asarray(corners[v], np.float32).reshape(-1, 1, 2) for v in ids}
    kept, rejected = list(ids), {}
    max_reject = int(cfg.max_rejected_frac * len(ids))
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)
    flags = cv2.CALIB_FIX_K3 if cfg.fix_k3 else 0
    while True:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(  # noqa: N806
            [obj] * len(kept), [pts[v] for v in kept], image_size, None, None, flags=flags, criteria=crit
        )
        errs = _per_view_rms(obj, [pts[v] for v in kept], rvecs, tvecs, K, dist)
        med = float(np.median(errs))
        worst = int(np.argmax(errs))
        limit = max(cfg.outlier_factor * med, cfg.outlier_floor_px)
        if errs[worst] <= limit or len(rejected) >= max_reject or len(kept) <= cfg.min_views:
            break
        vid = kept.pop(worst)
        rejected[vid] = (
            f"reprojection error {errs[worst]:.2f} px is above {limit:.2f} px "
            f"({cfg.outlier_factor:g} x the median {med:.2f} px): board moved, blurred or mis-detected"
        )
    d = np.asarray(dist, float).ravel()[:5]
    cam = CameraModel(
        int(image_size[0]), int(image_size[1]), K[0, 0], K[1, 1], K[0, 2], K[1, 2], tuple(d), name
    )
    per_view = dict(zip(kept, errs, strict=True))
    for vid in rejected:
        ok, rv, tv = cv2.solvePnP(obj, pts[vid], K, dist)
        per_view[vid] = _per_view_rms(obj, [pts[vid]], [rv], [tv], K, dist)[0] if ok else float("nan")
    poses = {v: _pose(rv, tv, name) for v, rv, tv in zip(kept, rvecs, tvecs, strict=True)}
    cov = coverage(
        [np.asarray(corners[v]) for v in kept], list(poses.values()), image_size, cfg.tilt_target_deg
    )
    rms_mm = float(rms) * cfg.working_distance_m / float(np.sqrt(K[0, 0] * K[1, 1])) * 1000.0
    kept_corners = {v: np.asarray(corners[v], np.float64) for v in kept}
    return IntrinsicsResult(cam, float(rms), rms_mm, per_view, rejected, poses, cov, kept_corners)
