"""Configuration of the fusion and the typed description of a depth-image region."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


class PixelBox(NamedTuple):
    """A box of depth pixels: rows ``[row0, row1)`` and columns ``[col0, col1)`` (half-open, like slices)."""

    row0: int
    row1: int
    col0: int
    col1: int


Region = PixelBox | NDArray[np.bool_]
"""The depth pixels to fuse: a :class:`PixelBox` or an (H, W) boolean mask of the depth image."""


@dataclass(frozen=True)
class FusionConfig:
    """Parameters of :func:`thermoteach_app.core.fusion.fuse_frame`.

    Attributes
    ----------
    depth_tolerance_abs_m:
        Absolute part of the visibility tolerance, metres. Default 3 mm: above the 3D sensor's
        depth noise at 1 m (sub-millimetre) plus the depth change across one camera pixel on a
        surface seen at up to about 50 degrees, and well below the height of an occluder that
        matters (a finger is 15 to 20 mm thick).
    depth_tolerance_rel:
        Relative part: the tolerance is ``max(abs, rel * z)`` with z the point's depth in that
        camera. Default 0.004 (4 mm at 1 m): the depth change within the z-buffer footprint
        grows with distance.
    slope_aware:
        Add to the tolerance the depth change of the point's own surface across the z-buffer
        footprint, estimated from its depth-image neighbours (see docs/fusion.md). Default True:
        without it, a surface seen obliquely by a low-resolution camera (the thermal camera's
        1.3 mm pixels) hides itself; at 60 degrees its depth changes by 2.3 mm per pixel.
    slope_tolerance_cap_m:
        Upper bound of that slope term, metres. Default 10 mm: below a finger's thickness
        (15 to 20 mm), so an occluder that far in front is always found, even on a steep
        surface or at the silhouette of a curved one.
    splat_radius_px:
        Radius of the minimum filter applied to the z-buffer, in camera pixels. None (default)
        chooses it per camera from the ratio of its focal length to the depth camera's, so that
        the footprint covers the gaps between the splatted points (see :func:`auto_splat_radius`).
    oblique_factor:
        Used by the automatic splat radius: how much sparser than on a fronto-parallel surface
        the points may fall in a camera image (surfaces turned away from the depth camera).
        Default 1.5 (surfaces up to 48 degrees from the depth camera's ray).
    occluder_margin_px:
        With a region, the z-buffers are built from the valid depth pixels of the region's
        bounding box grown by this many depth pixels, so that a hand just outside the region
        still hides what is behind it. None (default) derives it from the rig's baselines and
        ``occluder_max_height_m``; 0 uses the region's own points only.
    occluder_max_height_m:
        How far in front of the region's nearest point an occluder may stand and still be
        found by the automatic margin. Default 0.15 m: the hand of a finger touching the
        object (a flat hand is about 2 cm thick, a raised wrist 10 cm). It costs points: at
        1 m and a 0.1 m baseline, 0.15 m is a 36 px margin at full resolution.
    num_threads:
        Threads of the compiled loops (numba, set for the calling thread only, at most
        numba's thread count); None uses numba's default, all cores. Default 1: steady (a
        300k-point region in 37 to 39 ms on the loaded 2-core machine), while two threads took
        26 ms with both cores free but 60 to 80 ms when other work held them (the OpenMP
        workers spin and wait for a descheduled sibling), and the live app runs the sensor,
        the estimator and the UI next to the fusion.
        Raise it where cores are free.
    """

    depth_tolerance_abs_m: float = 0.003
    depth_tolerance_rel: float = 0.004
    slope_aware: bool = True
    slope_tolerance_cap_m: float = 0.010
    splat_radius_px: int | None = None
    oblique_factor: float = 1.5
    occluder_margin_px: int | None = None
    occluder_max_height_m: float = 0.15
    num_threads: int | None = 1

    def __post_init__(self) -> None:
        if not self.depth_tolerance_abs_m >= 0.0:
            raise ValueError(
                f"FusionConfig.depth_tolerance_abs_m must be >= 0, got {self.depth_tolerance_abs_m}"
            )
        if not self.depth_tolerance_rel >= 0.0:
            raise ValueError(f"FusionConfig.depth_tolerance_rel must be >= 0, got {self.depth_tolerance_rel}")
        if not self.slope_tolerance_cap_m >= 0.0:
            raise ValueError(
                f"FusionConfig.slope_tolerance_cap_m must be >= 0, got {self.slope_tolerance_cap_m}"
            )
        if self.splat_radius_px is not None and self.splat_radius_px < 0:
            raise ValueError(f"FusionConfig.splat_radius_px must be >= 0 or None, got {self.splat_radius_px}")
        if not self.oblique_factor >= 1.0:
            raise ValueError(f"FusionConfig.oblique_factor must be >= 1, got {self.oblique_factor}")
        if self.occluder_margin_px is not None and self.occluder_margin_px < 0:
            raise ValueError(
                f"FusionConfig.occluder_margin_px must be >= 0 or None, got {self.occluder_margin_px}"
            )
        if self.num_threads is not None and self.num_threads < 1:
            raise ValueError(f"FusionConfig.num_threads must be >= 1 or None, got {self.num_threads}")
        if not self.occluder_max_height_m >= 0.0:
            raise ValueError(
                f"FusionConfig.occluder_max_height_m must be >= 0, got {self.occluder_max_height_m}"
            )
