"""Ray-cast rendering of the cell's three sensors with a static cache and a moving hand.

The static scene (object, table, robot base) is cast once per camera. Each frame only casts
the pixels inside the hand's image-space bounding box (and, for shadow tests, the box of its
shadow) against the hand's own scene, expressed in the hand frame so that it is built once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.core.sensors.simulated.scene import (
    Mesh,
    camera_rays_world,
    cast,
    rotate,
    transform,
)

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]


@dataclass
class HandHits:
    """Hand pixels of one camera in one frame (flat pixel indices into the image).

    Attributes
    ----------
    pixels:
        (P,) int64 flat indices of the pixels where the hand is in front of the static scene.
    depth_m:
        (P,) z-depth of the hand there, metres.
    normals_world:
        (P, 3) unit normals (facing the camera) in the world frame.
    points_hand:
        (P, 3) hit points in the hand frame, metres.
    """

    pixels: NDArray[np.int64]
    depth_m: F64
    normals_world: F64
    points_hand: F64


class CameraView:
    """One camera's rays, its cached static ray cast, and per-frame hand casts.

    Parameters
    ----------
    camera:
        Intrinsics (distortion included: rays go through undistorted directions).
    T_world_cam:
        Pose of the camera in the world (table) frame.
    static_scene, static_lut, static_meshes:
        The RaycastingScene of the static meshes, its geometry-id map and the meshes.
    """

    def __init__(
        self,
        camera: CameraModel,
        T_world_cam: Transform,  # noqa: N803
        static_scene: Any,
        static_lut: NDArray[np.int64],
        static_meshes: list[Mesh],
    ) -> None:
        self.camera = camera
        self.T_world_cam = T_world_cam
        self.T_cam_world = T_world_cam.inverse()
        origin, dirs = camera_rays_world(camera, T_world_cam)
        self.origin = origin
        self.dirs = dirs.reshape(-1, 3)
        ans = cast(static_scene, np.broadcast_to(origin, self.dirs.shape), self.dirs)
        t = ans["t_hit"].astype(np.float64)
        self.hit = np.isfinite(t)
        self.depth = np.where(self.hit, t, np.inf)
        gid = ans["geometry_ids"].astype(np.int64)
        self.mesh_index = np.where(self.hit, static_lut[np.where(self.hit, gid, 0)], -1)
        n = ans["primitive_normals"].astype(np.float64)
        n[np.sum(n * self.dirs, axis=1) > 0] *= -1
        self.normals = n
        with np.errstate(invalid="ignore"):
            self.points = origin + self.dirs * np.where(self.hit, t, np.nan)[:, None]
        self.labels = np.array([m.label for m in static_meshes] + [0], dtype=np.int8)[self.mesh_index]

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (H, W)."""
        return self.camera.height, self.camera.width

    def roi(self, groups_world: list[F64], margin_px: int = 3) -> NDArray[np.int64] | None:
        """Flat indices (sorted, unique) of the pixels inside the bounding boxes of each group's projection.

        ``groups_world`` is a list of (N_i, 3) world points; a union of per-group boxes is far
        tighter than one box around a long, slanted forearm.
        """
        h, w = self.shape
        mask = np.zeros((h, w), dtype=bool)
        for pts in groups_world:
            if pts.shape[0] == 0:
                continue
            uv, z = self.camera.project(self.T_cam_world.apply(pts))
            ok = np.isfinite(uv).all(axis=1) & (z > 0)
            if not np.any(ok):
                continue
            lo = np.floor(uv[ok].min(axis=0)).astype(int) - margin_px
            hi = np.ceil(uv[ok].max(axis=0)).astype(int) + margin_px
            u0, v0 = max(lo[0], 0), max(lo[1], 0)
            u1, v1 = min(hi[0], w - 1), min(hi[1], h - 1)
            if u0 <= u1 and v0 <= v1:
                mask[v0 : v1 + 1, u0 : u1 + 1] = True
        idx = np.flatnonzero(mask)
        return idx if idx.size else None

    def cast_hand(self, hand_scene: Any, T_hand_world: Transform, roi: NDArray[np.int64] | None) -> HandHits:  # noqa: N803
        """Cast the ``roi`` pixels against the hand (scene in the hand frame); keep those in front of the static scene."""
        empty = HandHits(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
        if roi is None or roi.size == 0:
            return empty
        r = T_hand_world.rotation
        o_h = T_hand_world.apply(self.origin[None])[0]
        d_h = rotate(self.dirs[roi], r)
        ans = cast(hand_scene, np.broadcast_to(o_h, d_h.shape), d_h)
        t = ans["t_hit"].astype(np.float64)
        front = np.isfinite(t) & (t < self.depth[roi])
        if not np.any(front):
            return empty
        t = t[front]
        d_h = d_h[front]
        n_h = ans["primitive_normals"][front].astype(np.float64)
        n_h[np.sum(n_h * d_h, axis=1) > 0] *= -1
        return HandHits(roi[front], t, rotate(n_h, r.T), o_h + d_h * t[:, None])


def occluded_by(
    scene: Any, T_scene_world: Transform | None, points_world: F64, targets_world: F64
) -> NDArray[np.bool_]:  # noqa: N803
    """Whether the segment from each point (N, 3) to its target ((N, 3) or (3,)) crosses ``scene``.

    ``T_scene_world`` maps world coordinates into the scene's frame (None: the scene is in the world).
    """
    import open3d as o3d

    if points_world.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    p, q = points_world, np.asarray(targets_world, dtype=np.float64)
    if T_scene_world is not None:
        p = transform(T_scene_world, p)
        q = transform(T_scene_world, q.reshape(-1, 3))
    q = np.broadcast_to(q.reshape(-1, 3) if q.ndim == 1 else q, p.shape)
    rays = np.empty((p.shape[0], 6), dtype=np.float32)
    rays[:, :3] = p
    rays[:, 3:] = q - p
    # tnear skips the surface the point lies on (1e-4 of a ~1 m segment is 0.1 mm).
    return scene.test_occlusions(o3d.core.Tensor(rays), tnear=1e-4, tfar=1.0).numpy().astype(bool)


def shade(albedo: F32, normals: F64, light_dir: F64, ambient: float = 0.35) -> F32:
    """Lambertian shading (N, 3) of albedo (N, 3) with unit normals (N, 3) and a directional light (3,)."""
    lam = np.clip(normals @ light_dir, 0.0, None)
    return (albedo * (ambient + (1.0 - ambient) * lam)[:, None]).astype(np.float32)


def apparent_temperature_c(true_c: F64, emissivity: F64, reflected_c: float) -> F64:
    """Temperature (N,) C a camera set to emissivity 1 reads: emitted plus reflected radiance (T^4 law, kelvin)."""
    tk = np.asarray(true_c) + 273.15
    rk = reflected_c + 273.15
    return (emissivity * tk**4 + (1.0 - emissivity) * rk**4) ** 0.25 - 273.15


def quantize_thermal(image_c: F64, count_k: float, bits: int = 14) -> F32:
    """14-bit radiometric counts of ``count_k`` kelvin each (FLIR TemperatureLinear), back in degrees Celsius."""
    counts = np.clip(np.rint((image_c + 273.15) / count_k), 0, 2**bits - 1)
    return (counts * count_k - 273.15).astype(np.float32)


class NoiseBank:
    """Standard normal noise for large images at the cost of a slice.

    Drawing 4 million normals costs about 0.1 s; an image-sized window at a random offset into
    one bank of ``size + 65536`` normals, drawn once, gives each frame fresh per-pixel values
    (a shifted bank) at no cost. The offset comes from the frame's own generator, so a frame
    stays reproducible in any order.
    """

    SPARE = 1 << 16

    def __init__(self, size: int, seed: int) -> None:
        self.size = int(size)
        self.bank = np.random.default_rng([seed, 7, self.size]).standard_normal(
            self.size + self.SPARE, np.float32
        )

    def draw(self, rng: np.random.Generator) -> F32:
        """(size,) float32 standard normal values (a read-only view)."""
        off = int(rng.integers(0, self.SPARE))
        view = self.bank[off : off + self.size]
        view.flags.writeable = False
        return view
