"""Fusion of depth, colour and thermal images into the XYZ-RGB-T cloud (paper module 1).

See ``docs/fusion.md``. The public API:

* :func:`fuse_frame` / :class:`Fuser`: a :class:`~thermoteach_app.core.frames.Frame` and a
  :class:`~thermoteach_app.core.frames.Rig` to a :class:`~thermoteach_app.core.frames.FusedCloud`;
* :class:`FusionConfig`, :class:`PixelBox`, ``Region``;
* the building blocks in :mod:`thermoteach_app.core.fusion.ops`.
"""

from thermoteach_app.core.fusion.config import FusionConfig, PixelBox, Region
from thermoteach_app.core.fusion.fuser import Fuser, fuse_frame
from thermoteach_app.core.fusion.ops import (
    auto_splat_radius,
    camera_rays,
    depth_to_points_sensor,
    min_depth_image,
    project_to_camera,
    sample_bilinear,
    visible_mask_zbuffer,
)

__all__ = [
    "Fuser",
    "FusionConfig",
    "PixelBox",
    "Region",
    "auto_splat_radius",
    "camera_rays",
    "depth_to_points_sensor",
    "fuse_frame",
    "min_depth_image",
    "project_to_camera",
    "sample_bilinear",
    "visible_mask_zbuffer",
]
