"""Hand/object/background segmentation with a RandLA-Net on XYZ-RGB-T clouds (issue 12).

* :mod:`.model`: the network (:class:`RandLANet`, :class:`RandLANetConfig`);
* :mod:`.graph`: neighbour search and random downsampling outside the graph (cKDTree);
* :mod:`.features`: feature sets and their normalisation;
* :mod:`.sampling`: voxel subsampling and carrying labels back to every point;
* :mod:`.weights`: weights files with their metadata record;
* :mod:`.inference`: :class:`SegmentationModel` and :func:`segment_network` (two passes: the
  whole cloud coarsely, then the region around the hand finely) and
  :class:`TrackingSegmenter` (a stream: the fine pass around the last frame's hand, the whole
  cloud only now and then).

Training (which needs the simulator) lives in :mod:`thermoteach_app.core.segmentation.training`,
outside this package, so that inference never imports the simulator.
"""

from thermoteach_app.core.segmentation.network.features import (
    FEATURE_SETS,
    ambient_estimate_c,
    point_features,
)
from thermoteach_app.core.segmentation.network.inference import (
    InferenceConfig,
    SegmentationModel,
    TrackingSegmenter,
    segment_network,
    shipped_model,
)
from thermoteach_app.core.segmentation.network.model import RandLANet, RandLANetConfig
from thermoteach_app.core.segmentation.network.weights import (
    CLASS_NAMES,
    SHIPPED_WEIGHTS,
    WeightsError,
    read_weights,
    save_weights,
)

__all__ = [
    "CLASS_NAMES",
    "FEATURE_SETS",
    "SHIPPED_WEIGHTS",
    "InferenceConfig",
    "RandLANet",
    "RandLANetConfig",
    "SegmentationModel",
    "TrackingSegmenter",
    "WeightsError",
    "ambient_estimate_c",
    "point_features",
    "read_weights",
    "save_weights",
    "segment_network",
    "shipped_model",
]
