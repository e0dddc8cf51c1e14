"""Hand/object segmentation of a fused cloud (paper module 1, last step).

One entry point, :func:`segment`, dispatches to a method: ``"classical"`` (temperature, colour
and geometry against a static background model: :mod:`.classical`) or ``"truth"`` (the
simulator's per-pixel labels: :mod:`.truth`). A learned segmenter (RandLA-Net) goes behind the
same function later.
"""

from thermoteach_app.core.segmentation.classical import (
    BackgroundModel,
    ClassicalSegmentationConfig,
    ClassicalSegmenter,
    skin_colour_mask,
)
from thermoteach_app.core.segmentation.dispatch import SEGMENTATION_METHODS, segment
from thermoteach_app.core.segmentation.truth import truth_labels

__all__ = [
    "SEGMENTATION_METHODS",
    "BackgroundModel",
    "ClassicalSegmentationConfig",
    "ClassicalSegmenter",
    "segment",
    "skin_colour_mask",
    "truth_labels",
]
