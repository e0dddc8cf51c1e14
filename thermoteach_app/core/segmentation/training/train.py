"""Training of the network segmentation on simulated point sets.

Per step, a batch of crops: each crop is the ``crop_points`` points nearest to a random centre
of one point set (half the centres on the hand), so that the crop keeps the density the
network sees at inference, as the RandLA-Net authors crop their scenes. Weighted cross
entropy (weights 1 / sqrt(class frequency)), Adam, learning rate decayed per epoch.
Validation runs the network on whole validation point sets (both kinds) and reports the
per-class IoU.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import Label
from thermoteach_app.core.segmentation.network.features import point_features
from thermoteach_app.core.segmentation.network.graph import build_pyramid, to_tensors
from thermoteach_app.core.segmentation.network.inference import SegmentationModel
from thermoteach_app.core.segmentation.network.model import RandLANet, RandLANetConfig
from thermoteach_app.core.segmentation.network.weights import CLASS_NAMES
from thermoteach_app.core.segmentation.training.data import PointSet


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation parameters.

    Attributes
    ----------
    epochs:
        Passes over the training point sets (one crop of each per pass).
    batch_size, crop_points:
        Crops per step and points per crop.
    lr, lr_decay:
        Adam's initial learning rate and its factor per epoch.
    max_minutes:
        Stop after this much wall time (the epoch in progress ends); None: no limit.
    seed:
        Seed of the crops, the augmentation and the initial weights.
    threads:
        torch CPU threads.
    """

    epochs: int = 20
    batch_size: int = 4
    crop_points: int = 8192
    lr: float = 0.01
    lr_decay: float = 0.9
    max_minutes: float | None = None
    seed: int = 0
    threads: int = 2

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def iou_per_class(
    pred: NDArray[np.integer], truth: NDArray[np.integer], n_classes: int = 3
) -> NDArray[np.float64]:
    """(n_classes,) intersection over union of each class (NaN for a class absent from both)."""
    out = np.full(n_classes, np.nan)
    for c in range(n_classes):
        p, t = pred == c, truth == c
        union = int(np.sum(p | t))
        if union:
            out[c] = np.sum(p & t) / union
    return out


def _crop(s: PointSet, n: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices of the n points of ``s`` nearest to a random centre (repeated when ``s`` is smaller)."""
    m = len(s.xyz)
    if m <= n:
        return np.concatenate([np.arange(m), rng.integers(0, m, n - m)]).astype(np.int64)
    hand = np.flatnonzero(s.labels == int(Label.HAND))
    centre = s.xyz[rng.choice(hand) if len(hand) and rng.random() < 0.5 else rng.integers(m)]
    d = np.sum((s.xyz - centre) ** 2, axis=1)
    return np.argpartition(d, n - 1)[:n].astype(np.int64)


def _batch(
    sets: Sequence[PointSet], features: str, net_cfg: RandLANetConfig, n: int, rng: np.random.Generator
) -> tuple[Any, ...]:
    import torch

    feats, labels, pyrs = [], [], []
    for s in sets:
        idx = _crop(s, n, rng)
        cloud = s.cloud(idx)
        # augmentation: a small rotation about the sensor axis, colour gain, temperature offset
        a = rng.uniform(-0.2, 0.2)
        rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        cloud.xyz = cloud.xyz @ rot.T
        cloud.rgb = np.clip(cloud.rgb * rng.uniform(0.85, 1.15), 0, 255).astype(np.uint8)
        xyz, f = point_features(cloud, features, s.ambient_c + rng.normal(0.0, 0.3))
        pyr = build_pyramid(xyz, len(net_cfg.widths), net_cfg.k, net_cfg.ratio, rng)
        pyrs.append(pyr)
        feats.append(f[pyr.order])
        labels.append(s.labels[idx][pyr.order].astype(np.int64))
    xs, ne, po, up = to_tensors(pyrs)
    return torch.from_numpy(np.stack(feats)), xs, ne, po, up, torch.from_numpy(np.stack(labels))


def evaluate(model: SegmentationModel, sets: Sequence[PointSet]) -> dict[str, Any]:
    """Per-class IoU and mIoU of ``model.predict`` over whole point sets (pooled over all points)."""
    inter = np.zeros(3)
    union = np.zeros(3)
    model.weights_changed()  # trained since the last evaluation
    for s in sets:
        pred = model.predict(s.cloud(), s.ambient_c)
        for c in range(3):
            p, t = pred == c, s.labels == c
            inter[c] += np.sum(p & t)
            union[c] += np.sum(p | t)
    iou = np.where(union > 0, inter / np.maximum(union, 1), np.nan)
    return {"iou": {CLASS_NAMES[c]: float(iou[c]) for c in range(3)}, "miou": float(np.nanmean(iou))}


def train(
    train_sets: Sequence[PointSet],
    val_sets: Sequence[PointSet],
    features: str,
    net_config: RandLANetConfig | None = None,
    config: TrainConfig | None = None,
    log: Callable[[str], None] | None = None,
    step_progress: Callable[[int, int], None] | None = None,
) -> tuple[SegmentationModel, dict[str, Any]]:
    """Train a RandLA-Net from scratch; returns the model (eval mode) and a training record.

    Parameters
    ----------
    train_sets, val_sets:
        Point sets of disjoint scene seeds (:func:`~.data.render_scenes`).
    features:
        The feature set.
    net_config:
        Width, depth, k; ``in_features`` is set from ``features``.
    config:
        Optimisation parameters.
    log:
        Called with one line per epoch.
    step_progress:
        Called with (step, total steps) after each step.
    """
    import torch

    from thermoteach_app.core.segmentation.network.features import check_feature_set

    cfg = config or TrainConfig()
    n_in = check_feature_set(features)
    base = net_config or RandLANetConfig()
    net_cfg = RandLANetConfig(**{**base.to_dict(), "in_features": n_in, "widths": base.widths})
    if not train_sets:
        raise ValueError("train: no training point sets")
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    net = RandLANet(net_cfg)
    counts = np.bincount(np.concatenate([s.labels for s in train_sets]).astype(np.int64), minlength=3)
    freq = counts / counts.sum()
    weights = torch.tensor(1.0 / np.sqrt(freq + 0.02), dtype=torch.float32)
    weights = weights / weights.mean()
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, cfg.lr_decay)
    steps_per_epoch = max(1, len(train_sets) // cfg.batch_size)
    total = steps_per_epoch * cfg.epochs
    t0 = time.perf_counter()
    history = []
    step = 0
    model = SegmentationModel(net, features)
    val: dict[str, Any] = {}
    for epoch in range(cfg.epochs):
        net.train()
        order = rng.permutation(len(train_sets))
        losses = []
        for b in range(steps_per_epoch):
            batch = [train_sets[i] for i in order[b * cfg.batch_size : (b + 1) * cfg.batch_size]]
            f, xs, ne, po, up, y = _batch(batch, features, net_cfg, cfg.crop_points, rng)
            logits = net(f, xs, ne, po, up)
            loss = torch.nn.functional.cross_entropy(logits.reshape(-1, 3), y.reshape(-1), weight=weights)
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
            step += 1
            if step_progress is not None:
                step_progress(step, total)
        sched.step()
        net.eval()
        val = evaluate(model, val_sets) if val_sets else {"miou": float("nan"), "iou": {}}
        minutes = (time.perf_counter() - t0) / 60
        history.append(
            {"epoch": epoch + 1, "loss": float(np.mean(losses)), "val_miou": val["miou"], "minutes": minutes}
        )
        if log is not None:
            ious = " ".join(f"{k} {v:.3f}" for k, v in val["iou"].items())
            log(
                f"epoch {epoch + 1}/{cfg.epochs}: loss {np.mean(losses):.4f}, val mIoU {val['miou']:.4f} ({ious}), {minutes:.1f} min"
            )
        if cfg.max_minutes is not None and minutes >= cfg.max_minutes:
            break
    net.eval()
    record = {
        "train": cfg.to_dict(),
        "history": history,
        "validation": val,
        "class_counts": counts.tolist(),
        "train_minutes": (time.perf_counter() - t0) / 60,
    }
    return model, record
