"""How well a calibrated camera model is known over its whole image, from the views alone.

The in-sample RMS says how well the model fits the corners it was given; it cannot tell a
distortion that is right over the whole image from one that only fits the middle. The
covariance of the fitted intrinsics (from the Jacobian of all views' reprojection residuals,
scaled by the residual variance) propagated to the projection of points across the image
does: it grows where no view reached. This is the first-order estimate that mrcal reports
(less the part a small rigid motion of the camera explains); it ignores the model's own bias.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.evaluate import pixel_grid, points_at_distance
from thermoteach_app.core.geometry import CameraModel, Transform, project_points


@dataclass(frozen=True)
class ModelErrorMap:
    """One-sigma projection uncertainty (px) over a pixel grid of the image.

    Attributes
    ----------
    uv:
        (n_v, n_u, 2) pixel grid, edge to edge.
    sigma_px:
        (n_v, n_u) uncertainty of the projection of a point at the working distance (px).
    centre_px, corner_px, max_px:
        At the image centre, the worst image corner and the worst grid point.
    """

    uv: NDArray[np.float64]
    sigma_px: NDArray[np.float64]
    centre_px: float
    corner_px: float
    max_px: float


def _intr_vec(cam: CameraModel) -> NDArray[np.float64]:
    return np.r_[cam.fx, cam.fy, cam.cx, cam.cy, cam.dist_array[:5]]


def _k(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[x[0], 0.0, x[2]], [0.0, x[1], x[3]], [0.0, 0.0, 1.0]])


def model_error_map(
    corners: Mapping[str, NDArray[np.float64]],
    poses: Mapping[str, Transform],
    board: ChessboardModel,
    camera: CameraModel,
    distance_m: float = 1.0,
    fix_k3: bool = False,
    grid: tuple[int, int] = (17, 13),
) -> ModelErrorMap:
    """Projection uncertainty of ``camera`` fitted to ``corners`` (view id -> (N, 2) px) with board ``poses``.

    ``poses`` are the fitted ``T_cam_board`` of the same views (as
    :class:`~thermoteach_app.core.calibration.intrinsics.IntrinsicsResult` gives them).
    """
    from scipy.spatial.transform import Rotation

    ids = [v for v in corners if v in poses]
    if len(ids) < 2:
        raise ValueError(f"model error map: {len(ids)} views with poses, need at least 2")
    obj = board.object_points()
    obs = np.stack([np.asarray(corners[v], float) for v in ids])
    n_intr = 8 if fix_k3 else 9
    x0 = np.concatenate(
        [_intr_vec(camera)[:n_intr]]
        + [np.r_[Rotation.from_matrix(poses[v].rotation).as_rotvec(), poses[v].translation] for v in ids]
    )

    def resid(x: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.r_[x[4:n_intr], np.zeros(9 - n_intr)]
        pv = x[n_intr:].reshape(len(ids), 6)
        r = Rotation.from_rotvec(pv[:, :3]).as_matrix()
        pts = np.einsum("vij,mj->vmi", r, obj) + pv[:, None, 3:]
        uv, _ = project_points(pts.reshape(-1, 3), _k(x), d)
        return (uv.reshape(obs.shape) - obs).ravel()

    r0 = resid(x0)
    jac = np.empty((r0.size, x0.size))
    for k in range(x0.size):
        h = 1e-6 * max(1.0, abs(x0[k]))
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        jac[:, k] = (resid(xp) - resid(xm)) / (2 * h)
    dof = max(1, r0.size - x0.size)
    var = float(r0 @ r0) / dof
    cov = np.linalg.pinv(jac.T @ jac) * var
    cov_i = cov[:n_intr, :n_intr]

    n_u, n_v = grid
    uv = pixel_grid(camera, n_u, n_v)
    pts = points_at_distance(camera, uv, distance_m)
    xi = _intr_vec(camera)[:n_intr]

    def proj(x: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.r_[x[4:n_intr], np.zeros(9 - n_intr)]
        return project_points(pts, _k(x), d)[0].ravel()

    jp = np.empty((uv.size, n_intr))
    for k in range(n_intr):
        h = 1e-6 * max(1.0, abs(xi[k]))
        xp, xm = xi.copy(), xi.copy()
        xp[k] += h
        xm[k] -= h
        jp[:, k] = (proj(xp) - proj(xm)) / (2 * h)
    # A shift of the principal point is mostly taken up by a small turn of every board pose; what a
    # small rigid motion of the camera explains is not a projection error (mrcal's argument), so remove it.
    jr = np.empty((uv.size, 6))
    base = proj(xi)
    d = np.r_[xi[4:n_intr], np.zeros(9 - n_intr)]
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-6
        moved = pts @ Rotation.from_rotvec(step[:3]).as_matrix().T + step[3:] * distance_m
        jr[:, k] = (project_points(moved, _k(xi), d)[0].ravel() - base) / 1e-6
    jp = jp - jr @ np.linalg.lstsq(jr, jp, rcond=None)[0]
    var_uv = np.einsum("ij,jk,ik->i", jp, cov_i, jp).reshape(-1, 2)
    sigma = np.sqrt(np.clip(var_uv.sum(axis=1), 0.0, None)).reshape(n_v, n_u)
    corner = float(max(sigma[0, 0], sigma[0, -1], sigma[-1, 0], sigma[-1, -1]))
    return ModelErrorMap(
        uv.reshape(n_v, n_u, 2), sigma, float(sigma[n_v // 2, n_u // 2]), corner, float(sigma.max())
    )
