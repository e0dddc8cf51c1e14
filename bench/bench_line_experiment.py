"""The paper's line experiment (section 8.2, Table 2) on the simulated teaching cell.

N strokes of a 15 cm straight line on the ABS plate with non-uniform finger pressure (the
simulator's ``pressure_variation``, a different random pressure profile per seed); per stroke
every method's contact path is thinned to 15 points at equal time steps (the paper's 15
contact points per trace) and scored against the simulator's true stroke: mean deviation from
the true polyline and the standard deviation of the step length (Eq. 13), in mm.

Each stroke is rendered, fused and segmented once; the four methods run on the same
segmented frames. Usage::

    .venv/bin/python bench/bench_line_experiment.py --strokes 30 --json docs/line_experiment.json \
        --plots docs/img

Results and the paper's numbers: ``docs/results.md``, section "Line experiment".
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from thermoteach_app.core.estimator.config import METHODS, EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator
from thermoteach_app.core.estimator.source import contact_path_from_points, split_cloud, thin_contact_path
from thermoteach_app.core.evaluation import evaluate_points
from thermoteach_app.core.fusion import fuse_frame
from thermoteach_app.core.segmentation import ClassicalSegmenter, segment
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

#: Table 2 of the paper (real data): mean deviation and step-length std, mm.
PAPER = {
    "anchor": (9.046, 3.989),
    "temperature": (2.842, 7.943),
    "divergence": (2.185, 3.506),
}


def run_stroke(seed: int, args: argparse.Namespace) -> dict:
    """Render one stroke, run the four methods, return their figures and the plot data."""
    cfg = SimulationConfig(
        object=args.object,
        stroke=args.stroke,
        length_m=args.length,
        speed_m_s=args.speed,
        material="abs",
        pressure_variation=args.pressure_variation,
        depth_scale=args.depth_scale,
        rgb_scale=args.rgb_scale,
        seed=seed,
    )
    t0 = time.perf_counter()
    cell = SimulatedCell(cfg)
    frames = []
    segmenter = ClassicalSegmenter()
    last_cloud = None
    touching = []
    while (frame := cell.read()) is not None:
        truth = cell.truth()
        cloud = fuse_frame(frame, cell.rig)
        labels = segment(cloud, args.segmentation, truth_pixel_labels=truth.labels, segmenter=segmenter)
        frames.append((frame.index, frame.time_s, *split_cloud(cloud, labels)))
        if truth.contact_point_sensor is not None:
            last_cloud = frames[-1]
            touching.append(frame.index)
    t_render = time.perf_counter() - t0
    stroke = cell.stroke_truth()
    out: dict = {"seed": seed, "frames": len(frames), "render_fuse_segment_s": t_render, "methods": {}}
    paths = {}
    for method in METHODS:
        est_cfg = EstimatorConfig(method=method, **args.overrides)
        est = ContactEstimator(est_cfg)
        pts = []
        t1 = time.perf_counter()
        for f in frames:
            pts += est.step(*f)
        pts += est.finish()
        dt = time.perf_counter() - t1
        path = contact_path_from_points(pts, [f[0] for f in frames], cell.rig, est_cfg)
        thin = thin_contact_path(path, args.points)
        e = evaluate_points(thin.positions_sensor_m, stroke.polyline_sensor)
        e_all = evaluate_points(path.positions_sensor_m, stroke.polyline_sensor)
        got = [int(i) for i in path.frame_indices]
        out["methods"][method] = {
            **e.to_dict(),
            "all_points": e_all.to_dict(),
            # frames from the true touch-down / lift-off to the first / last contact point
            "touch_down_error_frames": (min(got) - touching[0]) if got and touching else None,
            "lift_off_error_frames": (max(got) - touching[-1]) if got and touching else None,
            "estimator_ms_per_frame": 1e3 * dt / len(frames),
        }
        paths[method] = thin.positions_sensor_m
    out["_plot"] = {
        "paths": paths,
        "stroke": stroke.polyline_sensor,
        "normals": stroke.extra["normals_sensor"],
        "cloud": last_cloud,
    }
    return out


def summarize(results: list[dict]) -> dict:
    """Mean over strokes of each method's per-stroke figures (and their spread)."""
    summary = {}
    for method in METHODS:
        md = np.array([r["methods"][method]["mean_deviation_mm"] for r in results], dtype=float)
        sd = np.array([r["methods"][method]["step_length_std_mm"] for r in results], dtype=float)
        mx = np.array([r["methods"][method]["max_deviation_mm"] for r in results], dtype=float)
        n = np.array([r["methods"][method]["n_points"] for r in results], dtype=float)
        down = [r["methods"][method]["touch_down_error_frames"] for r in results]
        up = [r["methods"][method]["lift_off_error_frames"] for r in results]
        summary[method] = {
            "mean_deviation_mm": float(np.nanmean(md)),
            "mean_deviation_mm_std_over_strokes": float(np.nanstd(md)),
            "step_length_std_mm": float(np.nanmean(sd)),
            "step_length_std_mm_std_over_strokes": float(np.nanstd(sd)),
            "max_deviation_mm": float(np.nanmax(mx)),
            "points_per_stroke": float(n.mean()),
            # strokes whose first / last contact point is in the true touch-down / lift-off frame
            "touch_down_right_frame": float(np.mean([d == 0 for d in down])),
            "lift_off_right_frame": float(np.mean([u == 0 for u in up])),
            "touch_down_error_frames": down,
            "lift_off_error_frames": up,
        }
    return summary


def _stroke_frame(polyline: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Origin, along-track and lateral unit vectors of a straight stroke (sensor frame)."""
    origin = polyline[0]
    along = polyline[-1] - polyline[0]
    along /= np.linalg.norm(along)
    lateral = np.cross(along, normals[len(normals) // 2])
    return origin, along, lateral / np.linalg.norm(lateral)


def plot(
    results: list[dict],
    summary: dict,
    plot_dir: Path,
    prefix: str = "line_experiment",
    with_paper: bool = True,
) -> list[Path]:
    """Bar chart of the figures against the paper, and one stroke's points over its heat trace."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    files = []
    labels = ["1 anchor", "2 temperature", "3 divergence", "ours spatiotemporal"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    x = np.arange(len(METHODS))
    for ax, key, title, pidx in (
        (axes[0], "mean_deviation_mm", "Mean deviation (mm)", 0),
        (axes[1], "step_length_std_mm", "Std of step length, Eq. 13 (mm)", 1),
    ):
        sim = [summary[m][key] for m in METHODS]
        err = [summary[m][key + "_std_over_strokes"] for m in METHODS]
        ax.bar(x - 0.2, sim, 0.4, yerr=err, capsize=3, label=f"simulated cell ({len(results)} strokes)")
        if with_paper:
            paper = [PAPER[m][pidx] if m in PAPER else np.nan for m in METHODS]
            ax.bar(x + 0.2, paper, 0.4, label="paper, Table 2 (real data)", color="0.7")
        ax.set_xticks(x, labels, rotation=20)
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    f = plot_dir / f"{prefix}_bars.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)

    r = results[0]["_plot"]
    origin, along, lateral = _stroke_frame(r["stroke"], r["normals"])
    fig, axes = plt.subplots(len(METHODS), 1, figsize=(10, 9), sharex=True)
    cloud = r["cloud"]
    for ax, method, label in zip(axes, METHODS, labels, strict=True):
        if cloud is not None:
            rel = cloud[2] - origin
            s, lat = rel @ along * 1e3, rel @ lateral * 1e3
            tp = r["stroke"] - origin
            lat_range = np.abs(tp @ lateral).max() * 1e3 + 20
            keep = (
                (np.abs(lat) < lat_range)
                & (s > -15)
                & (s < np.linalg.norm(r["stroke"][-1] - origin) * 1e3 + 15)
            )
            sc = ax.scatter(s[keep], lat[keep], c=cloud[3][keep], s=2, cmap="inferno", rasterized=True)
        tp = r["stroke"] - origin
        ax.plot(tp @ along * 1e3, tp @ lateral * 1e3, "c-", lw=1, label="true stroke")
        p = r["paths"][method] - origin
        ax.plot(
            p @ along * 1e3,
            p @ lateral * 1e3,
            "o-",
            color="lime",
            ms=4,
            lw=1,
            label=f"{label}: contact points",
        )
        lim = np.abs((r["stroke"] - origin) @ lateral).max() * 1e3 + 20
        ax.set_ylim(-lim, lim)
        ax.set_ylabel("lateral (mm)")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("along the stroke (mm)")
    if cloud is not None:
        fig.colorbar(sc, ax=axes, label="temperature at the last contact frame (C)")
    f = plot_dir / f"{prefix}_stroke.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--strokes", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--points", type=int, default=15, help="contact points per stroke (paper: 15)")
    ap.add_argument(
        "--depth-scale", type=float, default=0.5, help="3D sensor resolution factor (default 0.5)"
    )
    ap.add_argument("--rgb-scale", type=float, default=0.25)
    ap.add_argument("--speed", type=float, default=0.03, help="finger speed m/s")
    ap.add_argument("--pressure-variation", type=float, default=0.3)
    ap.add_argument("--segmentation", choices=("truth", "classical", "network"), default="truth")
    ap.add_argument(
        "--stroke",
        default="line",
        help="stroke shape (simulator: line, arc, zigzag, spiral); other than line it is the paper's section 8.3",
    )
    ap.add_argument("--object", default="plate", help="work object (simulator: plate, cylinder, freeform)")
    ap.add_argument("--length", type=float, default=0.15, help="stroke length, m (paper: 0.15)")
    ap.add_argument("--plot-prefix", default="line_experiment", help="file name prefix of the plots")
    ap.add_argument("--json", type=Path, default=None, help="write all figures here")
    ap.add_argument("--plots", type=Path, default=None, help="folder for line_*.png")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override an EstimatorConfig default, e.g. --set refine_radius_m=0 (repeatable)",
    )
    args = ap.parse_args()
    args.overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        args.overrides[name] = json.loads(value)
    results = []
    t0 = time.perf_counter()
    for k in range(args.strokes):
        r = run_stroke(args.first_seed + k, args)
        results.append(r)
        line = "  ".join(
            f"{m}: {r['methods'][m]['mean_deviation_mm']:.2f}/{r['methods'][m]['step_length_std_mm']:.2f}"
            for m in METHODS
        )
        print(
            f"stroke {k + 1}/{args.strokes} seed {r['seed']} ({r['render_fuse_segment_s']:.0f} s)  mean dev/step std mm  {line}",
            flush=True,
        )
    summary = summarize(results)
    print(
        f"\n{args.strokes} strokes ({args.stroke} on the {args.object}), {args.points} points each, "
        f"segmentation {args.segmentation}, depth scale {args.depth_scale}"
    )
    print(
        f"{'method':16s} {'mean dev (mm)':>14s} {'step std (mm)':>14s} {'max dev (mm)':>13s} "
        f"{'down ok':>8s} {'lift ok':>8s}   paper (mean dev / step std)"
    )
    for m in METHODS:
        s = summary[m]
        paper = f"{PAPER[m][0]:.3f} / {PAPER[m][1]:.3f}" if m in PAPER else "-"
        print(
            f"{m:16s} {s['mean_deviation_mm']:14.3f} {s['step_length_std_mm']:14.3f} {s['max_deviation_mm']:13.3f} "
            f"{s['touch_down_right_frame']:8.0%} {s['lift_off_right_frame']:8.0%}   {paper}"
        )
    print(f"total {time.perf_counter() - t0:.0f} s")
    if args.plots is not None:
        paper = args.stroke == "line" and args.object == "plate"
        for f in plot(results, summary, args.plots, args.plot_prefix, with_paper=paper):
            print("wrote", f)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        clean = [{k: v for k, v in r.items() if k != "_plot"} for r in results]
        args.json.write_text(
            json.dumps(
                {
                    "settings": vars(args) | {"json": str(args.json), "plots": str(args.plots)},
                    "summary": summary,
                    "strokes": clean,
                },
                indent=1,
            )
        )
        print("wrote", args.json)


if __name__ == "__main__":
    main()
