"""Benchmark: detection and intrinsic calibration of 30 thermal and 30 RGB views (target: 10 s on 2 cores).

Renders 30 simulated board views (thermal 320 x 256, RGB at ``--rgb-scale`` of 1280 x 1024; the
rendering is not timed), then times the detection of every view and one intrinsic calibration
per camera, and prints the accuracy against the true cameras.

Run: ``.venv/bin/python bench/bench_calibration.py [--rgb-scale 1.0] [--views 30]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.detect import detect_rgb, detect_thermal
from thermoteach_app.core.calibration.intrinsics import calibrate_intrinsics
from thermoteach_app.core.sensors.simulated.chessboard import render_rgb, render_thermal, sample_board_poses
from thermoteach_app.core.sensors.simulated.rig import default_rig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=30)
    ap.add_argument("--rgb-scale", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rig = default_rig(depth_scale=0.1, rgb_scale=args.rgb_scale)
    board = ChessboardModel()
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    poses = sample_board_poses(rig, board, args.views, seed=args.seed)
    thermal = [render_thermal(rig.thermal_camera, rig.T_thermal_sensor @ p, board, rng) for p in poses]
    rgb = [render_rgb(rig.rgb_camera, rig.T_rgb_sensor @ p, board, rng) for p in poses]
    print(f"rendered {args.views} views in {time.perf_counter() - t0:.1f} s (not part of the benchmark)")
    print(
        f"RGB {rig.rgb_camera.width} x {rig.rgb_camera.height}, thermal {rig.thermal_camera.width} x "
        f"{rig.thermal_camera.height}"
    )

    t0 = time.perf_counter()
    th_corners = {
        str(k): d.corners for k, d in enumerate(detect_thermal(t, board) for t in thermal) if d.found
    }
    t_th = time.perf_counter() - t0
    t0 = time.perf_counter()
    rgb_corners = {str(k): d.corners for k, d in enumerate(detect_rgb(i, board) for i in rgb) if d.found}
    t_rgb = time.perf_counter() - t0
    t0 = time.perf_counter()
    res_th = calibrate_intrinsics(
        th_corners, board, (rig.thermal_camera.width, rig.thermal_camera.height), "thermal"
    )
    res_rgb = calibrate_intrinsics(rgb_corners, board, (rig.rgb_camera.width, rig.rgb_camera.height), "rgb")
    t_cal = time.perf_counter() - t0
    total = t_th + t_rgb + t_cal
    print(f"thermal detection: {len(th_corners)}/{args.views} found in {t_th:.2f} s")
    print(f"RGB detection:     {len(rgb_corners)}/{args.views} found in {t_rgb:.2f} s")
    print(f"two calibrations:  {t_cal:.2f} s")
    print(f"TOTAL {total:.2f} s (target 10 s)")
    for name, res, cam in (("thermal", res_th, rig.thermal_camera), ("rgb", res_rgb, rig.rgb_camera)):
        print(
            f"{name}: RMS {res.rms_px:.4f} px, fx error {100 * (res.camera.fx / cam.fx - 1):+.3f} %, "
            f"fy error {100 * (res.camera.fy / cam.fy - 1):+.3f} %, rejected {len(res.rejected)}"
        )


if __name__ == "__main__":
    main()
