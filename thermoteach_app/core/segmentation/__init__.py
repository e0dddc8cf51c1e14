"""Hand/object segmentation of a fused cloud (paper module 1, last step).

One entry point, :func:`segment`, dispatches to a method: ``"classical"`` (temperature, colour
and geometry against a static background model: :mod:`.classical`) or ``"truth"`` (the
simulator's per-pixel labels: :mod:`.truth`) or ``"network"`` (a RandLA-Net on the XYZ-RGB-T
cloud: :mod:`.network`, trained by :mod:`.training` on the simulated cell; torch is imported
only when it runs).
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
