"""The input pyramid of RandLA-Net, built outside the graph with scipy's ``cKDTree``.

Random downsampling is a random permutation of the points made once: level ``i + 1`` is the
first ``N_i // ratio`` points of level ``i``, so no index has to be remapped between levels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class Pyramid:
    """Neighbour and sampling indices of one point set (see :class:`~.model.RandLANet`).

    Attributes
    ----------
    order:
        (N0,) the random permutation: row ``j`` of every level-0 array is input point
        ``order[j]``.
    xyz:
        Per level, (N_i, 3) float32 coordinates (already permuted).
    neigh, pool, up:
        Per level, (N_i, K), (N_{i+1}, K) and (N_i,) int64 indices.
    """

    order: NDArray[np.int64]
    xyz: list[NDArray[np.float32]]
    neigh: list[NDArray[np.int64]]
    pool: list[NDArray[np.int64]]
    up: list[NDArray[np.int64]]


def level_sizes(n: int, levels: int, ratio: int) -> list[int]:
    """Points per level, ``N_0 = n`` and ``N_{i+1} = max(N_i // ratio, 1)``, levels + 1 entries."""
    sizes = [int(n)]
    for _ in range(levels):
        sizes.append(max(sizes[-1] // ratio, 1))
    return sizes


def _knn(
    tree_xyz: NDArray[np.float32], query: NDArray[np.float32], k: int, workers: int = 1
) -> NDArray[np.int64]:
    from scipy.spatial import cKDTree

    kk = min(k, len(tree_xyz))
    _, idx = cKDTree(tree_xyz).query(query, k=kk, workers=workers)
    idx = np.asarray(idx, dtype=np.int64).reshape(len(query), kk)
    if kk < k:  # fewer points than neighbours: repeat the nearest ones
        idx = np.concatenate([idx, np.repeat(idx[:, :1], k - kk, axis=1)], axis=1)
    return idx


def build_pyramid(
    xyz: NDArray[np.floating],
    levels: int,
    k: int,
    ratio: int,
    rng: np.random.Generator,
    workers: int = 1,
) -> Pyramid:
    """The neighbour, pooling and upsampling indices of every level for one point set.

    Parameters
    ----------
    xyz:
        (N, 3) coordinates, any unit (the network's normalised ones), N >= 1.
    levels, k, ratio:
        Depth, neighbours per point and downsampling factor of the network.
    rng:
        Source of the random downsampling.
    workers:
        Threads of the neighbour queries (``cKDTree.query``): 1 where pyramids are built in
        parallel processes (training), the torch thread count at inference.
    """
    pts = np.asarray(xyz, dtype=np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"build_pyramid: need (N, 3) points with N >= 1, got {pts.shape}")
    order = rng.permutation(len(pts)).astype(np.int64)
    pts = pts[order]
    sizes = level_sizes(len(pts), levels, ratio)
    out = Pyramid(order, [], [], [], [])
    for i in range(levels):
        cur = pts[: sizes[i]]
        neigh = _knn(cur, cur, k, workers)
        out.xyz.append(cur)
        out.neigh.append(neigh)
        out.pool.append(neigh[: sizes[i + 1]])
        out.up.append(_knn(pts[: sizes[i + 1]], cur, 1, workers)[:, 0])
    return out


def to_tensors(pyramids: list[Pyramid], device: str = "cpu") -> tuple[list, list, list, list]:  # type: ignore[type-arg]
    """Stack same-sized pyramids into the batched tensors :class:`~.model.RandLANet` takes."""
    import torch

    levels = len(pyramids[0].xyz)

    def stack(attr: str, i: int) -> torch.Tensor:
        return torch.from_numpy(np.stack([getattr(p, attr)[i] for p in pyramids])).to(device)

    return tuple([stack(a, i) for i in range(levels)] for a in ("xyz", "neigh", "pool", "up"))  # type: ignore[return-value]
