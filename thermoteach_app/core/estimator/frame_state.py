"""The state the contact estimator keeps for a touch frame until its region is decided.

A :class:`FrameState` holds frame j's anchor and the object points around it (the candidate
region's source), with what is derived from them once and reused at every attempt: their k-d
tree, the surface's point density, a robust quadratic of the surface, the points by depth pixel.
Lengths in metres, points in the 3D sensor frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from thermoteach_app.core.estimator.anchors import Anchor
from thermoteach_app.core.estimator.surface_gate import PixelDepths, reference_surface


@dataclass
class FrameState:
    """A touch frame awaiting its decision (see the module docstring)."""

    index: int
    time_s: float
    anchor: Anchor
    sphere_points: NDArray[np.float64]
    paired: bool = False
    tree: Any = None
    #: attempts to decide its region so far, and the earliest time of the next one (s)
    tries: int = 0
    next_try_s: float = -np.inf
    #: the fingertip was hidden in this frame: its anchor is predicted (``hidden_max_s``), with
    #: the direction of travel it was predicted along (unit, or None)
    predicted: bool = False
    travel: NDArray[np.float64] | None = None

    density: float | None = None
    #: the depth pixel of each of ``sphere_points`` (None: not given), and their ranges by
    #: pixel, built once (``surface_gate``)
    sphere_pixels: NDArray[np.int64] | None = None
    pixel_depths: PixelDepths | None = None

    surface: Any = None
    surface_fitted: bool = False
    #: the surface points within two finger radii of the anchor and their depth pixels (None:
    #: not kept), for the test of a fallback anchor (``fallback_behind_m``)
    under_points: NDArray[np.float64] | None = None
    under_pixels: NDArray[np.int64] | None = None

    def reference_surface(self) -> Any:
        """A robust quadratic fitted to ``sphere_points`` (None when too few), fitted once."""
        if not self.surface_fitted:
            self.surface = reference_surface(self.sphere_points)
            self.surface_fitted = True
        return self.surface

    def depths(self) -> PixelDepths | None:
        """``sphere_points`` by depth pixel (None without pixels)."""
        if self.pixel_depths is None and self.sphere_pixels is not None:
            self.pixel_depths = PixelDepths.of(self.sphere_points, self.sphere_pixels)
        return self.pixel_depths

    def sphere_tree(self) -> Any:
        """The k-d tree of ``sphere_points``, built once."""
        if self.tree is None:
            self.tree = cKDTree(self.sphere_points)
        return self.tree

    def surface_density(self) -> float:
        """Points per square metre of the surface around the anchor (:func:`surface_density_per_m2`)."""
        if self.density is None:
            self.density = surface_density_per_m2(self.sphere_points, self.sphere_tree)
        return self.density


def surface_density_per_m2(points: NDArray[np.float64], tree: Any = None) -> float:
    """Points per square metre of a surface sampled by ``points`` (N, 3; metres), 0 under 10 points.

    k / (pi d_k^2) with d_k the 8th neighbour's distance, the median over up to 200 points:
    unlike the nearest neighbour's spacing it sees a cloud thinned along one direction (a
    surface seen at 60 degrees has twice the spacing across the line of sight). ``tree`` is a
    ``cKDTree`` of the points, or a callable returning one (built here when None).
    """
    if len(points) < 10:
        return 0.0
    sample = points[np.random.default_rng(0).choice(len(points), min(200, len(points)), replace=False)]
    if tree is None:
        tree = cKDTree(points)
    elif callable(tree):
        tree = tree()
    d, _ = tree.query(sample, k=9)
    return float(8.0 / (np.pi * np.median(d[:, 8]) ** 2))
