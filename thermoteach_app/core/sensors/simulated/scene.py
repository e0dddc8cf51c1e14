"""Meshes of the simulated cell (work object, table, robot base, hand) and ray casting helpers.

All meshes are plain numpy arrays (:class:`Mesh`); open3d is imported only inside the functions
that need it. The world frame is the table frame of :mod:`rig` (z up, metres).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import Label
from thermoteach_app.core.geometry import CameraModel, Transform

F64 = NDArray[np.float64]

PLATE_SIZE_M = (0.30, 0.20, 0.01)
CYLINDER_RADIUS_M = 0.15
TABLE_RGB = (0.42, 0.43, 0.45)
BASE_RGB = (0.26, 0.31, 0.36)
BACKGROUND_RGB = (0.16, 0.17, 0.18)


@dataclass
class Mesh:
    """A triangle mesh with a semantic label and a diffuse colour.

    Attributes
    ----------
    name:
        ``"object"``, ``"table"``, ``"base"``, ``"hand"`` or a caller's name.
    vertices:
        (V, 3) float64 metres, in the frame the mesh is given in.
    triangles:
        (T, 3) int32 vertex indices, counter-clockwise seen from outside.
    label:
        :class:`Label` of its pixels.
    rgb:
        Diffuse colour, 0..1 per channel.
    """

    name: str
    vertices: F64
    triangles: NDArray[np.int32]
    label: Label = Label.BACKGROUND
    rgb: tuple[float, float, float] = (0.5, 0.5, 0.5)

    def transformed(self, T: Transform) -> Mesh:  # noqa: N803
        """A copy with vertices mapped by ``T`` (its src is the mesh's frame)."""
        return Mesh(self.name, T.apply(self.vertices), self.triangles, self.label, self.rgb)

    def to_o3d(self) -> Any:
        """An ``open3d.t.geometry.TriangleMesh`` (float32 vertices) for a RaycastingScene."""
        import open3d as o3d

        m = o3d.t.geometry.TriangleMesh()
        m.vertex.positions = o3d.core.Tensor(self.vertices.astype(np.float32))
        m.triangle.indices = o3d.core.Tensor(self.triangles.astype(np.int32))
        return m

    def vertex_normals(self) -> F64:
        """(V, 3) area-weighted unit vertex normals."""
        v, t = self.vertices, self.triangles
        fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        vn = np.zeros_like(v)
        for k in range(3):
            np.add.at(vn, t[:, k], fn)
        return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-30)


def merge(name: str, parts: list[Mesh], label: Label, rgb: tuple[float, float, float]) -> Mesh:
    """One mesh from several (they may overlap: ray casting does not care)."""
    verts, tris, off = [], [], 0
    for p in parts:
        verts.append(p.vertices)
        tris.append(p.triangles + off)
        off += p.vertices.shape[0]
    return Mesh(name, np.concatenate(verts), np.concatenate(tris).astype(np.int32), label, rgb)


def _from_o3d_legacy(m: Any, name: str) -> Mesh:
    return Mesh(name, np.asarray(m.vertices, dtype=np.float64), np.asarray(m.triangles, dtype=np.int32))


def box(size: tuple[float, float, float], center: tuple[float, float, float], name: str = "box") -> Mesh:
    """Axis-aligned box of ``size`` (m) centred at ``center`` (m)."""
    import open3d as o3d

    m = _from_o3d_legacy(o3d.geometry.TriangleMesh.create_box(*size), name)
    m.vertices = m.vertices - np.asarray(size) / 2 + np.asarray(center)
    return m


def sphere(radius: float, center: F64, resolution: int = 10) -> Mesh:
    """Sphere of ``radius`` (m) at ``center`` (3,) m."""
    import open3d as o3d

    m = _from_o3d_legacy(o3d.geometry.TriangleMesh.create_sphere(radius, resolution), "sphere")
    m.vertices = m.vertices + np.asarray(center, float)
    return m


def cylinder_between(p0: F64, p1: F64, radius: float, resolution: int = 14) -> Mesh:
    """Closed cylinder of ``radius`` (m) with its axis from ``p0`` to ``p1`` (m)."""
    import open3d as o3d

    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    m = _from_o3d_legacy(o3d.geometry.TriangleMesh.create_cylinder(radius, length, resolution, 1), "cyl")
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    r = np.column_stack([x, np.cross(z, x), z])
    m.vertices = m.vertices @ r.T + (p0 + p1) / 2
    return m


def capsule(p0: F64, p1: F64, r0: float, r1: float | None = None) -> list[Mesh]:
    """A capsule (cylinder with spherical caps) from ``p0`` to ``p1``; a cone-free taper uses the mean radius."""
    r1 = r0 if r1 is None else r1
    return [cylinder_between(p0, p1, (r0 + r1) / 2), sphere(r0, p0), sphere(r1, p1)]


def heightfield_solid(xs: F64, ys: F64, height: F64, name: str = "object", bottom_z: float = 0.0) -> Mesh:
    """Closed solid over a grid: top surface z = height[j, i] at (xs[i], ys[j]), vertical walls, flat bottom.

    Parameters
    ----------
    xs, ys:
        (nx,), (ny,) increasing grid coordinates, metres.
    height:
        (ny, nx) top heights, metres, all above ``bottom_z``.
    """
    nx, ny = xs.size, ys.size
    gx, gy = np.meshgrid(xs, ys)
    top = np.stack([gx.ravel(), gy.ravel(), height.ravel()], axis=1)
    bot = top.copy()
    bot[:, 2] = bottom_z
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tri_top = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    off = nx * ny
    tri_bot = tri_top[:, ::-1] + off
    ring = np.concatenate([idx[0, :], idx[1:, -1], idx[-1, -2::-1], idx[-2:0:-1, 0]])
    r0, r1 = ring, np.roll(ring, -1)
    walls = np.concatenate([np.stack([r0, r1 + off, r1], 1), np.stack([r0, r0 + off, r1 + off], 1)])
    tris = np.concatenate([tri_top, tri_bot, walls]).astype(np.int32)
    return Mesh(name, np.concatenate([top, bot]), tris, Label.OBJECT)


def make_object(kind: str, mesh_scale: float = 1.0) -> Mesh:
    """The work object, resting on the table with its footprint centred on the world origin.

    ``kind`` is ``"plate"``, ``"cylinder"``, ``"freeform"`` or the path of a mesh file (metres
    after ``mesh_scale``).
    """
    lx, ly, lz = PLATE_SIZE_M
    if kind == "plate":
        xs, ys = np.linspace(-lx / 2, lx / 2, 31), np.linspace(-ly / 2, ly / 2, 21)
        return heightfield_solid(xs, ys, np.full((ys.size, xs.size), lz))
    if kind == "cylinder":
        xs, ys = np.linspace(-lx / 2, lx / 2, 31), np.linspace(-ly / 2, ly / 2, 161)
        r = CYLINDER_RADIUS_M
        h = lz + np.sqrt(r**2 - ys**2) - np.sqrt(r**2 - (ly / 2) ** 2)
        return heightfield_solid(xs, ys, np.tile(h[:, None], (1, xs.size)))
    if kind == "freeform":
        xs, ys = np.linspace(-lx / 2, lx / 2, 151), np.linspace(-ly / 2, ly / 2, 101)
        gx, gy = np.meshgrid(xs, ys)
        return heightfield_solid(xs, ys, freeform_height(gx, gy))
    return load_mesh_object(Path(kind), mesh_scale)


def freeform_height(x: F64, y: F64) -> F64:
    """Height (m) of the free-form object's top at (x, y) m: a bump, a dip and a gentle wave on a 25 mm base."""
    bump = 0.014 * np.exp(-((x - 0.05) ** 2 / 0.06**2 + (y + 0.02) ** 2 / 0.05**2))
    dip = -0.007 * np.exp(-((x + 0.07) ** 2 + (y - 0.04) ** 2) / 0.04**2)
    wave = 0.003 * np.sin(2 * np.pi * x / 0.2) * np.cos(np.pi * y / 0.2)
    return 0.025 + bump + dip + wave


def load_mesh_object(path: Path, mesh_scale: float) -> Mesh:
    """Load a user's mesh, scale it, and set it on the table centred on the origin."""
    import open3d as o3d

    legacy = o3d.io.read_triangle_mesh(str(path))
    m = _from_o3d_legacy(legacy, "object")
    if m.triangles.shape[0] == 0:
        raise ValueError(f"{path}: mesh has no triangles (unreadable or not a triangle mesh)")
    v = m.vertices * mesh_scale
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{path}: mesh has non-finite vertices")
    extent = v.max(axis=0) - v.min(axis=0)
    if extent.max() > 1.0 or extent.max() < 0.02:
        raise ValueError(
            f"{path}: mesh is {extent.max():.3g} m across after mesh_scale={mesh_scale}; the cell takes "
            "objects 2 cm to 1 m wide (use mesh_scale=0.001 for a mesh in millimetres)"
        )
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = v - np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    return Mesh("object", v, m.triangles, Label.OBJECT)


def make_table() -> Mesh:
    """Table top 1.4 x 1.3 m, 40 mm thick, its top at z = 0, reaching under the sensors and the robot."""
    t = box((1.4, 1.3, 0.04), (0.0, -0.25, -0.02), "table")
    t.label, t.rgb = Label.BACKGROUND, TABLE_RGB
    return t


def make_robot_base(T_world_base: Transform) -> Mesh:  # noqa: N803
    """The robot's base: a UR-like 75 mm radius, 100 mm high cylinder at the base frame's origin."""
    o = T_world_base.translation
    b = cylinder_between(o + [0, 0, 0.0005], o + [0, 0, 0.10], 0.075, 32)
    b.name, b.label, b.rgb = "base", Label.BACKGROUND, BASE_RGB
    return b


@dataclass
class RayHits:
    """Result of casting one camera's pixel rays into a set of meshes (world frame).

    Attributes
    ----------
    depth_m:
        (H, W) float64 z-depth in the camera frame (inf where nothing was hit).
    mesh_index:
        (H, W) int32 index into the mesh list, -1 where nothing was hit.
    normals:
        (H, W, 3) float64 unit normals in the world frame (face normals, facing the camera).
    points:
        (H, W, 3) float64 hit points in the world frame (NaN where nothing was hit).
    uv:
        (H, W, 2) float32 barycentric coordinates of the hit in its triangle.
    triangle:
        (H, W) int64 triangle index within its mesh (-1 where nothing was hit).
    """

    depth_m: F64
    mesh_index: NDArray[np.int32]
    normals: F64
    points: F64
    uv: NDArray[np.float32]
    triangle: NDArray[np.int64]


def rotate(vectors: F64, rotation: F64) -> F64:
    """(N, 3) vectors rotated by a (3, 3) matrix, ``vectors @ rotation.T``.

    For (N, 3) @ (3, 3) numpy's matmul is slow (a transposed view takes a generic path, and BLAS
    threads cost more than they save); einsum is two to five times faster on 1e5 to 1e6 rays.
    """
    return np.einsum("ij,kj->ik", vectors, rotation)


def transform(T: Transform, points: F64) -> F64:  # noqa: N803
    """(N, 3) points mapped by ``T`` (fast path of :meth:`Transform.apply` for large arrays)."""
    return rotate(points, T.rotation) + T.translation


def camera_rays_world(camera: CameraModel, T_world_cam: Transform) -> tuple[F64, F64]:  # noqa: N803
    """Origin (3,) and unit-z-depth ray directions (H, W, 3) of every pixel in the world frame.

    Rays go through the undistorted pixel directions, so a distorted camera sees a distorted
    image; the ray parameter t equals the z-depth in the camera frame.
    """
    rays = camera.pixel_rays()
    dirs = rotate(rays.reshape(-1, 3), T_world_cam.rotation)
    return T_world_cam.translation.copy(), dirs.reshape(rays.shape)


def cast(scene: Any, origins: F64, dirs: F64) -> dict[str, NDArray[Any]]:
    """Cast (N,) rays (origins (N, 3) or (3,), directions (N, 3)) into an open3d RaycastingScene."""
    import open3d as o3d

    n = dirs.shape[0]
    r = np.empty((n, 6), dtype=np.float32)
    r[:, :3] = origins
    r[:, 3:] = dirs
    ans = scene.cast_rays(o3d.core.Tensor(r))
    return {k: v.numpy() for k, v in ans.items()}


def build_scene(meshes: list[Mesh]) -> tuple[Any, NDArray[np.int64]]:
    """A RaycastingScene of ``meshes`` and the map from open3d geometry id to list index."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    ids = [scene.add_triangles(m.to_o3d()) for m in meshes]
    lut = np.full(max(ids) + 1 if ids else 1, -1, dtype=np.int64)
    for i, g in enumerate(ids):
        lut[g] = i
    return scene, lut


def raycast_meshes(meshes: list[Mesh], camera: CameraModel, T_world_cam: Transform) -> RayHits:  # noqa: N803
    """Ray-cast world-frame ``meshes`` into ``camera`` at pose ``T_world_cam`` (reusable by calibration views)."""
    scene, lut = build_scene(meshes)
    origin, dirs = camera_rays_world(camera, T_world_cam)
    h, w = camera.height, camera.width
    flat = dirs.reshape(-1, 3)
    ans = cast(scene, np.broadcast_to(origin, flat.shape), flat)
    t = ans["t_hit"].astype(np.float64)
    hit = np.isfinite(t)
    gid = ans["geometry_ids"].astype(np.int64)
    mesh_index = np.where(hit, lut[np.where(hit, gid, 0)], -1).astype(np.int32)
    normals = ans["primitive_normals"].astype(np.float64)
    flip = np.sum(normals * flat, axis=1) > 0
    normals[flip] *= -1
    points = np.where(hit[:, None], origin + flat * np.where(hit, t, np.nan)[:, None], np.nan)
    return RayHits(
        depth_m=t.reshape(h, w),
        mesh_index=mesh_index.reshape(h, w),
        normals=normals.reshape(h, w, 3),
        points=points.reshape(h, w, 3),
        uv=ans["primitive_uvs"].reshape(h, w, 2),
        triangle=np.where(hit, ans["primitive_ids"].astype(np.int64), -1).reshape(h, w),
    )
