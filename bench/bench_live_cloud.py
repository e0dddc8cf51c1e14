"""Benchmark: the Teach step's live 3D cloud, per frame, at the app's resolution (run under Xvfb).

    QT_QPA_PLATFORM=xcb xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python bench/bench_live_cloud.py

The app's configuration: the simulated cell at resolution scale 0.5 (3D sensor 640 x 512,
about 250k fused points), the view's default of at most 80k points, one worker thread (here the
main thread, timed alone). Per frame of the looping line stroke:

* **Worker** (``LiveCloud.process_pending``): fusion, classical segmentation, thinning and,
  in the Laplacian mode, the object's surface Laplacian (GFDM) — the work off the GUI thread.
* **GUI thread** (``LiveCloudView.show_snapshot``): colours, the arrays put into the existing
  actor, and a render, for each colour mode, against a same-process baseline: a bare VTK
  point mesh of the same points, its arrays replaced and rendered the same way. The ratio (the
  view's cost over the bare mesh) stays comparable across machines and loads; VTK renders in
  software here (Mesa llvmpipe).

Results: ``docs/benchmarks.md``, section "Live 3D cloud".
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def stats(times: list[float]) -> str:
    a = np.asarray(times) * 1e3
    return f"median {np.median(a):7.1f} ms, p90 {np.percentile(a, 90):7.1f} ms (n={len(a)})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=8, help="frames timed per measurement")
    p.add_argument("--scale", type=float, default=0.5, help="simulated 3D sensor / RGB resolution (app: 0.5)")
    args = p.parse_args()
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    import pyvista as pv
    from PySide6.QtWidgets import QApplication

    from thermoteach_app.core.live_cloud import LiveCloud
    from thermoteach_app.ui.cloud_view import LiveCloudView
    from thermoteach_app.ui.sources import open_simulated_cell

    app = QApplication([sys.argv[0]])
    spec = open_simulated_cell(stroke="line", scale=args.scale)
    cell = spec.sensor
    frames = []
    for _ in range(30 + 2 * args.frames):
        frames.append((cell.read(), cell.truth()))
    frames = frames[30:]  # the finger on the plate
    print(f"simulated cell at scale {args.scale}: depth {frames[0][0].depth_m.shape[::-1]}")

    worker: dict[str, list[float]] = {}
    snaps = {}
    for laplacian in (False, True):
        live = LiveCloud(cell.rig)
        live.laplacian = laplacian
        stage: dict[str, list[float]] = {}
        total = []
        for f, t in frames[: args.frames + 1]:
            live.submit(f, t)
            t0 = time.perf_counter()
            snap = live.process_pending()
            total.append(time.perf_counter() - t0)
            for k, v in snap.stage_s.items():
                stage.setdefault(k, []).append(v)
        total, stage = total[1:], {k: v[1:] for k, v in stage.items()}  # the first pays the caches
        key = "laplacian" if laplacian else "rgb/temperature"
        worker[key] = total
        snaps[laplacian] = snap
        print(f"worker ({key}): {len(snap):,} of {snap.n_fused:,} points shown")
        print(f"  whole frame   {stats(total)}")
        for k, v in stage.items():
            print(f"  {k:13s} {stats(v)}")

    view = LiveCloudView()
    view.resize(760, 460)
    view.show()
    app.processEvents()
    gui: dict[str, list[float]] = {}
    for mode in ("rgb", "temperature", "laplacian"):
        view.set_mode(mode)
        snap = snaps[mode == "laplacian"]
        view.show_snapshot(snap)
        times = []
        for _ in range(args.frames):
            t0 = time.perf_counter()
            view.show_snapshot(snap)
            times.append(time.perf_counter() - t0)
            app.processEvents()
        gui[mode] = times
    # baseline: a bare point mesh of the same points, arrays replaced and rendered
    plotter = view.plotter
    view.cloud_actor.visibility = False
    snap = snaps[False]
    base_mesh = pv.PolyData(snap.xyz_sensor_m.astype(np.float64))
    base_mesh.point_data["c"] = snap.rgb
    plotter.add_mesh(base_mesh, scalars="c", rgb=True, point_size=3, name="baseline")
    base = []
    for _ in range(args.frames):
        t0 = time.perf_counter()
        m = pv.PolyData(snap.xyz_sensor_m.astype(np.float64))
        m.point_data["c"] = snap.rgb
        base_mesh.copy_from(m)
        plotter.render()
        base.append(time.perf_counter() - t0)
        app.processEvents()
    print(f"GUI thread per frame ({len(snap):,} points):")
    b = float(np.median(base))
    for mode, times in gui.items():
        print(f"  {mode:12s} {stats(times)}   {float(np.median(times)) / b:4.2f}x the bare mesh")
    print(f"  bare mesh    {stats(base)}")
    rate = 1.0 / max(float(np.median(worker['rgb/temperature'])), 1e-9)
    print(f"the worker keeps up with {rate:.1f} frames/s (rgb/temperature) on one core")
    view.close_view()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
