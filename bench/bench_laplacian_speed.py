"""Speed of the surface Laplacian: stencil build vs robust_laplacian, and stencil apply.

Targets (issue 3): building the gfdm stencil at least as fast as robust_laplacian builds its
Laplacian on the same cloud (measured here, in the same process); applying a stencil to a new
temperature frame within 5 ms for a candidate region of 5k points and within 100 ms for a whole
object of 100k points.

Clouds: the paper's board (0.1 m at 0.5 mm, 40 401 points), and 100 000 random points on a
cylinder patch (R = 0.2 m) at the board's density (0.5 mm mean spacing, about 300 neighbours per
point at the default 5 mm radius: the hard case) and at 1 mm spacing. Times are the median of
``--repeat`` runs after a warm-up (numba compiles once per machine, cached on disk).

Usage::

    .venv/bin/python bench/bench_laplacian_speed.py [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from thermoteach_app.core import build_laplacian_stencil


def board_cloud() -> np.ndarray:
    g = np.arange(201) * 0.0005
    x, y = np.meshgrid(g, g, indexing="ij")
    return np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]


def cylinder_cloud(n: int, spacing: float, seed: int = 0) -> np.ndarray:
    """n random points on a cylinder patch (R = 0.2 m) with mean spacing ``spacing`` (m)."""
    rng = np.random.default_rng(seed)
    side = np.sqrt(n) * spacing
    a, y = rng.uniform(0, side, n), rng.uniform(0, side, n)
    rc = 0.2
    return np.c_[rc * np.sin(a / rc), y, rc * (1 - np.cos(a / rc))]


def median_time(fn, repeat: int) -> tuple[float, object]:
    """Median wall time (s) of ``repeat`` calls, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def median_cpu(fn, repeat: int) -> float:
    """Median process CPU time (s, all threads): steadier than wall time on a loaded machine."""
    times = []
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        times.append(time.process_time() - c0)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    import robust_laplacian

    t0 = time.perf_counter()
    build_laplacian_stencil(cylinder_cloud(2000, 0.0005), radius=0.005, degree=2)  # warm-up / compile
    build_laplacian_stencil(cylinder_cloud(2000, 0.0005), radius=0.005, method="paper")
    print(f"warm-up (numba compile or cache load): {time.perf_counter() - t0:.2f} s")
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f} (shared machine)")
    res: dict = {"repeat": args.repeat, "load_average": os.getloadavg()[0], "clouds": []}
    rng = np.random.default_rng(1)
    clouds = [("board 0.5 mm", board_cloud()), ("cylinder 100k, 0.5 mm", cylinder_cloud(100_000, 0.0005)),
              ("cylinder 100k, 1 mm", cylinder_cloud(100_000, 0.001))]  # fmt: skip
    for name, pts in clouds:
        n = len(pts)
        t_rl, _ = median_time(lambda pts=pts: robust_laplacian.point_cloud_laplacian(pts), args.repeat)
        c_rl = median_cpu(lambda pts=pts: robust_laplacian.point_cloud_laplacian(pts), args.repeat)
        row = {"cloud": name, "n_points": n, "robust_build_s": t_rl, "robust_build_cpu_s": c_rl}
        for degree in (2, 4):
            t_b, st = median_time(
                lambda pts=pts, d=degree: build_laplacian_stencil(pts, degree=d), args.repeat
            )
            c_b = median_cpu(lambda pts=pts, d=degree: build_laplacian_stencil(pts, degree=d), args.repeat)
            row[f"gfdm{degree}_build_s"] = t_b
            row[f"gfdm{degree}_build_cpu_s"] = c_b
            row[f"gfdm{degree}_ratio_robust_over_gfdm"] = t_rl / t_b
            row[f"gfdm{degree}_cpu_ratio_robust_over_gfdm"] = c_rl / c_b
            row["nnz_per_row"] = st.matrix.nnz / n
        t_p, _ = median_time(lambda pts=pts: build_laplacian_stencil(pts, method="paper"), args.repeat)
        row["paper_build_s"] = t_p
        # apply: whole cloud, and a 5k-point candidate region (a disc) with neighbours from the cloud
        st = build_laplacian_stencil(pts, degree=2)
        centre = pts[np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1))]
        at = np.argsort(np.linalg.norm(pts - centre, axis=1))[:5000]
        sub = build_laplacian_stencil(pts, degree=2, at=at)
        # per-frame use in the estimator: a stencil for the candidate region only, built on the
        # region plus a margin of one radius (the local cloud), as the estimator does each frame
        order = np.argsort(np.linalg.norm(pts - centre, axis=1))
        r_region = np.linalg.norm(pts[order[4999]] - centre)
        local = pts[order[: np.searchsorted(np.linalg.norm(pts[order] - centre, axis=1), r_region + 0.005)]]
        t_local, _ = median_time(lambda local=local: build_laplacian_stencil(local, at=np.arange(5000)), 10)
        row["build_5k_region_ms"] = 1e3 * t_local
        row["build_5k_region_local_points"] = int(len(local))
        frames = [20.0 + rng.normal(0, 0.05, n) for _ in range(5)]
        for label, s in (("all", st), ("5k", sub)):
            s @ frames[0]
            times = []
            for i in range(50):
                t0 = time.perf_counter()
                s @ frames[i % 5]
                times.append(time.perf_counter() - t0)
            row[f"apply_{label}_ms_median"] = 1e3 * float(np.median(times))
            row[f"apply_{label}_ms_p95"] = 1e3 * float(np.percentile(times, 95))
            t0 = time.perf_counter()
            for i in range(20):
                s.matrix @ frames[i % 5]
            row[f"apply_{label}_scipy_ms"] = 1e3 * (time.perf_counter() - t0) / 20
        res["clouds"].append(row)
        print(
            f"{name}: N={n}, {row['nnz_per_row']:.0f} neighbours/point | build: robust_laplacian "
            f"{t_rl:.2f} s (cpu {c_rl:.2f}), gfdm deg 2 {row['gfdm2_build_s']:.2f} s (cpu "
            f"{row['gfdm2_build_cpu_s']:.2f}; robust/gfdm {row['gfdm2_ratio_robust_over_gfdm']:.2f} wall, "
            f"{row['gfdm2_cpu_ratio_robust_over_gfdm']:.2f} cpu), deg 4 {row['gfdm4_build_s']:.2f} s "
            f"({row['gfdm4_ratio_robust_over_gfdm']:.2f} wall, {row['gfdm4_cpu_ratio_robust_over_gfdm']:.2f} cpu), paper "
            f"{t_p:.2f} s | apply all {row['apply_all_ms_median']:.1f} ms (p95 {row['apply_all_ms_p95']:.1f}, scipy "
            f"{row['apply_all_scipy_ms']:.1f}), 5k rows {row['apply_5k_ms_median']:.2f} ms "
            f"(p95 {row['apply_5k_ms_p95']:.2f}) | build for a 5k-point region "
            f"({row['build_5k_region_local_points']} local points) {row['build_5k_region_ms']:.0f} ms",
            flush=True,
        )
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
