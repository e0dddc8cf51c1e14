"""Segmentation from the simulator's ground truth: per-pixel labels mapped onto the cloud."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud


def truth_labels(cloud: FusedCloud, pixel_labels: NDArray[np.integer]) -> NDArray[np.int8]:
    """The :class:`~thermoteach_app.core.frames.Label` of each cloud point from a label image.

    Parameters
    ----------
    cloud:
        The fused cloud; ``cloud.pixel_index`` is each point's flat depth-pixel index.
    pixel_labels:
        (H, W) int8 labels of the depth image (``FrameTruth.labels``).

    Returns
    -------
    (N,) int8 labels, one per cloud point.
    """
    lab = np.asarray(pixel_labels)
    if lab.ndim != 2:
        raise ValueError(f"truth labels must be an (H, W) image, got shape {lab.shape}")
    flat = lab.reshape(-1)
    if len(cloud) and (cloud.pixel_index.min() < 0 or cloud.pixel_index.max() >= flat.size):
        raise ValueError(
            f"cloud pixel indices reach {int(cloud.pixel_index.max())}, outside the {lab.shape} label image"
        )
    return flat[cloud.pixel_index].astype(np.int8)
