"""Simulated teaching cell: frames per second and time per stream.

Usage: .venv/bin/python bench/bench_simulator.py [--frames N]

Prints, for full resolution (1280 x 1024 depth and RGB, 320 x 256 thermal) and for
depth_scale 0.5, the cell's set-up time, wall-clock frames per second over N frames taken
during the stroke (the hand is in view), and the CPU time of each stream.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig


def bench(label: str, cfg: SimulationConfig, n_frames: int) -> None:
    t0 = time.perf_counter()
    cell = SimulatedCell(cfg)
    setup = time.perf_counter() - t0
    p = cell.plan
    idx = np.linspace(p.t_touch_s, p.t_lift_s, n_frames) * cell.frame_rate_hz
    idx = np.unique(np.rint(idx).astype(int))
    cell.render(int(idx[0]))  # warm-up: the heat table and lazy imports
    per = {"hand": 0.0, "depth": 0.0, "rgb": 0.0, "thermal": 0.0}
    t0 = time.perf_counter()
    for i in idx:
        cell.render(int(i))
    wall = (time.perf_counter() - t0) / idx.size
    for i in idx:  # the streams one by one, for the split
        t = float(i) / cell.frame_rate_hz
        rng = np.random.default_rng(int(i))
        c0 = time.perf_counter()
        hand = cell.hand_state(t)
        c1 = time.perf_counter()
        cell.depth_stream.render(hand, rng)
        c2 = time.perf_counter()
        cell.rgb_stream.render(hand, rng)
        c3 = time.perf_counter()
        cell.thermal_stream.render(hand, t, rng)
        c4 = time.perf_counter()
        for k, dt in zip(per, (c1 - c0, c2 - c1, c3 - c2, c4 - c3), strict=True):
            per[k] += dt / idx.size
    r = cell.rig
    print(
        f"{label}: depth {r.depth_camera.width}x{r.depth_camera.height}, rgb {r.rgb_camera.width}x"
        f"{r.rgb_camera.height}, thermal {r.thermal_camera.width}x{r.thermal_camera.height}"
    )
    print(
        f"  set-up {setup:.2f} s; {1.0 / wall:.2f} frames/s ({wall * 1e3:.0f} ms/frame over {idx.size} frames)"
    )
    print("  per stream: " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in per.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=6, help="frames timed per configuration")
    args = ap.parse_args()
    bench("full resolution", SimulationConfig(), args.frames)
    bench("depth_scale 0.5", SimulationConfig(depth_scale=0.5), args.frames)
    bench("depth_scale 0.5, rgb_scale 0.5", SimulationConfig(depth_scale=0.5, rgb_scale=0.5), args.frames)


if __name__ == "__main__":
    main()
