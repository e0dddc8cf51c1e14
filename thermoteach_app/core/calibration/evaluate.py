"""An estimated rig against a known one (the simulator's truth): errors over the whole field of view.

The in-sample RMS of a calibration only says how well the model fits the views it was given;
where the views did not reach (the image corners), a wrong distortion model still fits them.
These functions measure what matters to fusion: where a 3D point at the working distance lands
in each camera's image under the estimated rig, against where it lands under the true one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.extrinsics import rotation_angle_deg
from thermoteach_app.core.frames import Rig
from thermoteach_app.core.geometry import CameraModel, Transform, undistort_pixels


@dataclass(frozen=True)
class FieldError:
    """Reprojection error of one camera over its whole image at one distance.

    Attributes
    ----------
    rms_px, max_px, p95_px:
        Over a grid of pixels covering the image edge to edge (pixels).
    corner_px:
        Largest error among the four image corners (pixels).
    """

    rms_px: float
    max_px: float
    p95_px: float
    corner_px: float


@dataclass(frozen=True)
class RigError:
    """An estimated rig against the true one.

    Attributes
    ----------
    field:
        Camera name (``"rgb"``, ``"thermal"``) -> :class:`FieldError` at the working distance,
        intrinsics and extrinsics together (points placed with the true rig in the 3D sensor's
        frame, projected with the estimated one).
    translation_mm, rotation_deg:
        Camera name -> error of ``T_sensor_<camera>``: translation in mm, rotation in degrees.
    robot_mm:
        RMS distance (mm) between the true and the estimated ``T_base_sensor`` applied to the
        points of the working volume (the field of view at the working distance); NaN if the
        estimate has no robot registration.
    """

    field: dict[str, FieldError]
    translation_mm: dict[str, float]
    rotation_deg: dict[str, float]
    robot_mm: float


def pixel_grid(camera: CameraModel, n_u: int = 17, n_v: int = 13) -> NDArray[np.float64]:
    """(n_u * n_v, 2) pixel centres spread edge to edge over ``camera``'s image (the corners included)."""
    u = np.linspace(0.0, camera.width - 1.0, n_u)
    v = np.linspace(0.0, camera.height - 1.0, n_v)
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)


def points_at_distance(
    camera: CameraModel, uv: NDArray[np.float64], distance_m: float
) -> NDArray[np.float64]:
    """(N, 3) points in ``camera``'s frame (m), on the rays of pixels ``uv`` (N, 2), at z = ``distance_m``."""
    xy = undistort_pixels(np.asarray(uv, np.float64), camera.K, camera.dist_array)
    return np.concatenate([xy, np.ones((len(xy), 1))], axis=1) * distance_m


def field_error(
    true_camera: CameraModel,
    T_sensor_cam_true: Transform,  # noqa: N803
    est_camera: CameraModel,
    T_sensor_cam_est: Transform,  # noqa: N803
    distance_m: float = 1.0,
) -> FieldError:
    """Error (px) of the estimated camera over the true camera's whole image at ``distance_m`` (m).

    Points on the true rays of a pixel grid, at ``distance_m`` along the true optical axis, are
    carried into the 3D sensor's frame with the true pose, then projected with the estimated
    pose and intrinsics. Pass the same pose twice to measure the intrinsics alone.
    """
    if (true_camera.width, true_camera.height) != (est_camera.width, est_camera.height):
        raise ValueError(
            f"camera {true_camera.name}: estimated model is {est_camera.width}x{est_camera.height}, "
            f"the true one {true_camera.width}x{true_camera.height}"
        )
    uv = pixel_grid(true_camera)
    p_sensor = T_sensor_cam_true.apply(points_at_distance(true_camera, uv, distance_m))
    uv_est, _ = est_camera.project(T_sensor_cam_est.inverse().apply(p_sensor))
    err = np.linalg.norm(uv_est - uv, axis=1)
    w, h = true_camera.width - 1.0, true_camera.height - 1.0
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]])
    idx = [int(np.argmin(np.linalg.norm(uv - c, axis=1))) for c in corners]
    return FieldError(
        rms_px=float(np.sqrt(np.mean(err**2))),
        max_px=float(np.max(err)),
        p95_px=float(np.percentile(err, 95)),
        corner_px=float(np.max(err[idx])),
    )


def rig_error(true: Rig, est: Rig, distance_m: float = 1.0, with_robot: bool = True) -> RigError:
    """Compare an estimated rig with the true one (see :class:`RigError`); ``distance_m`` in metres."""
    fields, dt, da = {}, {}, {}
    for name, cam_t, pose_t, cam_e, pose_e in (
        ("rgb", true.rgb_camera, true.T_sensor_rgb, est.rgb_camera, est.T_sensor_rgb),
        ("thermal", true.thermal_camera, true.T_sensor_thermal, est.thermal_camera, est.T_sensor_thermal),
    ):
        fields[name] = field_error(cam_t, pose_t, cam_e, pose_e, distance_m)
        dt[name] = float(np.linalg.norm(pose_t.translation - pose_e.translation)) * 1000.0
        da[name] = rotation_angle_deg(pose_t, pose_e)
    robot = float("nan")
    if with_robot:
        pts = points_at_distance(true.depth_camera, pixel_grid(true.depth_camera, 9, 7), distance_m)
        diff = true.T_base_sensor.apply(pts) - est.T_base_sensor.apply(pts)
        robot = float(np.sqrt(np.mean(np.sum(diff**2, axis=1)))) * 1000.0
    return RigError(fields, dt, da, robot)
