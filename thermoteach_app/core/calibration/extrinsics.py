"""Extrinsics of a camera relative to a reference camera (the 3D sensor), intrinsics fixed.

Choice: ``cv2.stereoCalibrate`` with ``CALIB_FIX_INTRINSIC`` between the 3D sensor's camera
(whose model comes with the sensor and defines the ``"sensor"`` frame of the depth data) and
the RGB or thermal camera. It estimates one ``T_cam_ref`` from all views jointly, minimizing
the reprojection error in both images; it works across resolutions (1280 x 1024 and 320 x 256).
PnP against the 3D sensor's board corners would put the 3D sensor's depth noise into every
view's pose separately; we use the per-view PnP poses only to report the consistency of the
views with the joint result.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.intrinsics import CalibrationError
from thermoteach_app.core.geometry import CameraModel, Transform


@dataclass
class ExtrinsicsResult:
    """Pose of camera ``cam`` in the reference camera's frame.

    Attributes
    ----------
    T_ref_cam:
        ``T_<ref>_<cam>``, e.g. ``T_sensor_thermal``.
    rms_px:
        stereoCalibrate's RMS reprojection error over both images (pixels).
    n_views:
        Views seen by both cameras.
    consistency_mm, consistency_deg:
        RMS deviation of the per-view (PnP) relative poses from ``T_ref_cam``: translation in
        mm, rotation in degrees.
    baseline_m:
        Distance between the two optical centres (m).
    """

    T_ref_cam: Transform
    rms_px: float
    n_views: int
    consistency_mm: float
    consistency_deg: float

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.T_ref_cam.translation))


def solve_board_pose(corners: NDArray[np.float64], board: ChessboardModel, camera: CameraModel) -> Transform:
    """Board pose ``T_<camera>_board`` from its corners (N, 2) px by PnP (iterative LM)."""
    import cv2

    obj = board.object_points()
    ok, rv, tv = cv2.solvePnP(
        obj, np.asarray(corners, np.float64).reshape(-1, 1, 2), camera.K, camera.dist_array[:5]
    )
    if not ok:
        raise CalibrationError(f"camera {camera.name}: PnP failed for a board view")
    return Transform.from_rotvec(rv.ravel(), tv.ravel(), "board", camera.name)


def rotation_angle_deg(a: Transform, b: Transform) -> float:
    """Angle (degrees) of the rotation between two transforms of the same frames."""
    return float(np.degrees(Rotation.from_matrix(a.rotation.T @ b.rotation).magnitude()))


def calibrate_extrinsics(
    corners_ref: Mapping[str, NDArray[np.float64]],
    corners_cam: Mapping[str, NDArray[np.float64]],
    board: ChessboardModel,
    camera_ref: CameraModel,
    camera: CameraModel,
) -> ExtrinsicsResult:
    """Estimate ``T_<ref>_<cam>`` from the views both cameras saw (view id -> corners (N, 2) px)."""
    import cv2

    if not board.orientation_unique:
        raise CalibrationError(
            f"board {board.cols}x{board.rows}: pairing views between cameras needs a board whose "
            "cols + rows is odd (its corner order is otherwise ambiguous)"
        )
    ids = [v for v in corners_ref if v in corners_cam]
    if len(ids) < 3:
        raise CalibrationError(
            f"{camera_ref.name}-{camera.name}: {len(ids)} views seen by both, need at least 3"
        )
    obj = board.object_points().astype(np.float32)
    p1 = [np.asarray(corners_ref[v], np.float32).reshape(-1, 1, 2) for v in ids]
    p2 = [np.asarray(corners_cam[v], np.float32).reshape(-1, 1, 2) for v in ids]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    out = cv2.stereoCalibrate(
        [obj] * len(ids),
        p1,
        p2,
        camera_ref.K,
        camera_ref.dist_array[:5],
        camera.K,
        camera.dist_array[:5],
        (camera_ref.width, camera_ref.height),
        flags=cv2.CALIB_FIX_INTRINSIC,
        criteria=crit,
    )
    rms, r, t = float(out[0]), out[5], out[6]
    t_cam_ref = Transform.from_rt(r, np.asarray(t).ravel(), camera_ref.name, camera.name)
    t_ref_cam = t_cam_ref.inverse()
    dt, da = [], []
    for v in ids:
        pose_ref = solve_board_pose(corners_ref[v], board, camera_ref)
        pose_cam = solve_board_pose(corners_cam[v], board, camera)
        est = pose_ref @ pose_cam.inverse()
        dt.append(np.linalg.norm(est.translation - t_ref_cam.translation))
        da.append(rotation_angle_deg(est, t_ref_cam))
    cons_mm = float(np.sqrt(np.mean(np.square(dt)))) * 1000.0
    cons_deg = float(np.sqrt(np.mean(np.square(da))))
    return ExtrinsicsResult(t_ref_cam, rms, len(ids), cons_mm, cons_deg)


@dataclass
class RefinedPair:
    """Joint refinement of a camera's intrinsics and its pose relative to a fixed reference camera.

    Attributes
    ----------
    camera:
        Refined intrinsics of the camera.
    T_ref_cam:
        Refined pose of the camera in the reference frame.
    rms_ref_px, rms_cam_px:
        RMS reprojection error in the reference camera and in the camera (pixels).
    T_ref_board:
        View id -> refined board pose in the reference frame.
    """

    camera: CameraModel
    T_ref_cam: Transform
    rms_ref_px: float
    rms_cam_px: float
    T_ref_board: dict[str, Transform]


def _project_many(pts_board: NDArray, rv: NDArray, tv: NDArray, k: NDArray, dist: NDArray) -> NDArray:
    """Project board points (M, 3) under V poses (rotvecs (V, 3), translations (V, 3)) -> (V, M, 2)."""
    from thermoteach_app.core.geometry import project_points

    r = Rotation.from_rotvec(rv).as_matrix()
    cam = np.einsum("vij,mj->vmi", r, pts_board) + tv[:, None, :]
    uv, _ = project_points(cam.reshape(-1, 3), k, dist)
    return uv.reshape(len(rv), -1, 2)


def refine_pair(
    corners_ref: Mapping[str, NDArray[np.float64]],
    corners_cam: Mapping[str, NDArray[np.float64]],
    board: ChessboardModel,
    camera_ref: CameraModel,
    camera: CameraModel,
    T_ref_cam: Transform,  # noqa: N803
    fix_k3: bool = False,
    corners_cam_only: Mapping[str, NDArray[np.float64]] | None = None,
    fix_intrinsics: bool = False,
) -> RefinedPair:
    """Bundle adjustment of ``camera``'s intrinsics, ``T_ref_cam`` and the board poses; ``camera_ref`` fixed.

    ``corners_cam_only`` (view id -> (N, 2) px) are views the reference camera did not see
    (the board in a corner of a wider camera's image): each adds a free board pose in the
    camera's frame, so that they keep constraining the distortion where the shared views
    cannot reach. They do not enter ``rms_cam_px`` or ``T_ref_board``.

    Why: intrinsics from a camera's own views leave its principal point uncertain by 1 to 3 px
    (320 x 256 thermal, 20 to 30 views, 0.05 px corners), which stereo calibration with fixed
    intrinsics turns into 0.1 to 0.25 degrees of rotation and 1 to 2 mm of translation. Views
    seen by both cameras tie each board pose to the fixed reference camera (the 3D sensor's
    factory model), which pins those intrinsics down. ``fix_k3`` keeps k3 at its start value;
    ``fix_intrinsics`` keeps all of ``camera``'s intrinsics (loaded from an earlier calibration,
    with only a few views here: the extrinsics and the board poses are refined alone).
    """
    ids = [v for v in corners_ref if v in corners_cam]
    if len(ids) < 3:
        raise CalibrationError(
            f"{camera_ref.name}-{camera.name}: {len(ids)} views seen by both, need at least 3"
        )
    obj = board.object_points()
    obs_ref = np.stack([np.asarray(corners_ref[v], float) for v in ids])
    obs_cam = np.stack([np.asarray(corners_cam[v], float) for v in ids])
    poses0 = [solve_board_pose(corners_ref[v], board, camera_ref) for v in ids]
    t_cam_ref0 = T_ref_cam.inverse()
    nv = len(ids)
    only = [v for v in (corners_cam_only or {}) if v not in ids]
    assert corners_cam_only is not None or not only
    obs_only = np.stack([np.asarray(corners_cam_only[v], float) for v in only]) if only else None
    poses_only = [solve_board_pose(corners_cam_only[v], board, camera) for v in only] if only else []
    x0 = np.concatenate(
        [
            [camera.fx, camera.fy, camera.cx, camera.cy],
            camera.dist_array[:5],
            Rotation.from_matrix(t_cam_ref0.rotation).as_rotvec(),
            t_cam_ref0.translation,
            np.concatenate(
                [
                    np.r_[Rotation.from_matrix(p.rotation).as_rotvec(), p.translation]
                    for p in poses0 + poses_only
                ]
            ),
        ]
    )
    k_ref, d_ref = camera_ref.K, camera_ref.dist_array

    def unpack(x: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        k = np.array([[x[0], 0.0, x[2]], [0.0, x[1], x[3]], [0.0, 0.0, 1.0]])
        pv = x[15:].reshape(nv + len(only), 6)
        return k, x[4:9], x[9:12], x[12:15], pv

    def resid(x: NDArray) -> NDArray:
        k, d, rc, tc, pv = unpack(x)
        if fix_k3:
            d = np.r_[d[:4], camera.dist_array[4]]
        pv, po = pv[:nv], pv[nv:]
        r_ref = _project_many(obj, pv[:, :3], pv[:, 3:], k_ref, d_ref) - obs_ref
        rcm = Rotation.from_rotvec(rc)
        rv = (rcm * Rotation.from_rotvec(pv[:, :3])).as_rotvec()
        tv = rcm.apply(pv[:, 3:]) + tc
        r_cam = _project_many(obj, rv, tv, k, d) - obs_cam
        parts = [r_ref.ravel(), r_cam.ravel()]
        if obs_only is not None:
            parts.append((_project_many(obj, po[:, :3], po[:, 3:], k, d) - obs_only).ravel())
        return np.concatenate(parts)

    if fix_intrinsics:
        head = x0[:9]
        sol = least_squares(lambda xf: resid(np.r_[head, xf]), x0[9:], method="lm", x_scale="jac")
        x_sol = np.r_[head, sol.x]
    else:
        x_sol = least_squares(resid, x0, method="lm", x_scale="jac").x
    k, d, rc, tc, pv = unpack(x_sol)
    if fix_k3:
        d = np.r_[d[:4], camera.dist_array[4]]
    r = resid(x_sol)
    n_ref = nv * obj.shape[0] * 2
    rms_ref = float(np.sqrt(np.mean(r[:n_ref].reshape(-1, 2) ** 2) * 2))
    rms_cam = float(np.sqrt(np.mean(r[n_ref : 2 * n_ref].reshape(-1, 2) ** 2) * 2))
    cam = (
        camera
        if fix_intrinsics
        else CameraModel(
            camera.width, camera.height, k[0, 0], k[1, 1], k[0, 2], k[1, 2], tuple(d), camera.name
        )
    )
    t_cam_ref = Transform.from_rotvec(rc, tc, camera_ref.name, camera.name)
    boards = {
        v: Transform.from_rotvec(p[:3], p[3:], "board", camera_ref.name)
        for v, p in zip(ids, pv[:nv], strict=True)
    }
    return RefinedPair(cam, t_cam_ref.inverse(), rms_ref, rms_cam, boards)
