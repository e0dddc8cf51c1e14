"""The XYZ-RGB-T cloud of a frame (paper module 1): back-project, project, z-buffer, sample.

Steps (docs/fusion.md):

1. Back-project the valid depth pixels (the depth camera's frame is ``"sensor"``) with the
   depth camera's cached unit-depth rays.
2. For the RGB and the thermal camera: transform the points with ``T_<cam>_sensor`` and
   project them with the camera's distortion; splat their camera depths into a min-depth
   image (z-buffer) dilated by a small footprint; a point is visible when its depth is within
   ``max(3 mm, 0.4 % z)`` plus a slope term (capped at 10 mm) of the nearest depth around its
   pixel. With a region, points in a margin around it take part as occluders.
3. Sample colour and temperature bilinearly at the visible points, leaving out the taps that
   see a nearer surface. Hidden points and points outside the image get NaN temperature,
   zero colour and a False validity flag.

Colour is sampled bilinearly like temperature (rounded to uint8): the RGB camera has about one
pixel per depth point, so nearest-neighbour sampling would alias its texture onto the cloud.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import Frame, FusedCloud, Rig
from thermoteach_app.core.fusion.config import FusionConfig, PixelBox, Region
from thermoteach_app.core.fusion.ops import (
    _kernels,
    auto_splat_radius,
    backproject_region,
    camera_params,
    camera_rays,
    grow_box,
    region_box,
)
from thermoteach_app.core.geometry import CameraModel


@dataclass(frozen=True)
class _Grid:
    """Back-projected points of a box: the region's [0, n) first, then the occluder candidates."""

    xyz: NDArray[np.float64]
    depth_slope_rel: NDArray[np.float32]
    n: int


class _ZBuffer:
    """A camera's z-buffer images, kept between frames: only the last frame's box is reset."""

    def __init__(self, camera: CameraModel) -> None:
        self.raw = np.full((camera.height, camera.width), np.inf, np.float32)
        self.filtered = np.full((camera.height, camera.width), np.inf, np.float32)
        self._dirty = PixelBox(0, 0, 0, 0)

    def build(self, uv: NDArray[np.float32], z: NDArray[np.float32], radius: int) -> NDArray[np.float32]:
        """Splat the points and min-filter them; valid at every pixel within 1 + radius of a splat.

        The filtered image is left stale outside the box it was computed in: the samplers only
        read pixels within one pixel of a splatted point.
        """
        k = _kernels()
        d = self._dirty
        self.raw[d.row0 : d.row1, d.col0 : d.col1] = np.inf
        self._dirty = PixelBox(*k.splat_min(uv, z, self.raw))
        if radius <= 0:
            return self.raw
        k.min_filter_into(self.raw, radius, *self._dirty, self.filtered)
        return self.filtered


class Fuser:
    """Fuses frames of one rig; holds the rig, the configuration and the per-camera caches.

    Not thread-safe (it reuses its z-buffer images): use one Fuser per thread.

    Parameters
    ----------
    rig:
        Intrinsics and extrinsics of the depth, RGB and thermal cameras.
    config:
        Fusion parameters; defaults of :class:`FusionConfig` when None.
    """

    def __init__(self, rig: Rig, config: FusionConfig | None = None) -> None:
        self.rig = rig
        self.config = config or FusionConfig()
        self._params_rgb = camera_params(rig.T_rgb_sensor, rig.rgb_camera)
        self._params_thermal = camera_params(rig.T_thermal_sensor, rig.thermal_camera)
        self._radius = {
            cam.name: (
                self.config.splat_radius_px
                if self.config.splat_radius_px is not None
                else auto_splat_radius(cam, rig.depth_camera, self.config.oblique_factor)
            )
            for cam in (rig.rgb_camera, rig.thermal_camera)
        }
        baselines = [
            np.linalg.norm(rig.T_sensor_rgb.translation),
            np.linalg.norm(rig.T_sensor_thermal.translation),
        ]
        self._baseline_m = float(max(baselines))
        self._zbuffers = {cam.name: _ZBuffer(cam) for cam in (rig.rgb_camera, rig.thermal_camera)}
        camera_rays(rig.depth_camera)  # build the ray cache now, not in the first live frame

    def splat_radius_px(self, camera_name: str) -> int:
        """Radius of the z-buffer footprint used for camera ``"rgb"`` or ``"thermal"``, pixels."""
        return int(self._radius[camera_name])

    def occluder_margin_px(self, depth_m: NDArray[np.floating], box: PixelBox) -> int:
        """Depth pixels to grow a region's box by, to include occluders standing in front of it.

        An occluder at height ``h`` in front of a point at depth ``z`` appears shifted by
        ``f * b * (1 / (z - h) - 1 / z)`` depth pixels between the depth camera and a camera
        at baseline ``b``; ``z`` is the region's nearest depth.
        """
        if self.config.occluder_margin_px is not None:
            return int(self.config.occluder_margin_px)
        sub = depth_m[box.row0 : box.row1, box.col0 : box.col1]
        finite = sub[np.isfinite(sub) & (sub > 0)]
        if finite.size == 0:
            return 0
        z = float(finite.min())
        near = max(z - self.config.occluder_max_height_m, 0.25 * z)
        f = max(self.rig.depth_camera.fx, self.rig.depth_camera.fy)
        return int(math.ceil(f * self._baseline_m * (1.0 / near - 1.0 / z)))

    def _check_frame(self, frame: Frame) -> None:
        rig = self.rig
        for field, arr, cam in (
            ("depth_m", frame.depth_m, rig.depth_camera),
            ("rgb", frame.rgb, rig.rgb_camera),
            ("thermal_c", frame.thermal_c, rig.thermal_camera),
        ):
            if arr.shape[:2] != (cam.height, cam.width):
                raise ValueError(
                    f"frame {frame.index}: {field} is {arr.shape[1]}x{arr.shape[0]} px but the rig's "
                    f"{cam.name} camera is {cam.width}x{cam.height}"
                )

    def _sample(
        self, grid: _Grid, camera: CameraModel, params: tuple[float, ...], image: NDArray[np.generic]
    ) -> tuple[NDArray[np.generic], NDArray[np.bool_]]:
        """Visibility (n,) and bilinear values ((n,) float32 or (n, 3) uint8) of the region's points."""
        k = _kernels()
        cfg = self.config
        radius = self._radius[camera.name]
        m = grid.xyz.shape[0]
        # float32 halves the memory traffic; 1e-4 px and 0.1 um of rounding at 1 m.
        uv = np.empty((m, 2), np.float32)
        z = np.empty(m, np.float32)
        k.project(grid.xyz, params, uv, z)
        zbuf = self._zbuffers[camera.name].build(uv, z, radius)
        scale = 0.0
        if cfg.slope_aware:
            # The nearest depth in the footprint can lie (radius + 1) px away per axis; 1.25
            # allows for the change of viewpoint between the depth camera and this camera.
            reach = 1.25 * math.sqrt(2.0) * (radius + 1)
            scale = reach * self.rig.depth_camera.fx / camera.fx
        n = grid.n
        valid = np.empty(n, np.bool_)
        args = (cfg.depth_tolerance_abs_m, cfg.depth_tolerance_rel, grid.depth_slope_rel, scale)
        if image.ndim == 2:
            values = np.empty(n, np.float32)
            k.sample_scalar(uv, z, n, zbuf, True, *args, cfg.slope_tolerance_cap_m, image, values, valid)
        else:
            values = np.empty((n, 3), np.uint8)
            k.sample_rgb(uv, z, n, zbuf, True, *args, cfg.slope_tolerance_cap_m, image, values, valid)
        return values, valid

    def fuse(self, frame: Frame, region: Region | None = None) -> FusedCloud:
        """The XYZ-RGB-T cloud of ``frame``, restricted to the depth pixels of ``region``.

        Parameters
        ----------
        frame:
            A synchronized capture whose image sizes match the rig's cameras.
        region:
            None for the whole depth image, a :class:`PixelBox` or an (H, W) bool mask. Points
            outside it are not returned, but those within the occluder margin still hide
            what lies behind them in the z-buffers.

        Returns
        -------
        FusedCloud
            One point per valid depth pixel of the region (row-major order), with
            ``pixel_index`` the flat depth-pixel index and ``labels`` None.
        """
        self._check_frame(frame)
        if self.config.num_threads is None:
            return self._fuse(frame, region)
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(min(self.config.num_threads, numba.config.NUMBA_NUM_THREADS))
        try:
            return self._fuse(frame, region)
        finally:
            numba.set_num_threads(before)

    def _fuse(self, frame: Frame, region: Region | None) -> FusedCloud:
        rig = self.rig
        shape = (rig.depth_camera.height, rig.depth_camera.width)
        box, mask = region_box(region, shape)
        if box.row1 <= box.row0:
            return _empty_cloud(frame.time_s)
        outer = box if region is None else grow_box(box, self.occluder_margin_px(frame.depth_m, box), shape)
        xyz_all, pix_all, slope, n = backproject_region(frame.depth_m, rig.depth_camera, outer, box, mask)
        grid = _Grid(xyz_all, slope, n)
        thermal = np.ascontiguousarray(frame.thermal_c, dtype=np.float32)
        temperature, t_valid = self._sample(grid, rig.thermal_camera, self._params_thermal, thermal)
        rgb, c_valid = self._sample(grid, rig.rgb_camera, self._params_rgb, np.ascontiguousarray(frame.rgb))
        return FusedCloud(
            xyz=xyz_all[: grid.n],
            rgb=rgb,
            temperature_c=temperature,
            rgb_valid=c_valid,
            thermal_valid=t_valid,
            pixel_index=pix_all[: grid.n],
            labels=None,
            time_s=frame.time_s,
        )


def _empty_cloud(time_s: float) -> FusedCloud:
    return FusedCloud(
        xyz=np.empty((0, 3)),
        rgb=np.empty((0, 3), np.uint8),
        temperature_c=np.empty(0, np.float32),
        rgb_valid=np.empty(0, np.bool_),
        thermal_valid=np.empty(0, np.bool_),
        pixel_index=np.empty(0, np.int64),
        time_s=time_s,
    )


_FUSERS: list[Fuser] = []


def fuse_frame(
    frame: Frame, rig: Rig, *, region: Region | None = None, config: FusionConfig | None = None
) -> FusedCloud:
    """The XYZ-RGB-T cloud of ``frame`` seen with ``rig`` (see :meth:`Fuser.fuse`).

    Keeps the :class:`Fuser` of the last few (rig, config) pairs (the rig matched by identity:
    it holds arrays), so that repeated calls reuse the depth camera's rays.
    """
    cfg = config or FusionConfig()
    for fuser in _FUSERS:
        if fuser.rig is rig and fuser.config == cfg:
            return fuser.fuse(frame, region)
    fuser = Fuser(rig, cfg)
    _FUSERS.insert(0, fuser)
    del _FUSERS[4:]
    return fuser.fuse(frame, region)
