"""Frames, rigid transforms and the pinhole camera model with OpenCV distortion.

Conventions
-----------
* SI units: metres, radians.
* A transform is named by its frames: ``T_dst_src`` maps coordinates given in frame ``src``
  into frame ``dst`` (``p_dst = T_dst_src @ p_src``). ``T_sensor_thermal`` is therefore the
  pose of the thermal camera in the 3D sensor's frame.
* Camera frames are optical frames: x right, y down, z forward (OpenCV).
* Pixel coordinates (u, v) have their origin at the centre of the top-left pixel (OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


def as_points3(points: ArrayLike, name: str = "points", *, finite: bool = False) -> F64:
    """``points`` as an (N, 3) float64 array; ValueError naming ``name`` if it is not (N, 3).

    With ``finite=True`` NaN or infinite coordinates are refused too (NaN is otherwise allowed:
    it marks missing depth in back-projected images).
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite values")
    return arr


@dataclass(frozen=True)
class Transform:
    """A rigid transform ``T_dst_src`` between two named frames.

    Parameters
    ----------
    matrix:
        (4, 4) homogeneous matrix; rotation must be orthonormal with det +1.
    src, dst:
        Names of the frames it maps from and into.
    """

    matrix: F64
    src: str
    dst: str

    def __post_init__(self) -> None:
        m = np.array(self.matrix, dtype=np.float64)
        if m.shape != (4, 4):
            raise ValueError(f"transform {self.name} must be 4x4, got {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ValueError(f"transform {self.name} has non-finite entries")
        r = m[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise ValueError(f"transform {self.name} has a rotation that is not orthonormal")
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(f"transform {self.name} has a last row other than [0, 0, 0, 1]")
        m.setflags(write=False)
        object.__setattr__(self, "matrix", m)

    @property
    def name(self) -> str:
        return f"T_{self.dst}_{self.src}"

    @property
    def rotation(self) -> F64:
        return self.matrix[:3, :3]

    @property
    def translation(self) -> F64:
        return self.matrix[:3, 3]

    @classmethod
    def identity(cls, src: str, dst: str) -> Transform:
        return cls(np.eye(4), src, dst)

    @classmethod
    def from_rt(cls, rotation: ArrayLike, translation: ArrayLike, src: str, dst: str) -> Transform:
        """Build from a (3, 3) rotation matrix and a (3,) translation in metres."""
        m = np.eye(4)
        m[:3, :3] = np.asarray(rotation, dtype=np.float64)
        m[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
        return cls(m, src, dst)

    @classmethod
    def from_rotvec(cls, rotvec: ArrayLike, translation: ArrayLike, src: str, dst: str) -> Transform:
        """Build from an axis-angle vector (rad) and a translation (m)."""
        from scipy.spatial.transform import Rotation

        return cls.from_rt(Rotation.from_rotvec(np.asarray(rotvec, float)).as_matrix(), translation, src, dst)

    def inverse(self) -> Transform:
        r = self.rotation
        return Transform.from_rt(r.T, -r.T @ self.translation, src=self.dst, dst=self.src)

    def __matmul__(self, other: Transform) -> Transform:
        if not isinstance(other, Transform):
            return NotImplemented
        if self.src != other.dst:
            raise ValueError(f"cannot compose {self.name} @ {other.name}: frame {self.src} != {other.dst}")
        return Transform(self.matrix @ other.matrix, src=other.src, dst=self.dst)

    def apply(self, points_src: ArrayLike) -> F64:
        """Map (N, 3) points from ``src`` into ``dst`` (metres)."""
        p = as_points3(points_src)
        # einsum is several times faster than ``p @ R.T`` on millions of points with this BLAS.
        return np.einsum("ij,kj->ki", self.rotation, p) + self.translation

    def apply_vectors(self, vectors_src: ArrayLike) -> F64:
        """Rotate (N, 3) direction vectors from ``src`` into ``dst``."""
        return np.einsum("ij,kj->ki", self.rotation, as_points3(vectors_src, "vectors"))

    def to_dict(self) -> dict[str, Any]:
        return {"src": self.src, "dst": self.dst, "matrix": self.matrix.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Transform:
        return cls(np.asarray(d["matrix"], dtype=np.float64), src=str(d["src"]), dst=str(d["dst"]))


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike, src: str, dst: str) -> Transform:
    """Pose ``T_dst_src`` of an optical frame ``src`` at ``eye`` looking at ``target`` (both in ``dst``).

    The optical z axis points from eye to target, y points along ``-up`` projected (image down).
    """
    eye = np.asarray(eye, float)
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(-np.asarray(up, float), z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: up is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Transform.from_rt(np.column_stack([x, y, z]), eye, src, dst)


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3[, k4, k5, k6]).

    Parameters
    ----------
    width, height:
        Image size in pixels.
    fx, fy, cx, cy:
        Intrinsics in pixels.
    dist:
        Distortion coefficients in OpenCV order; empty or zeros for none.
    name:
        Frame name of this camera's optical frame (``"rgb"``, ``"thermal"``, ``"sensor"``).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))
    name: str = "camera"

    def __post_init__(self) -> None:
        object.__setattr__(self, "dist", tuple(float(d) for d in self.dist))
        if self.width <= 0 or self.height <= 0:
            raise ValueError(
                f"camera {self.name}: image size must be positive, got {self.width}x{self.height}"
            )
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"camera {self.name}: focal lengths must be positive")
        if len(self.dist) not in (0, 4, 5, 8):
            raise ValueError(f"camera {self.name}: distortion must have 0, 4, 5 or 8 coefficients")

    @property
    def K(self) -> F64:  # noqa: N802 - the conventional name
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_array(self) -> F64:
        d = np.zeros(8)
        d[: len(self.dist)] = self.dist
        return d

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(np.asarray(self.dist) != 0.0))

    def project(self, points_cam: ArrayLike) -> tuple[F64, F64]:
        """Project (N, 3) points in this camera's optical frame (m) to pixels.

        Returns
        -------
        uv:
            (N, 2) pixel coordinates (NaN where z <= 0).
        z:
            (N,) depth along the optical axis in metres.
        """
        p = as_points3(points_cam)
        return project_points(p, self.K, self.dist_array)

    def pixel_rays(self) -> F64:
        """Unit-depth rays (H, W, 3) through every pixel centre, distortion removed."""
        u, v = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        xy = undistort_pixels(np.stack([u.ravel(), v.ravel()], axis=1), self.K, self.dist_array)
        rays = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
        return rays.reshape(self.height, self.width, 3)

    def backproject(self, depth_m: ArrayLike) -> F64:
        """Back-project a z-depth image (H, W) in metres to (H, W, 3) points in this camera's frame.

        Invalid depth (NaN or <= 0) gives NaN points.
        """
        d = np.asarray(depth_m, dtype=np.float64)
        if d.shape != (self.height, self.width):
            raise ValueError(
                f"depth image shape {d.shape} != camera {self.name} size {(self.height, self.width)}"
            )
        d = np.where(d > 0, d, np.nan)
        return self.pixel_rays() * d[..., None]

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "dist": list(self.dist),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CameraModel:
        return cls(
            width=int(d["width"]),
            height=int(d["height"]),
            fx=float(d["fx"]),
            fy=float(d["fy"]),
            cx=float(d["cx"]),
            cy=float(d["cy"]),
            dist=tuple(float(x) for x in d.get("dist", ())),
            name=str(d.get("name", "camera")),
        )

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_rad: float, name: str, dist=(0.0,) * 5) -> CameraModel:
        """Square pixels, principal point at the image centre, horizontal field of view in radians."""
        f = 0.5 * width / np.tan(0.5 * hfov_rad)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0, tuple(dist), name)


def distort_normalized(xy: F64, dist: F64) -> F64:
    """Apply OpenCV's radial-tangential distortion to (N, 2) normalized coordinates."""
    d = np.zeros(8)
    d[: len(dist)] = np.asarray(dist, float)[:8]
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=1)


def project_points(points_cam: F64, K: F64, dist: F64) -> tuple[F64, F64]:  # noqa: N803
    """Project (N, 3) camera-frame points (m) with intrinsics K and OpenCV distortion.

    Equivalent to ``cv2.projectPoints`` with zero pose, vectorized; returns (uv (N, 2), z (N,)).
    Points with z <= 0 get NaN pixel coordinates.
    """
    z = points_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        zs = np.where(z > 0, z, np.nan)
        xy = points_cam[:, :2] / zs[:, None]
    if np.any(dist):
        xy = distort_normalized(xy, dist)
    uv = np.empty_like(xy)
    uv[:, 0] = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
    uv[:, 1] = K[1, 1] * xy[:, 1] + K[1, 2]
    return uv, z


def undistort_pixels(uv: F64, K: F64, dist: F64) -> F64:  # noqa: N803
    """Normalized, undistorted image coordinates (N, 2) of distorted pixels (N, 2) (cv2.undistortPoints)."""
    if not np.any(dist):
        x = (uv[:, 0] - K[0, 2] - K[0, 1] * (uv[:, 1] - K[1, 2]) / K[1, 1]) / K[0, 0]
        y = (uv[:, 1] - K[1, 2]) / K[1, 1]
        return np.stack([x, y], axis=1)
    import cv2

    pts = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-12)
    out = cv2.undistortPoints(pts, K, np.asarray(dist, float), R=None, P=None, criteria=crit)
    return out.reshape(-1, 2)


def pca_normals(
    points: ArrayLike,
    queries: ArrayLike,
    radius_m: float,
    *,
    viewpoint: ArrayLike = (0.0, 0.0, 0.0),
    min_neighbours: int = 3,
) -> F64:
    """Surface normals at query positions from the PCA of the points within ``radius_m``.

    Parameters
    ----------
    points:
        (M, 3) surface points, metres, any frame.
    queries:
        (N, 3) positions where a normal is wanted, same frame.
    radius_m:
        Neighbourhood radius, metres.
    viewpoint:
        (3,) a point on the outer side of the surface (the sensor's optical centre, the origin
        of the sensor frame); each normal is turned toward it.
    min_neighbours:
        Fewer neighbours than this, or a degenerate (collinear) neighbourhood, gives a NaN row.

    Returns
    -------
    (N, 3) unit normals (the eigenvector of the smallest eigenvalue of the neighbourhood's
    scatter), NaN where unresolved.

    Examples
    --------
    >>> g = np.stack(np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 5)), -1).reshape(-1, 2)
    >>> plane = np.column_stack([g, np.full(len(g), 2.0)])
    >>> (pca_normals(plane, [[0.0, 0.0, 2.0]], 1.5).round(6) + 0.0).tolist()
    [[0.0, 0.0, -1.0]]
    """
    from scipy.spatial import cKDTree

    pts = as_points3(points)
    q = as_points3(queries, "queries")
    vp = np.asarray(viewpoint, dtype=np.float64).reshape(3)
    out = np.full((q.shape[0], 3), np.nan)
    if len(pts) == 0 or len(q) == 0:
        return out
    for i, nb in enumerate(cKDTree(pts).query_ball_point(q, r=radius_m)):
        if len(nb) < max(min_neighbours, 3):
            continue
        d = pts[nb] - pts[nb].mean(axis=0)
        w, v = np.linalg.eigh(d.T @ d)
        if w[1] <= 1e-12 * max(w[2], 1e-300):
            continue
        n = v[:, 0]
        out[i] = n if np.dot(n, vp - q[i]) >= 0 else -n
    return out
