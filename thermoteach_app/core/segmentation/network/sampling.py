"""Voxel subsampling of a cloud and carrying labels back to every point.

The network sees a cloud at a fixed density whatever the sensor's resolution: one point per
occupied voxel (grid subsampling, as Open3D-ML and the RandLA-Net authors prepare their
data), at most a given number of them. Each point of the full cloud then takes the label of
the representative of its voxel, or, where that representative was dropped by the cap, of
its nearest kept representative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Up to this many voxels in the cloud's bounding box, a dense grid replaces the sort.
DENSE_GRID_CELLS = 16_000_000


@dataclass(frozen=True)
class VoxelSample:
    """A voxel subsample of N points.

    Attributes
    ----------
    keep:
        (M,) int64 indices of the kept representatives into the N points.
    carrier:
        (N,) int64 for every point, the position in ``keep`` whose label it takes.
    """

    keep: NDArray[np.int64]
    carrier: NDArray[np.int64]

    def carry(self, labels: NDArray[np.generic]) -> NDArray[np.generic]:
        """Labels of the M kept points -> labels of all N points."""
        return labels[self.carrier]


def voxel_sample(
    xyz: NDArray[np.floating], voxel_m: float, max_points: int, rng: np.random.Generator
) -> VoxelSample:
    """One point per occupied voxel of edge ``voxel_m``, at most ``max_points`` of them.

    Parameters
    ----------
    xyz:
        (N, 3) points, metres, N >= 1.
    voxel_m:
        Voxel edge, metres.
    max_points:
        Cap on the representatives; beyond it a random subset is kept and the points of the
        dropped voxels are carried by their nearest kept representative (cKDTree).
    rng:
        Chooses the representatives kept under the cap.
    """
    pts = np.asarray(xyz, dtype=np.float64)
    n = len(pts)
    if n == 0:
        return VoxelSample(np.empty(0, np.int64), np.empty(0, np.int64))
    if voxel_m <= 0 or max_points < 1:
        raise ValueError(f"voxel_sample: need voxel_m > 0 and max_points >= 1, got {voxel_m}, {max_points}")
    cell = np.floor((pts - pts.min(axis=0)) / voxel_m).astype(np.int64)
    dims = cell.max(axis=0) + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    n_cells = int(dims[0] * dims[1] * dims[2])
    if n_cells <= DENSE_GRID_CELLS:
        # no sort: a dense grid of voxels, each taking the last point written into it
        grid = np.full(n_cells, -1, np.int64)
        grid[key] = np.arange(n, dtype=np.int64)
        occupied = np.flatnonzero(grid >= 0)
        reps = grid[occupied]
        slot = np.empty(n_cells, np.int64)
        slot[occupied] = np.arange(len(occupied))
        carrier = slot[key]
    else:
        _, first, carrier = np.unique(key, return_index=True, return_inverse=True)
        reps = first.astype(np.int64)
        carrier = carrier.astype(np.int64).reshape(-1)
    if len(reps) <= max_points:
        return VoxelSample(reps, carrier)
    chosen = np.sort(rng.choice(len(reps), size=max_points, replace=False))
    slot = np.full(len(reps), -1, np.int64)
    slot[chosen] = np.arange(max_points)
    carrier = slot[carrier]
    lost = np.flatnonzero(carrier < 0)
    if len(lost):
        from scipy.spatial import cKDTree

        _, nn = cKDTree(pts[reps[chosen]]).query(pts[lost], k=1, workers=1)
        carrier[lost] = nn
    return VoxelSample(reps[chosen], carrier)


def box_mask(xyz: NDArray[np.floating], inside: NDArray[np.floating], margin_m: float) -> NDArray[np.bool_]:
    """(N,) which points lie in the axis-aligned box of ``inside`` (M, 3) grown by ``margin_m``."""
    if len(inside) == 0:
        return np.zeros(len(xyz), bool)
    lo = inside.min(axis=0) - margin_m
    hi = inside.max(axis=0) + margin_m
    return np.all((xyz >= lo) & (xyz <= hi), axis=1)
