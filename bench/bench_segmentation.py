"""Network segmentation (RandLA-Net) against the classical one on unseen simulated scenes.

Run: PYTHONPATH=. .venv/bin/python bench/bench_segmentation.py [--scenes N] [--ablation xyz=FILE ...]

Prints, all on scenes whose seeds (>= 1e6) no training run draws:

1. per-class IoU and mIoU of each weights file given (the shipped XYZ-RGB-T one, and any
   ``--ablation NAME=FILE``) on varied scenes (``scene_config``) at half resolution, with
   the classical segmentation's hand IoU on the same frames (the classical method calls
   everything that is not hand "object", so only its hand IoU is comparable);
2. the hard cases one by one (skin-coloured wood, a 30 C object, a blue glove, a hand
   hovering 6 mm above the surface: the simulator's hover starts above 5 mm): hand IoU of
   the network and of the classical method;
3. the fraction of heat-trace points (true object points more than 1 K above the object's
   temperature) labelled hand by each;
4. time per full-resolution frame (1280 x 1024) and per 100k points: the shipped network with
   its two passes, the same network on 100k points in one pass, a paper-sized RandLA-Net
   (five levels 16-512, k = 16; untrained: timing only) on the same 100k points, and the
   classical segmentation; torch threads as given (``--threads``);
5. a stream at half resolution (the live view's: 30 consecutive frames at 10 Hz through the
   touch-down): the two-pass segmentation of every frame against :class:`TrackingSegmenter`
   (the fine pass around the last frame's hand, the whole cloud every 5th frame), timed frame
   by frame in turn, with both one's hand and object IoU against the simulator's truth.

The classical segmentation keeps a background model over a stream: it is fed every 4th frame
of the scene before the frame scored, as ``process`` would feed it every frame.
"""

from __future__ import annotations

import argparse
import resource
import time
import warnings

import numpy as np

from thermoteach_app.core.frames import Label
from thermoteach_app.core.fusion import fuse_frame
from thermoteach_app.core.segmentation import ClassicalSegmenter, truth_labels
from thermoteach_app.core.segmentation.network import (
    SHIPPED_WEIGHTS,
    InferenceConfig,
    RandLANet,
    RandLANetConfig,
    SegmentationModel,
    TrackingSegmenter,
)
from thermoteach_app.core.segmentation.training import HELD_OUT_SEED_START, scene_config
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

CLASSES = (Label.BACKGROUND, Label.OBJECT, Label.HAND)


def iou(pred, truth, c):
    p, t = pred == int(c), truth == int(c)
    u = np.sum(p | t)
    return float(np.sum(p & t) / u) if u else float("nan")


def classical_at(cell, index, cloud_at):
    seg = ClassicalSegmenter()
    for i in range(0, index, 4):
        seg(cloud_at(i))
    return seg(cloud_at(index))


def frames_of(cfg, picks):
    cell = SimulatedCell(cfg)
    cache = {}

    def cloud_at(i):
        if i not in cache:
            frame, truth = cell.render_with_truth(i)
            cache[i] = (fuse_frame(frame, cell.rig), truth)
        return cache[i][0]

    out = []
    for i in picks(cell):
        cloud = cloud_at(i)
        truth = truth_labels(cloud, cache[i][1].labels)
        classical = classical_at(cell, i, cloud_at)
        excess = np.zeros(len(cloud))
        obj = truth == int(Label.OBJECT)
        excess[obj] = cell.surface_excess_k(cloud.xyz[obj], cell.frame_time_s(i))
        out.append((cloud, truth, classical, excess > 1.0))
        cache.clear()
    return out


def mid_and_late(cell):
    p = cell.plan
    t = [0.5 * (p.t_touch_s + p.t_lift_s), p.t_lift_s - 0.3]
    return [min(int(round(x * cell.frame_rate_hz)), cell.n_frames - 1) for x in t]


def score(models, frames):
    rows = {name: [] for name in models}
    rows["classical"] = []
    trace = {name: [0, 0] for name in rows}
    for cloud, truth, classical, warm in frames:
        for name, m in models.items():
            pred = m.segment(cloud)
            rows[name].append([iou(pred, truth, c) for c in CLASSES])
            trace[name][0] += int(np.sum(pred[warm] == int(Label.HAND)))
            trace[name][1] += int(warm.sum())
        rows["classical"].append([np.nan, np.nan, iou(classical, truth, Label.HAND)])
        trace["classical"][0] += int(np.sum(classical[warm] == int(Label.HAND)))
        trace["classical"][1] += int(warm.sum())
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # classical: no background/object IoU
        means = {k: np.nanmean(np.array(v), axis=0) for k, v in rows.items()}
    return means, trace


def timed(fn, repeats):
    """Median wall time and median CPU time of this process (s): CPU time is the steadier figure
    on a shared machine (one torch thread: CPU time is about the time on an idle core)."""
    return interleaved([fn], repeats)[0]


def interleaved(fns, repeats):
    """:func:`timed` of several functions, run in turn ``repeats`` times (one Timing each)."""
    wall = [[] for _ in fns]
    cpu = [[] for _ in fns]
    for _ in range(repeats):
        for k, fn in enumerate(fns):
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[k].append(time.perf_counter() - t)
            cpu[k].append(time.process_time() - c)
    return [Timing(float(np.median(w)), float(np.median(c))) for w, c in zip(wall, cpu, strict=True)]


class Timing:
    def __init__(self, wall, cpu):
        self.wall, self.cpu = wall, cpu

    def __str__(self):
        return f"wall {self.wall:7.3f} s, CPU {self.cpu:7.3f} s"


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--scale", type=float, default=0.5, help="resolution of the scored scenes")
    ap.add_argument("--weights", default=str(SHIPPED_WEIGHTS))
    ap.add_argument("--ablation", nargs="*", default=[], metavar="NAME=FILE")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip", nargs="*", default=[], choices=("miou", "hard", "speed", "stream"))
    args = ap.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    models = {"network xyzrgbt": SegmentationModel.load(args.weights)}
    for spec in args.ablation:
        name, path = spec.split("=", 1)
        models[f"network {name}"] = SegmentationModel.load(path)
    print(f"torch {torch.__version__}, {args.threads} thread(s); weights {args.weights}")

    if "miou" not in args.skip:
        frames = []
        for k in range(args.scenes):
            cfg = scene_config(HELD_OUT_SEED_START + 100 + k, depth_scale=args.scale, rgb_scale=args.scale)
            frames += frames_of(cfg, mid_and_late)
        res, trace = score(models, frames)
        print(
            f"\n1. unseen varied scenes: {args.scenes} seeds from {HELD_OUT_SEED_START + 100}, "
            f"{len(frames)} frames, resolution {args.scale}"
        )
        print(f"{'method':<22}{'background':>11}{'object':>9}{'hand':>9}{'mIoU':>9}{'trace->hand':>13}")
        for name, v in res.items():
            miou = np.nanmean(v) if name != "classical" else float("nan")
            frac = trace[name][0] / max(trace[name][1], 1)
            print(f"{name:<22}{v[0]:>11.4f}{v[1]:>9.4f}{v[2]:>9.4f}{miou:>9.4f}{frac:>12.2%}")
        print(f"trace points (true object, > 1 K above the object): {trace['classical'][1]}")

    if "hard" not in args.skip:
        base = dict(seed=HELD_OUT_SEED_START + 7, depth_scale=args.scale, rgb_scale=args.scale, length_m=0.1)
        cases = {
            "skin-coloured wood": dict(material="wood", object_rgb=(0.82, 0.64, 0.50)),
            "warm object (30 C)": dict(object_c=30.0),
            "blue glove (28 C)": dict(skin_rgb=(0.25, 0.40, 0.85), skin_c=28.0),
            "hover 6 mm": dict(hover_height_m=0.006, hover_s=1.0),
        }
        print("\n2. hard cases: hand IoU (mean of the scored frames) and trace points labelled hand")
        print(f"{'case':<22}" + "".join(f"{n:>18}" for n in [*models, "classical"]))
        for case, kw in cases.items():
            cfg = SimulationConfig(**{**base, **kw})
            picks = (lambda c: [3, 7]) if case.startswith("hover") else mid_and_late
            res, trace = score(models, frames_of(cfg, picks))
            cells = [
                f"{res[n][2]:.3f} ({trace[n][0] / max(trace[n][1], 1):.1%})" for n in [*models, "classical"]
            ]
            print(f"{case:<22}" + "".join(f"{c:>18}" for c in cells))

    if "speed" not in args.skip:
        cell = SimulatedCell(SimulationConfig(seed=HELD_OUT_SEED_START + 9))
        frame, _ = cell.render_with_truth(cell.n_frames // 2)
        cloud = fuse_frame(frame, cell.rig)
        m = models["network xyzrgbt"]
        rng = np.random.default_rng(0)
        sub = cloud.subset(np.sort(rng.choice(len(cloud), 100_000, replace=False)))
        amb = 22.0
        m.segment(cloud)
        r0 = rss_mb()
        t_frame = timed(lambda: m.segment(cloud), args.repeats)
        t_100k = timed(lambda: m.predict(sub, amb), args.repeats)

        # the same network with its batch norms as trained, the two interleaved run by run so
        # that a change in the machine's load touches both alike
        def segment_with(fold: bool) -> None:
            m.fold_batch_norms = fold
            m.segment(cloud)

        t_folded, t_unfolded = interleaved(
            [lambda: segment_with(True), lambda: segment_with(False)], max(args.repeats, 5)
        )
        m.fold_batch_norms = True
        r1 = rss_mb()
        paper = SegmentationModel(
            RandLANet(RandLANetConfig.paper()), "xyzrgbt", inference=InferenceConfig(roi=False)
        )
        t_paper = timed(lambda: paper.predict(sub, amb), max(1, args.repeats - 1))
        r2 = rss_mb()
        seg = ClassicalSegmenter()
        seg(cloud)
        t_classical = timed(lambda: seg(cloud), args.repeats)
        print(f"\n4. speed on one full-resolution frame ({len(cloud)} points), median of {args.repeats}")
        print(f"shipped network, two passes (coarse + ROI), whole frame: {t_frame}")
        print(f"shipped network, one pass on 100k points:               {t_100k}")
        print(
            f"shipped network, two passes, batch norms folded / not:  {t_folded} / {t_unfolded} "
            f"(interleaved; CPU x{t_folded.cpu / t_unfolded.cpu:.2f})"
        )
        print(f"paper-sized RandLA-Net, one pass on the same 100k:      {t_paper}")
        print(f"classical segmentation, whole frame:                    {t_classical}")
        n = len(cloud) / 1e5
        print(
            f"CPU ratios: paper-sized / shipped on 100k points x{t_paper.cpu / t_100k.cpu:.1f}; paper-sized "
            f"on the whole frame at its 100k rate ({n:.1f} x {t_paper.cpu:.2f} s = {n * t_paper.cpu:.1f} s, "
            f"extrapolated) / shipped two passes x{n * t_paper.cpu / t_frame.cpu:.0f}; "
            f"shipped frames/s on CPU time {1 / t_frame.cpu:.1f}; classical / shipped x{t_classical.cpu / t_frame.cpu:.2f}"
        )
        half_cell = SimulatedCell(
            SimulationConfig(seed=HELD_OUT_SEED_START + 9, depth_scale=0.5, rgb_scale=0.5)
        )
        half = fuse_frame(half_cell.render_with_truth(half_cell.n_frames // 2)[0], half_cell.rig)
        t_half = timed(lambda: m.segment(half), args.repeats)
        seg_half = ClassicalSegmenter()
        seg_half(half)
        t_half_classical = timed(lambda: seg_half(half), args.repeats)
        print(
            f"half resolution (the live view's, {len(half)} points): shipped network {t_half} "
            f"({1 / t_half.cpu:.1f} frames/s on CPU time); classical {t_half_classical}"
        )
        print(
            f"peak RSS: {r0:.0f} MB after the shipped network's first frame, {r1:.0f} MB after its runs, "
            f"{r2:.0f} MB after the paper-sized one"
        )

    if "stream" not in args.skip:
        m = models["network xyzrgbt"]
        cell = SimulatedCell(SimulationConfig(seed=HELD_OUT_SEED_START + 9, depth_scale=0.5, rgb_scale=0.5))
        start = max(0, int(round((cell.config.hover_s + 0.2) * cell.config.frame_rate_hz)))
        stream = []
        for i in range(start, min(cell.n_frames, start + 30)):
            frame, truth = cell.render_with_truth(i)
            c = fuse_frame(frame, cell.rig)
            stream.append((c, truth_labels(c, truth.labels)))
        tracker = TrackingSegmenter(m)
        m.segment(stream[0][0])  # warm
        wall = {"two passes": [], "tracking": []}
        cpu = {"two passes": [], "tracking": []}
        ious = {"two passes": [], "tracking": []}
        for c, want in stream:
            for name, fn in (("two passes", m.segment), ("tracking", tracker)):
                t, p = time.perf_counter(), time.process_time()
                got = fn(c)
                wall[name].append(time.perf_counter() - t)
                cpu[name].append(time.process_time() - p)
                ious[name].append([iou(got, want, Label.HAND), iou(got, want, Label.OBJECT)])
        print(
            f"\n5. a stream at half resolution ({len(stream)} frames from the touch-down, about "
            f"{len(stream[0][0])} points each): mean per frame"
        )
        for name in wall:
            w, p, q = np.mean(wall[name]), np.mean(cpu[name]), np.array(ious[name])
            print(
                f"{name:<12} wall {w:.3f} s ({1 / w:.1f} frames/s), CPU {p:.3f} s, worst frame wall "
                f"{max(wall[name]):.3f} s; hand IoU mean {q[:, 0].mean():.3f} (min {q[:, 0].min():.3f}), "
                f"object IoU mean {q[:, 1].mean():.3f}"
            )
        print(
            f"tracking / two passes: wall x{np.mean(wall['tracking']) / np.mean(wall['two passes']):.2f}, "
            f"CPU x{np.mean(cpu['tracking']) / np.mean(cpu['two passes']):.2f}; "
            f"{tracker.full_passes} full and {tracker.tracked_passes} tracked passes"
        )


if __name__ == "__main__":
    main()
