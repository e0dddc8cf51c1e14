"""The one segmentation entry point: :func:`segment`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud
from thermoteach_app.core.segmentation.classical import ClassicalSegmenter
from thermoteach_app.core.segmentation.truth import truth_labels

if TYPE_CHECKING:
    from thermoteach_app.core.segmentation.network.inference import SegmentationModel

#: The methods :func:`segment` knows.
SEGMENTATION_METHODS: tuple[str, ...] = ("classical", "truth", "network")


def segment(
    cloud: FusedCloud,
    method: str = "classical",
    *,
    truth_pixel_labels: NDArray[np.integer] | None = None,
    segmenter: ClassicalSegmenter | None = None,
    model: SegmentationModel | str | Path | None = None,
    device: str = "cpu",
) -> NDArray[np.int8]:
    """Hand/object labels (:class:`~thermoteach_app.core.frames.Label`) of each point of ``cloud``.

    Parameters
    ----------
    cloud:
        A fused cloud (sensor frame).
    method:
        ``"classical"``: temperature, colour and geometry (pass the stream's ``segmenter`` so that
        its background model grows frame by frame; without one, a fresh segmenter uses colour and
        temperature only). ``"truth"``: the simulator's labels, ``truth_pixel_labels`` required.
        ``"network"``: the RandLA-Net (:mod:`.network`): hand, object and background from one
        frame, no history.
    truth_pixel_labels:
        (H, W) label image of the depth camera (``FrameTruth.labels``), for ``"truth"``.
    segmenter:
        The stream's :class:`ClassicalSegmenter`, for ``"classical"``.
    model:
        For ``"network"``: a loaded :class:`~.network.SegmentationModel`, the path of a weights
        file, or None for the shipped weights (``resources/models/segmenter_xyzrgbt.pt``).
    device:
        For ``"network"``: ``"cpu"`` or ``"cuda"`` (used when available, never required).

    Returns
    -------
    (N,) int8 labels.
    """
    if method == "truth":
        if truth_pixel_labels is None:
            raise ValueError(
                "segmentation 'truth' needs the frame's ground-truth labels (none in this source)"
            )
        return truth_labels(cloud, truth_pixel_labels)
    if method == "classical":
        return (segmenter or ClassicalSegmenter())(cloud)
    if method == "network":
        # torch is imported only when the network is asked for
        from thermoteach_app.core.segmentation.network.inference import segment_network

        return segment_network(cloud, model, device)
    raise ValueError(
        f"unknown segmentation method {method!r}; choose one of {', '.join(SEGMENTATION_METHODS)}"
    )
