"""``thermoteach train-segmenter``: train the network segmentation on the simulated cell."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from thermoteach_app.cli._outputs import output_file
from thermoteach_app.errors import ThermoTeachError


class TrainSegmenterError(ThermoTeachError):
    """Invalid training parameters."""


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``train-segmenter`` subcommand."""
    p = sub.add_parser(
        "train-segmenter",
        help="train the hand/object/background segmentation network (RandLA-Net) on simulated scenes",
        description="Render varied scenes of the simulated cell (skin tones, gloves, skin-coloured, "
        "warm and cold objects, hand sizes and poses, views, resolutions 0.25-1), train a RandLA-Net "
        "from scratch on them and write its weights with a metadata record (FILE and FILE.json). "
        "Training and validation scenes are split by seed. The shipped model was trained with the "
        "defaults (docs/results.md gives the command and its time: 24 minutes on 2 cores).",
    )
    p.add_argument("--out", required=True, metavar="FILE", help="weights file to write (.pt)")
    p.add_argument(
        "--epochs", type=int, default=40, metavar="N", help="passes over the training data (default 40)"
    )
    p.add_argument(
        "--features",
        choices=("xyz", "xyzrgb", "xyzt", "xyzrgbt"),
        default="xyzrgbt",
        help="input features (default xyzrgbt)",
    )
    p.add_argument("--scenes", type=int, default=96, metavar="N", help="training scenes (default 96)")
    p.add_argument("--val-scenes", type=int, default=8, metavar="N", help="validation scenes (default 8)")
    p.add_argument(
        "--frames-per-scene", type=int, default=3, metavar="N", help="frames per scene (default 3)"
    )
    p.add_argument(
        "--max-minutes",
        type=float,
        default=22.0,
        metavar="M",
        help="stop training after the epoch that passes M minutes (default 22; rendering not counted)",
    )
    p.add_argument("--threads", type=int, default=2, metavar="N", help="torch CPU threads (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial weights and the crops")
    p.add_argument("--cache", metavar="NPZ", default=None, help="read/write the rendered point sets here")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=run_train_segmenter)


def run_train_segmenter(args: argparse.Namespace) -> int:
    """Run ``train-segmenter``."""
    out = output_file(args.out, overwrite=args.overwrite)
    for name in ("epochs", "scenes", "frames_per_scene", "threads"):
        if getattr(args, name) < 1:
            raise TrainSegmenterError(
                f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}"
            )
    if args.val_scenes < 0:
        raise TrainSegmenterError(f"--val-scenes must be at least 0, got {args.val_scenes}")
    from thermoteach_app.cli._progress import terminal_bar
    from thermoteach_app.core.segmentation.training import TrainConfig, train_segmenter

    bars: dict[str, Any] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if args.quiet:
            return
        bar = bars.get(stage)
        if bar is None:
            bar = bars[stage] = terminal_bar(total, stage)
            if bar is not None:
                bar.unit = "scene" if stage == "render" else "step"
        if bar is not None:
            bar.total = total
            bar.n = done
            bar.refresh()

    def log(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    try:
        _, meta = train_segmenter(
            out,
            features=args.features,
            scenes=args.scenes,
            val_scenes=args.val_scenes,
            frames_per_scene=args.frames_per_scene,
            train_config=TrainConfig(
                epochs=args.epochs, max_minutes=args.max_minutes, seed=args.seed, threads=args.threads
            ),
            cache=args.cache,
            command="thermoteach " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
            log=log,
            progress=progress,
        )
    finally:
        for bar in bars.values():
            if bar is not None:
                bar.close()
    v = meta["validation"]
    ious = ", ".join(f"{k} {x:.3f}" for k, x in v.get("iou", {}).items())
    print(
        f"wrote {out}: {args.features}, validation mIoU {v.get('miou', float('nan')):.4f} ({ious}); "
        f"rendering {meta['render_minutes']:.1f} min, training {meta['train_minutes']:.1f} min"
    )
    return 0
