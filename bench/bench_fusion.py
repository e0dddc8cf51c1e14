"""Fusion time per frame: full-resolution frame and a ~300k-point object region.

Run: .venv/bin/python bench/bench_fusion.py [--repeats N]

The scene is analytic (no simulator): a plane 1 m in front of the sensor, tilted like the
cell's table, with smooth RGB and thermal images. Times are medians over the repeats, also
given as ratios to two baselines measured in the same process:

* ``copy``: one copy of the 1280 x 1024 float32 depth image (a floor for any per-frame work);
* ``numpy``: a straightforward NumPy/OpenCV fusion of the same points (cv2.projectPoints,
  z-buffer by sort + np.minimum.reduceat, 3x3 erosion, NumPy bilinear sampling), thermal only,
  without the slope-aware tolerance or the per-tap depth test.
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np

from thermoteach_app.core.frames import Frame, Rig
from thermoteach_app.core.fusion import Fuser, FusionConfig, PixelBox
from thermoteach_app.core.sensors.simulated.rig import default_rig


def plane_frame(rig: Rig) -> Frame:
    dc = rig.depth_camera
    n = np.array([0.1, -0.6, -0.8])
    n /= np.linalg.norm(n)
    rays = dc.pixel_rays()
    depth = (n @ [0.0, 0.0, 1.0]) / (rays @ n)
    depth = np.where(depth > 0, depth, np.nan).astype(np.float32)
    rc, tc = rig.rgb_camera, rig.thermal_camera
    u, v = np.meshgrid(np.arange(rc.width), np.arange(rc.height))
    rgb = np.stack([u % 256, v % 256, (u + v) % 256], axis=2).astype(np.uint8)
    u, v = np.meshgrid(np.arange(tc.width), np.arange(tc.height))
    thermal = (22.0 + 0.02 * u + 3.0 * np.sin(v / 10.0)).astype(np.float32)
    return Frame(0, depth, rgb, thermal, {"depth": 0.0, "rgb": 0.0, "thermal": 0.0})


def numpy_fusion(frame: Frame, rig: Rig, rays: np.ndarray, box: PixelBox) -> np.ndarray:
    """Baseline: thermal temperature per point, plain NumPy + OpenCV, no compiled loops."""
    import cv2

    d = frame.depth_m[box.row0 : box.row1, box.col0 : box.col1].ravel()
    r = rays[box.row0 : box.row1, box.col0 : box.col1].reshape(-1, 3)
    ok = np.isfinite(d)
    xyz = r[ok] * d[ok, None]
    cam, T = rig.thermal_camera, rig.T_thermal_sensor
    rvec, _ = cv2.Rodrigues(T.rotation)
    uv = cv2.projectPoints(xyz.reshape(-1, 1, 3), rvec, T.translation, cam.K, cam.dist_array)[0].reshape(
        -1, 2
    )
    z = xyz @ T.rotation[2] + T.translation[2]
    col, row = np.rint(uv[:, 0]).astype(np.int64), np.rint(uv[:, 1]).astype(np.int64)
    inside = (col >= 0) & (col < cam.width) & (row >= 0) & (row < cam.height)
    flat = np.where(inside, row * cam.width + col, cam.width * cam.height)
    order = np.argsort(flat, kind="stable")
    fs = flat[order]
    starts = np.flatnonzero(np.r_[True, fs[1:] != fs[:-1]])
    zbuf = np.full(cam.width * cam.height + 1, np.inf, np.float32)
    zbuf[fs[starts]] = np.minimum.reduceat(z[order], starts)
    zimg = cv2.erode(zbuf[:-1].reshape(cam.height, cam.width), np.ones((3, 3), np.uint8))
    visible = inside & (z <= zimg.ravel()[np.minimum(flat, cam.width * cam.height - 1)] + 0.004)
    uc = np.clip(uv[:, 0], 0, cam.width - 1.001)
    vc = np.clip(uv[:, 1], 0, cam.height - 1.001)
    c0, r0 = uc.astype(np.int64), vc.astype(np.int64)
    a, b = uc - c0, vc - r0
    img = frame.thermal_c
    t = (1 - b) * ((1 - a) * img[r0, c0] + a * img[r0, c0 + 1]) + b * (
        (1 - a) * img[r0 + 1, c0] + a * img[r0 + 1, c0 + 1]
    )
    return np.where(visible, t, np.nan)


def median_time(fn, repeats: int) -> tuple[float, float]:
    """Median wall time and median process CPU time (s) of ``fn`` over ``repeats`` calls."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return float(np.median(walls)), float(np.median(cpus))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    import numba

    rig = default_rig()
    frame = plane_frame(rig)
    t0 = time.perf_counter()
    fuser = Fuser(rig)
    t_init = time.perf_counter() - t0
    t0 = time.perf_counter()
    cloud = fuser.fuse(frame)
    t_first = time.perf_counter() - t0
    h, w = frame.depth_m.shape
    side = 548  # 548 x 548 = 300k depth pixels around the image centre
    box = PixelBox(h // 2 - side // 2, h // 2 + side // 2, w // 2 - side // 2, w // 2 + side // 2)
    region_cloud = fuser.fuse(frame, box)
    rays = rig.depth_camera.pixel_rays()
    full_box = PixelBox(0, h, 0, w)

    t_copy, _ = median_time(lambda: frame.depth_m.copy(), args.repeats)
    np_reps = max(3, args.repeats // 3)
    t_np_full, _ = median_time(lambda: numpy_fusion(frame, rig, rays, full_box), np_reps)
    t_np_region, _ = median_time(lambda: numpy_fusion(frame, rig, rays, box), np_reps)
    print(
        f"depth {w}x{h}, rgb {rig.rgb_camera.width}x{rig.rgb_camera.height}, thermal "
        f"{rig.thermal_camera.width}x{rig.thermal_camera.height}; medians of {args.repeats} runs"
    )
    print(
        f"Fuser init (ray cache): {t_init * 1e3:.0f} ms; first fuse (numba compile or cache load): {t_first:.2f} s"
    )
    print(f"baseline depth copy: {t_copy * 1e3:.2f} ms; numpy baseline (thermal only): full "
          f"{t_np_full * 1e3:.0f} ms, region {t_np_region * 1e3:.0f} ms")  # fmt: skip
    print(f"region: {len(region_cloud)} points (full frame {len(cloud)}), thermal valid "
          f"{region_cloud.thermal_valid.mean():.3f}, rgb valid {region_cloud.rgb_valid.mean():.3f}")  # fmt: skip
    for threads in sorted({numba.config.NUMBA_NUM_THREADS, 1}, reverse=True):
        fuser_t = Fuser(rig, FusionConfig(num_threads=threads))
        fuser_t.fuse(frame)
        for name, region, t_np in (("full frame", None, t_np_full), ("region 300k", box, t_np_region)):
            wall, cpu = median_time(partial(fuser_t.fuse, frame, region), args.repeats)
            print(
                f"threads {threads} {name:>12}: wall {wall * 1e3:6.1f} ms ({1 / wall:4.0f} frames/s), "
                f"cpu {cpu * 1e3:6.1f} ms; {wall / t_copy:5.0f}x depth copy, numpy baseline {t_np / wall:4.1f}x slower"
            )


if __name__ == "__main__":
    main()
