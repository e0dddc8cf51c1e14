"""Training of the network segmentation from the simulated cell (imports the simulator).

:func:`train_segmenter` is what ``thermoteach train-segmenter`` runs: render the training and
validation scenes (:mod:`.data`), train (:mod:`.train`), write the weights with their
metadata record.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from thermoteach_app.core.segmentation.network.inference import InferenceConfig, SegmentationModel
from thermoteach_app.core.segmentation.network.model import RandLANetConfig
from thermoteach_app.core.segmentation.network.weights import CLASS_NAMES, normalisation_record, save_weights
from thermoteach_app.core.segmentation.training.data import (
    HELD_OUT_SEED_START,
    PointSet,
    load_point_sets,
    render_scenes,
    save_point_sets,
    scene_config,
)
from thermoteach_app.core.segmentation.training.train import TrainConfig, evaluate, iou_per_class, train

#: Training scenes use seeds from here, validation scenes from VAL_SEED_START.
TRAIN_SEED_START = 1000
VAL_SEED_START = 500_000


def scene_seeds(scenes: int, val_scenes: int) -> tuple[list[int], list[int]]:
    """Training and validation scene seeds (disjoint; both below HELD_OUT_SEED_START)."""
    if scenes < 1 or val_scenes < 0:
        raise ValueError(f"need at least one training scene, got {scenes} (and {val_scenes} validation)")
    return list(range(TRAIN_SEED_START, TRAIN_SEED_START + scenes)), list(
        range(VAL_SEED_START, VAL_SEED_START + val_scenes)
    )


def train_segmenter(
    out: str | Path,
    *,
    features: str = "xyzrgbt",
    scenes: int = 96,
    val_scenes: int = 8,
    frames_per_scene: int = 3,
    net_config: RandLANetConfig | None = None,
    train_config: TrainConfig | None = None,
    inference: InferenceConfig | None = None,
    cache: str | Path | None = None,
    command: str | None = None,
    log: Callable[[str], None] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[SegmentationModel, dict[str, Any]]:
    """Render the data, train a network from scratch and write ``out`` (+ ``out.json``).

    Parameters
    ----------
    out:
        The weights file to write.
    features, scenes, val_scenes, frames_per_scene:
        Feature set; scenes (seeds) for training and validation; frames rendered per scene.
    net_config, train_config, inference:
        Network size, optimisation, inference subsampling (stored in the metadata).
    cache:
        An ``.npz`` file of rendered point sets: read when it exists (for the same scene
        counts), else written after rendering.
    command:
        The command line, recorded in the metadata.
    log, progress:
        One line per stage and epoch; ``progress(stage, done, total)`` during rendering and training.
    """
    from thermoteach_app import __version__

    inf = inference or InferenceConfig()
    tcfg = train_config or TrainConfig()
    net_cfg = net_config or RandLANetConfig()
    train_seeds, val_seeds = scene_seeds(scenes, val_scenes)
    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    sets: tuple[list[PointSet], list[PointSet]] | None = None
    cache_path = None if cache is None else Path(cache)
    tag = f"{scenes}-{val_scenes}-{frames_per_scene}"
    if cache_path is not None and cache_path.is_file():
        loaded = load_point_sets(cache_path)
        tr = [s for s in loaded if s.seed in set(train_seeds)]
        va = [s for s in loaded if s.seed in set(val_seeds)]
        if {s.seed for s in tr} == set(train_seeds) and {s.seed for s in va} == set(val_seeds):
            sets = (tr, va)
            say(f"read {len(tr)} training and {len(va)} validation point sets from {cache_path}")
    if sets is None:
        say(f"rendering {scenes} training and {val_scenes} validation scenes, {frames_per_scene} frames each")
        tr = render_scenes(
            train_seeds,
            frames_per_scene,
            inf,
            None if progress is None else lambda d, t: progress("render", d, t + val_scenes),
        )
        va = render_scenes(
            val_seeds,
            frames_per_scene,
            inf,
            None if progress is None else lambda d, t: progress("render", scenes + d, scenes + t),
        )
        sets = (tr, va)
        if cache_path is not None:
            save_point_sets(cache_path, tr + va)
            say(f"cached the point sets in {cache_path} ({tag})")
    render_min = (time.perf_counter() - t0) / 60
    model, record = train(
        sets[0],
        sets[1],
        features,
        net_cfg,
        tcfg,
        log=say,
        step_progress=None if progress is None else lambda d, t: progress("train", d, t),
    )
    model.inference = inf
    meta = {
        "features": features,
        "normalisation": normalisation_record(),
        "class_names": list(CLASS_NAMES),
        "network": model.net.config.to_dict(),
        "inference": inf.to_dict(),
        "training_command": command or " ".join(sys.argv),
        "training_data": {
            "simulator": "thermoteach_app.core.sensors.simulated (scene_config variation)",
            "train_seeds": [train_seeds[0], train_seeds[-1]],
            "val_seeds": [val_seeds[0], val_seeds[-1]] if val_seeds else [],
            "frames_per_scene": frames_per_scene,
            "train_point_sets": len(sets[0]),
            "val_point_sets": len(sets[1]),
        },
        "validation": record["validation"],
        "history": record["history"],
        "render_minutes": render_min,
        "train_minutes": record["train_minutes"],
        "train": record["train"],
        "software_version": __version__,
    }
    model.metadata = meta
    save_weights(out, model.net.state_dict(), meta)
    say(f"wrote {out} (validation mIoU {record['validation'].get('miou', float('nan')):.4f})")
    return model, meta


__all__ = [
    "HELD_OUT_SEED_START",
    "TrainConfig",
    "evaluate",
    "iou_per_class",
    "scene_config",
    "scene_seeds",
    "train",
    "train_segmenter",
]
