"""A stroke drawn on the simulated cell's RGB image, turned into the simulator's polyline.

The technician drags the mouse over the work object in the RGB pane; the drawn pixels are
cast as rays of the cell's RGB camera (its lens distortion removed) against the static scene
(object, table, robot base). Where a ray first meets the object's top surface, the hit's
table-frame xy is a point of ``SimulationConfig.polyline_object_m`` (the object frame of the
simulator is the table frame, origin under the object's centre); the stroke then follows the
surface at a regular spacing.

Frames: ``rgb`` is the RGB camera's optical frame (OpenCV: x right, y down, z forward; pixel
centres at integer coordinates), ``world`` the table frame of :mod:`rig` (z up, metres).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.geometry import CameraModel, Transform, undistort_pixels
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.rig import CellLayout, SensorModels, default_rig
from thermoteach_app.core.sensors.simulated.scene import (
    Mesh,
    build_scene,
    cast,
    make_object,
    make_robot_base,
    make_table,
    rotate,
)
from thermoteach_app.errors import ThermoTeachError

F64 = NDArray[np.float64]

#: Spacing (m, along the surface) of the polyline handed to the simulator: finer than the
#: finger's 10 mm contact patch, coarse enough to smooth a hand's pixel jitter.
DRAWN_SPACING_M = 0.002
#: Shortest drawn stroke on the surface, metres: less than this is a click, not a path.
MIN_DRAWN_LENGTH_M = 0.02
#: Fewest pixels a drawing must have (a press and a release at different places).
MIN_DRAWN_PIXELS = 2
#: Largest step between the pixels cast, pixels: a fast drag gives sparse mouse positions;
#: the straight segments between them are filled in so that a stroke across a gap is seen.
MAX_PIXEL_STEP = 0.5
#: A hit counts as on the object's top surface when its normal is within about 78 degrees
#: of the table's normal (a side wall projects straight down onto the object's edge).
MIN_TOP_NORMAL_Z = 0.2
#: The fields of a SimulationConfig that the mapping from RGB pixels to the object depends on.
DRAWING_FIELDS = (
    "object",
    "mesh_scale",
    "rgb_size",
    "rgb_scale",
    "sensor_view_angle_deg",
    "sensor_azimuth_deg",
    "sensor_distance_m",
    "rgb_offset_sensor_m",
)


class DrawingError(ThermoTeachError, ValueError):
    """A drawn stroke the simulated finger cannot perform (too short, off the object, too few points)."""


@dataclass(frozen=True)
class DrawnStroke:
    """A drawing mapped onto the work object.

    Attributes
    ----------
    polyline_object_m:
        (M, 2) float64 x, y in metres in the object (table) frame, spaced about
        ``DRAWN_SPACING_M`` apart along the surface: ``SimulationConfig.polyline_object_m``.
    points_world_m:
        (M, 3) float64 the same points on the object's surface, metres, table frame.
    pixels_rgb:
        (M, 2) float64 where those points appear in the image drawn on (column, row; the
        camera's distortion applied), for drawing the stroke over the image.
    length_m:
        Length of the stroke along the surface, metres.
    points_rgb_m:
        (M, 3) float64 the same points in the RGB camera's frame, metres (the rig's
        ``T_rgb_sensor`` takes them to the 3D sensor's frame, for the 3D view).
    """

    polyline_object_m: F64
    points_world_m: F64
    pixels_rgb: F64
    length_m: float
    points_rgb_m: F64 | None = None

    def as_config_polyline(self) -> tuple[tuple[float, float], ...]:
        """``polyline_object_m`` as the tuple of (x, y) pairs SimulationConfig holds."""
        return tuple((float(x), float(y)) for x, y in self.polyline_object_m)


@dataclass
class DrawingTarget:
    """The RGB camera of a simulated cell and the static scene it sees (built once per cell layout).

    Attributes
    ----------
    camera:
        The RGB camera's intrinsics (with its lens distortion), at the config's ``rgb_scale``.
    T_world_rgb:
        Pose of the RGB camera in the table frame.
    meshes:
        The static scene in the table frame; ``meshes[0]`` is the work object.
    """

    camera: CameraModel
    T_world_rgb: Transform  # noqa: N815
    meshes: list[Mesh]

    @classmethod
    def from_config(cls, config: SimulationConfig) -> DrawingTarget:
        """The RGB camera and static scene of the cell ``config`` describes (as :class:`SimulatedCell` builds them)."""
        layout = CellLayout.from_config(config)
        rig = default_rig(
            layout,
            SensorModels.from_config(config),
            depth_scale=config.depth_scale,
            rgb_scale=config.rgb_scale,
        )
        obj = make_object(config.object, config.mesh_scale)
        meshes = [obj, make_table(), make_robot_base(layout.T_world_base)]
        return cls(rig.rgb_camera, layout.T_world_sensor @ rig.T_sensor_rgb, meshes)


def drawing_key(config: SimulationConfig) -> tuple[object, ...]:
    """What a drawing on ``config``'s RGB image depends on: equal keys, the same pixel-to-object map."""
    return tuple(getattr(config, name) for name in DRAWING_FIELDS)


def _as_pixels(pixels_rgb: ArrayLike) -> F64:
    uv = np.asarray(pixels_rgb, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise DrawingError(f"a drawing is an (N, 2) array of (column, row) pixels, got shape {uv.shape}")
    if not np.all(np.isfinite(uv)):
        raise DrawingError("the drawing has non-finite pixel coordinates")
    return uv


def densify_pixels(pixels_rgb: F64, max_step_px: float = MAX_PIXEL_STEP) -> F64:
    """(N, 2) pixels with points added on each segment so that no step exceeds ``max_step_px``; repeats dropped."""
    uv = pixels_rgb
    if uv.shape[0] > 1:
        keep = np.concatenate([[True], np.any(np.diff(uv, axis=0) != 0, axis=1)])
        uv = uv[keep]
    if uv.shape[0] < 2:
        return uv
    steps = np.linalg.norm(np.diff(uv, axis=0), axis=1)
    n = np.maximum(1, np.ceil(steps / max_step_px).astype(int))
    parts = [uv[i] + (uv[i + 1] - uv[i]) * (np.arange(k) / k)[:, None] for i, k in enumerate(n)]
    return np.concatenate([*parts, uv[-1:]])


def cast_pixels(
    pixels_rgb: F64,
    camera: CameraModel,
    T_world_cam: Transform,  # noqa: N803
    meshes: list[Mesh],
) -> tuple[F64, NDArray[np.bool_]]:
    """Where the rays of (N, 2) RGB pixels (column, row) first meet the scene, and whether that is the object's top.

    Parameters
    ----------
    pixels_rgb:
        (N, 2) float64 pixel coordinates in ``camera``'s (distorted) image, pixel centres at integers.
    camera:
        Intrinsics; its distortion is removed (``cv2.undistortPoints``) before casting.
    T_world_cam:
        Pose of the camera in the table frame.
    meshes:
        The scene in the table frame; ``meshes[0]`` is the work object.

    Returns
    -------
    points_world:
        (N, 3) float64 first hits in the table frame, metres (NaN where a ray meets nothing).
    on_object:
        (N,) bool: the first hit is on the work object, on a face turned up (not a side wall).
    """
    xy = undistort_pixels(pixels_rgb, camera.K, camera.dist_array)
    rays_cam = np.column_stack([xy, np.ones(xy.shape[0])])
    dirs = rotate(rays_cam, T_world_cam.rotation)
    origin = T_world_cam.translation
    scene, lut = build_scene(meshes)
    ans = cast(scene, np.broadcast_to(origin, dirs.shape), dirs)
    t = ans["t_hit"].astype(np.float64)
    hit = np.isfinite(t)
    gid = ans["geometry_ids"].astype(np.int64)
    mesh_index = np.where(hit, lut[np.where(hit, gid, 0)], -1)
    normals = ans["primitive_normals"].astype(np.float64)
    normals[np.sum(normals * dirs, axis=1) > 0] *= -1  # facing the camera
    with np.errstate(invalid="ignore"):
        points = origin + dirs * np.where(hit, t, np.nan)[:, None]
    on_object = hit & (mesh_index == 0) & (normals[:, 2] >= MIN_TOP_NORMAL_Z)
    return points, on_object


def resample_surface_path(points_world: F64, spacing_m: float = DRAWN_SPACING_M) -> tuple[F64, float]:
    """(M, 3) points at a regular ``spacing_m`` (m) along a surface polyline (N, 3) m, and its length (m).

    The first and last points are kept; the spacing is the length divided evenly.
    """
    seg = np.linalg.norm(np.diff(points_world, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s[-1])
    n = max(2, int(np.ceil(length / spacing_m)) + 1)
    si = np.linspace(0.0, length, n)
    return np.stack([np.interp(si, s, points_world[:, k]) for k in range(3)], axis=1), length


def drawn_stroke(
    pixels_rgb: ArrayLike,
    camera: CameraModel,
    T_world_cam: Transform,  # noqa: N803
    meshes: list[Mesh],
    *,
    spacing_m: float = DRAWN_SPACING_M,
    min_length_m: float = MIN_DRAWN_LENGTH_M,
) -> DrawnStroke:
    """Map a polyline drawn on the RGB image onto the work object.

    Parameters
    ----------
    pixels_rgb:
        (N, 2) float64 drawn polyline in the RGB image: (column, row), pixel centres at
        integers, in drawing order.
    camera, T_world_cam:
        The RGB camera (with distortion) and its pose in the table frame.
    meshes:
        The static scene in the table frame, ``meshes[0]`` the work object.
    spacing_m:
        Spacing of the result along the surface, metres.
    min_length_m:
        Shortest accepted stroke along the surface, metres.

    Pixels that miss the object at the drawing's start and end are dropped (a drag that begins
    or ends just beside the object); the segments between the drawn pixels are filled in, so a
    stroke that leaves the object in between is rejected.

    Raises
    ------
    DrawingError
        Too few pixels, no pixel on the object, a stroke that leaves the object on its way, or
        one shorter than ``min_length_m`` on the surface. The message says which.
    """
    uv = _as_pixels(pixels_rgb)
    dense = densify_pixels(uv)
    if dense.shape[0] < MIN_DRAWN_PIXELS:
        raise DrawingError(
            f"the drawing has too few points ({uv.shape[0]} pixel(s)): press on the object, "
            "drag along the path and release"
        )
    points, on = cast_pixels(dense, camera, T_world_cam, meshes)
    idx = np.flatnonzero(on)
    if idx.size == 0:
        raise DrawingError("the drawing does not touch the work object: draw over the object")
    first, last = int(idx[0]), int(idx[-1])
    gap = np.flatnonzero(~on[first : last + 1])
    if gap.size:
        col, row = dense[first + int(gap[0])]
        raise DrawingError(
            f"the drawing leaves the work object near pixel ({col:.0f}, {row:.0f}): "
            "draw a stroke that stays on the object"
        )
    if last - first + 1 < MIN_DRAWN_PIXELS:
        raise DrawingError("the drawing has too few points on the work object")
    surface = points[first : last + 1]
    resampled, length = resample_surface_path(surface, spacing_m)
    if length < min_length_m:
        raise DrawingError(
            f"the drawn stroke is {1e3 * length:.0f} mm long on the object; "
            f"draw at least {1e3 * min_length_m:.0f} mm"
        )
    in_cam = T_world_cam.inverse().apply(resampled)
    uv_out, _ = camera.project(in_cam)
    return DrawnStroke(
        polyline_object_m=resampled[:, :2].copy(),
        points_world_m=resampled,
        pixels_rgb=uv_out,
        length_m=length,
        points_rgb_m=in_cam,
    )


def drawn_stroke_for_config(
    pixels_rgb: ArrayLike,
    config: SimulationConfig,
    image_size: tuple[int, int] | None = None,
    *,
    target: DrawingTarget | None = None,
) -> DrawnStroke:
    """:func:`drawn_stroke` on the RGB camera of the cell ``config`` describes.

    ``image_size`` (width, height) is the size of the image the pixels were drawn on (None:
    the camera's); pixels are scaled to the camera's size when it differs, and the result's
    ``pixels_rgb`` back to the image's. ``target`` reuses a :class:`DrawingTarget` built for
    the same config.
    """
    target = target or DrawingTarget.from_config(config)
    uv = _as_pixels(pixels_rgb)
    cam = target.camera
    if image_size is None or tuple(image_size) == (cam.width, cam.height):
        return drawn_stroke(uv, cam, target.T_world_rgb, target.meshes)
    # pixel centres at integers: the image edges are at -0.5 and size - 0.5
    scale = np.array([cam.width / image_size[0], cam.height / image_size[1]], dtype=np.float64)
    stroke = drawn_stroke((uv + 0.5) * scale - 0.5, cam, target.T_world_rgb, target.meshes)
    return replace(stroke, pixels_rgb=(stroke.pixels_rgb + 0.5) / scale - 0.5)


__all__ = [
    "DRAWN_SPACING_M",
    "MIN_DRAWN_LENGTH_M",
    "DrawingError",
    "DrawingTarget",
    "DrawnStroke",
    "cast_pixels",
    "drawing_key",
    "drawn_stroke",
    "drawn_stroke_for_config",
]
