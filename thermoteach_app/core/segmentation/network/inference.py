"""Network segmentation of a fused cloud: a trained RandLA-Net and the region-of-interest strategy.

A full-resolution frame has a million points, most of them table. The network runs twice,
each time on a voxel subsample (:mod:`.sampling`) at the density it was trained for:

1. the whole cloud at ``coarse_voxel_m`` (8 mm, at most 16k points): background, object and
   a rough hand;
2. the points inside the box around the rough hand grown by ``roi_margin_m`` (45 mm), at
   ``roi_voxel_m`` (2 mm, at most 32k points): the hand's boundary.

Every point of the full cloud takes the label of its voxel's representative (inside the box
from pass 2, elsewhere from pass 1), or of the nearest one where the cap dropped it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud, Label
from thermoteach_app.core.segmentation.network.features import (
    FEATURE_SETS,
    ambient_estimate_c,
    check_feature_set,
    point_features,
)
from thermoteach_app.core.segmentation.network.graph import build_pyramid, to_tensors
from thermoteach_app.core.segmentation.network.model import RandLANet, RandLANetConfig, fold_batch_norm
from thermoteach_app.core.segmentation.network.sampling import box_mask, voxel_sample
from thermoteach_app.core.segmentation.network.weights import SHIPPED_WEIGHTS, WeightsError, read_weights


@dataclass(frozen=True)
class InferenceConfig:
    """How a cloud is subsampled for the network (see the module docstring).

    ``roi=False`` runs pass 1 only, on ``coarse_voxel_m`` and ``coarse_max_points``: set both to
    segment a whole cloud at one density (the benchmark's paper-sized configuration does).
    """

    coarse_voxel_m: float = 0.008
    coarse_max_points: int = 16384
    roi: bool = True
    roi_voxel_m: float = 0.002
    roi_max_points: int = 32768
    #: 45 mm: the coarse pass often misses the end of a touching finger, and a box grown by
    #: 30 mm around the rest cut the context the ROI pass needs to call the tip hand (the
    #: line bench, seed 101: no hand point within 12 mm of the contact in 8 of 50 frames;
    #: touch-down in the right frame on 2 of 10 strokes at 30 mm, 8 of 10 at 45, 9 at 60
    #: with a 41 mm outlier)
    roi_margin_m: float = 0.045
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class SegmentationModel:
    """A RandLA-Net with its feature set, metadata and inference parameters.

    Parameters
    ----------
    net:
        The network (its ``config.in_features`` must match ``features``).
    features:
        A feature set name (:data:`~.features.FEATURE_SETS`).
    metadata:
        The weights' metadata record (empty for an untrained model).
    inference:
        Subsampling parameters; default those of the metadata, else :class:`InferenceConfig`.
    device:
        ``"cpu"`` or ``"cuda"``; CUDA is used when asked and available, else the CPU.
    """

    def __init__(
        self,
        net: RandLANet,
        features: str,
        metadata: dict[str, Any] | None = None,
        inference: InferenceConfig | None = None,
        device: str = "cpu",
    ) -> None:
        n = check_feature_set(features)
        if net.config.in_features != n:
            raise ValueError(f"the network takes {net.config.in_features} features, {features!r} has {n}")
        self.metadata = dict(metadata or {})
        self.features = features
        if inference is None and "inference" in self.metadata:
            inference = InferenceConfig(**self.metadata["inference"])
        self.inference = inference or InferenceConfig()
        self.net = net.eval()
        #: predict with the batch norms folded into the linear maps (False: the trained graph as it is)
        self.fold_batch_norms = True
        self._folded: RandLANet | None = None
        self.device = "cpu"
        self.to(device)

    def to(self, device: str) -> SegmentationModel:
        """Move the network to ``device`` (``"cuda"`` only when available, else the CPU)."""
        import torch

        dev = "cuda" if str(device).startswith("cuda") and torch.cuda.is_available() else "cpu"
        self.net.to(dev)
        self.device = dev
        self._folded = None
        return self

    def weights_changed(self) -> None:
        """``net``'s weights were changed: the folded copy is made again at the next prediction."""
        self._folded = None

    def inference_net(self) -> RandLANet:
        """The network with its batch norms folded (:func:`~.model.fold_batch_norm`), made on first use.

        Made again after :meth:`to` and :meth:`weights_changed` (call it when ``net`` was
        trained further after a prediction, as the training's validation does).
        """
        if not self.fold_batch_norms:
            return self.net
        if self._folded is None:
            self._folded = fold_batch_norm(self.net).to(self.device)  # type: ignore[assignment]
        assert self._folded is not None
        return self._folded

    @classmethod
    def load(cls, path: str | Path, *, features: str | None = None, device: str = "cpu") -> SegmentationModel:
        """Load a weights file (:func:`~.weights.read_weights`); ``features`` checks the feature set."""
        state, meta = read_weights(path)
        if features is not None and features != meta["features"]:
            raise WeightsError(
                path,
                f"the weights take {meta['features']!r} ({FEATURE_SETS[meta['features']]} features), "
                f"not {features!r} ({FEATURE_SETS.get(features, '?')} features)",
            )
        try:
            net = RandLANet(RandLANetConfig.from_dict(meta["network"]))
            net.load_state_dict(state)
        except (RuntimeError, TypeError, ValueError, KeyError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise WeightsError(
                path, f"the weights do not fit the network in the metadata ({first[:120]})"
            ) from None
        return cls(net, meta["features"], meta, device=device)

    def predict(self, cloud: FusedCloud, ambient_c: float, seed: int = 0) -> NDArray[np.int8]:
        """Labels of every point of a (sub)cloud in one network pass (no subsampling).

        Parameters
        ----------
        cloud:
            The points (sensor frame).
        ambient_c:
            The scene's ambient estimate, C (:func:`~.features.ambient_estimate_c` of the whole cloud).
        seed:
            Seed of the random downsampling.
        """
        import torch

        if len(cloud) == 0:
            return np.empty(0, np.int8)
        cfg = self.net.config
        xyz, feats = point_features(cloud, self.features, ambient_c)
        # the neighbour queries on as many threads as torch has (the product's setting)
        pyr = build_pyramid(
            xyz, len(cfg.widths), cfg.k, cfg.ratio, np.random.default_rng(seed), torch.get_num_threads()
        )
        xs, ne, po, up = to_tensors([pyr], self.device)
        f = torch.from_numpy(feats[pyr.order][None]).to(self.device)
        with torch.inference_mode():
            logits = self.inference_net()(f, xs, ne, po, up)
        pred = logits[0].argmax(dim=1).cpu().numpy().astype(np.int8)
        out = np.empty(len(cloud), np.int8)
        out[pyr.order] = pred
        return out

    def segment(self, cloud: FusedCloud) -> NDArray[np.int8]:
        """(N,) int8 :class:`~thermoteach_app.core.frames.Label` of every point (two passes)."""
        n = len(cloud)
        if n == 0:
            return np.empty(0, np.int8)
        inf = self.inference
        rng = np.random.default_rng(inf.seed)
        ambient = ambient_estimate_c(cloud)
        coarse = voxel_sample(cloud.xyz, inf.coarse_voxel_m, inf.coarse_max_points, rng)
        labels = coarse.carry(self.predict(cloud.subset(coarse.keep), ambient, inf.seed))
        if not inf.roi:
            return labels
        hand = labels == int(Label.HAND)
        if not hand.any():
            return labels
        self.refine_in_box(cloud, labels, cloud.xyz[hand], ambient, rng)
        return labels

    def refine_in_box(
        self,
        cloud: FusedCloud,
        labels: NDArray[np.int8],
        hand_xyz: NDArray[np.floating],
        ambient_c: float,
        rng: np.random.Generator,
    ) -> None:
        """Pass 2: label the points in the box around ``hand_xyz`` grown by ``roi_margin_m``, in place."""
        inf = self.inference
        roi = np.flatnonzero(box_mask(cloud.xyz, hand_xyz, inf.roi_margin_m))
        if len(roi) == 0:
            return
        fine = voxel_sample(cloud.xyz[roi], inf.roi_voxel_m, inf.roi_max_points, rng)
        sub = cloud.subset(roi[fine.keep])
        labels[roi] = fine.carry(self.predict(sub, ambient_c, inf.seed + 1))


class TrackingSegmenter:
    """The network on a stream from a static sensor: the whole-cloud pass only now and then.

    :meth:`SegmentationModel.segment` runs the coarse pass over the whole cloud to find the
    hand, then the fine pass in the box around it. In a stream the hand moves a few
    millimetres between frames and the rest of the scene does not move at all (the same
    assumption as the estimator's: a static sensor and work object), so between full passes
    the fine pass runs in the box around the previous frame's hand (grown by the same
    ``roi_margin_m``), and every other point keeps the label its depth pixel had at the last
    full pass (object or background; a pixel the hand covered then takes the label it last
    had without the hand, or background).

    A full pass runs on the first frame, every ``full_every`` frames, after a frame without a
    hand or with fewer than half the hand points of the frame before, after a frame whose hand
    came within ``edge_margin_m`` of the box's faces (it may reach beyond the box), and when
    the depth image grows (another sensor mode).

    Parameters
    ----------
    model:
        The segmentation model (default: the shipped weights).
    full_every:
        A full pass at least every this many frames (default 5: half a second at 10 Hz, in
        which a hand entering the view from outside the box is found).
    edge_margin_m:
        Hand points this near a face of the box ask for a full pass at the next frame.
        Default 15 mm: a third of the 45 mm margin, three frames of a hand moving 50 mm/s at
        10 Hz.
    """

    def __init__(
        self, model: SegmentationModel | None = None, full_every: int = 5, edge_margin_m: float = 0.015
    ) -> None:
        if full_every < 1:
            raise ValueError(f"full_every must be at least 1, got {full_every}")
        self.model = model or shipped_model()
        if not 0 <= edge_margin_m < self.model.inference.roi_margin_m:
            raise ValueError(
                f"edge_margin_m must lie in [0, roi_margin_m = {self.model.inference.roi_margin_m}), "
                f"got {edge_margin_m}"
            )
        self.full_every = int(full_every)
        self.edge_margin_m = float(edge_margin_m)
        #: the last non-hand label of each depth pixel (-1: never seen without the hand)
        self._static: NDArray[np.int8] | None = None
        #: the last frame's hand: its points' bounding box (2, 3) m and their number
        self._hand_box: NDArray[np.float64] | None = None
        self._hand_points = 0
        self._since_full = 0
        self._full_next = True
        self.full_passes = 0
        self.tracked_passes = 0

    def reset(self) -> None:
        """Forget the stream (the next frame gets a full pass)."""
        self._static = None
        self._hand_box = None
        self._full_next = True

    def __call__(self, cloud: FusedCloud) -> NDArray[np.int8]:
        """(N,) int8 labels of every point of the stream's next frame."""
        if len(cloud) == 0:
            self._full_next = True
            return np.empty(0, np.int8)
        pixels = cloud.pixel_index
        size = int(pixels.max()) + 1
        if self._static is None or len(self._static) < size:
            grown = np.full(size, -1, np.int8)
            if self._static is not None:
                grown[: len(self._static)] = self._static
                self._full_next = True  # a larger image than before: another sensor mode
            self._static = grown
        last = self._hand_box
        full = self._full_next or last is None or self._since_full + 1 >= self.full_every
        if full:
            labels = self.model.segment(cloud)
            self.full_passes += 1
            self._since_full = 0
        else:
            assert last is not None
            known = self._static[pixels]
            labels = np.where(known >= 0, known, int(Label.BACKGROUND)).astype(np.int8)
            rng = np.random.default_rng(self.model.inference.seed)
            self.model.refine_in_box(cloud, labels, last, ambient_estimate_c(cloud), rng)
            self.tracked_passes += 1
            self._since_full += 1
        hand = labels == int(Label.HAND)
        if full:
            self._static[pixels[~hand]] = labels[~hand]
        n_hand = int(np.count_nonzero(hand))
        self._full_next = n_hand == 0
        if n_hand == 0:
            self._hand_box = None
            return labels
        hand_xyz = cloud.xyz[hand]
        box = np.stack([hand_xyz.min(axis=0), hand_xyz.max(axis=0)])
        if not full and last is not None:
            # half the hand gone in one frame: it left the box (or the view), or the pass found
            # only stray points in a box without a hand
            halved = n_hand < 0.5 * self._hand_points
            # a face lies roi_margin_m beyond the last hand: a hand within edge_margin_m of it
            # grew that far in one frame and may reach beyond (a forearm that leaves the view
            # does not: its extent ends at the image)
            reach = self.model.inference.roi_margin_m - self.edge_margin_m
            grew = bool(np.any(box[0] < last[0] - reach) or np.any(box[1] > last[1] + reach))
            self._full_next = halved or grew
        self._hand_box, self._hand_points = box, n_hand
        return labels


_SHIPPED: dict[str, SegmentationModel] = {}


def shipped_model(device: str = "cpu") -> SegmentationModel:
    """The shipped XYZ-RGB-T model (loaded once per device)."""
    if device not in _SHIPPED:
        _SHIPPED[device] = SegmentationModel.load(SHIPPED_WEIGHTS, device=device)
    return _SHIPPED[device]


def segment_network(
    cloud: FusedCloud, model: SegmentationModel | str | Path | None = None, device: str = "cpu"
) -> NDArray[np.int8]:
    """Hand/object/background labels of every point from the network.

    Parameters
    ----------
    cloud:
        A fused cloud (sensor frame).
    model:
        A :class:`SegmentationModel`, the path of a weights file, or None for the shipped weights.
    device:
        ``"cpu"`` or ``"cuda"`` (used when available).

    Returns
    -------
    (N,) int8 labels (:class:`~thermoteach_app.core.frames.Label`).
    """
    if model is None:
        m = shipped_model(device)
    elif isinstance(model, SegmentationModel):
        m = model.to(device)
    else:
        m = SegmentationModel.load(model, device=device)
    return m.segment(cloud)
