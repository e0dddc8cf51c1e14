"""Time of the estimator step for one frame (anchors, candidates, likelihood, posterior).

Segmentation and fusion are excluded (done once beforehand): the timed call is
:meth:`ContactEstimator.step` on one frame's object points, temperatures and hand points, the
way the app calls it live. The target (issue 3) is 10 ms per frame on 2 cores at the thermal
camera's rate. A short simulated stroke is rendered at the 3D sensor's native resolution
(``--depth-scale 1``: 0.57 mm point spacing, about 100k object points per frame); each method
runs over all frames twice, the first pass warming up the compiled kernels, and the second is
timed frame by frame.

Usage::

    .venv/bin/python bench/bench_estimator_step.py [--depth-scale 1.0] [--length 0.05]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from thermoteach_app.core.estimator.config import METHODS, EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator
from thermoteach_app.core.estimator.source import split_cloud
from thermoteach_app.core.fusion import fuse_frame
from thermoteach_app.core.segmentation import segment
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--depth-scale", type=float, default=1.0)
    ap.add_argument("--length", type=float, default=0.05, help="stroke length, m")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="EstimatorConfig.numba_threads, the numba threads inside each step (default 1, the app's "
        "default too: on 2 shared cores the Laplacian kernels' thread pool waits for busy cores, 3 ms "
        "become 60 ms; 0: numba's own default, one thread per core)",
    )
    args = ap.parse_args()
    cfg = SimulationConfig(
        length_m=args.length,
        depth_scale=args.depth_scale,
        rgb_scale=0.25,
        hover_s=0.2,
        tail_s=0.3,
        seed=args.seed,
    )
    t0 = time.perf_counter()
    cell = SimulatedCell(cfg)
    frames = []
    while (frame := cell.read()) is not None:
        cloud = fuse_frame(frame, cell.rig)
        labels = segment(cloud, "truth", truth_pixel_labels=cell.truth().labels)
        frames.append((frame.index, frame.time_s, *split_cloud(cloud, labels)))
    print(
        f"{len(frames)} frames at depth scale {args.depth_scale}: {np.mean([len(f[2]) for f in frames]):.0f} object "
        f"and {np.mean([len(f[4]) for f in frames]):.0f} hand points per frame (rendered in {time.perf_counter() - t0:.0f} s)"
    )
    print(
        f"cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (a shared machine: figures under load)"
    )
    print(f"numba threads in the step: {args.threads or 'numba default'}")
    print("wall: elapsed time; cpu: this process's CPU time (all its threads), less sensitive to other load")
    print(
        f"{'method':16s} {'wall median':>11s} {'wall p90':>9s} {'cpu median':>11s} {'cpu p90':>8s}  "
        "(frames with a decision: wall / cpu median, ms)"
    )
    for method in METHODS:
        wall, cpu, dec_wall, dec_cpu = [], [], [], []
        for rep in range(2):
            est = ContactEstimator(EstimatorConfig(method=method, numba_threads=args.threads))
            for f in frames:
                t1, c1 = time.perf_counter(), time.process_time()
                out = est.step(*f)
                dt, dc = 1e3 * (time.perf_counter() - t1), 1e3 * (time.process_time() - c1)
                if rep == 1:
                    wall.append(dt)
                    cpu.append(dc)
                    if out:
                        dec_wall.append(dt)
                        dec_cpu.append(dc)
            est.finish()
        w, c = np.array(wall), np.array(cpu)
        dec = f"{np.median(dec_wall):.2f} / {np.median(dec_cpu):.2f}" if dec_wall else "-"
        print(
            f"{method:16s} {np.median(w):11.2f} {np.percentile(w, 90):9.2f} {np.median(c):11.2f} "
            f"{np.percentile(c, 90):8.2f}  ({dec})"
        )


if __name__ == "__main__":
    main()
