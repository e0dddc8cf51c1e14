"""Viewpoint sweep of the contact estimator (issue 8): conditions the estimator was not tuned to.

Configurations: the 3D sensor's view angle off the work surface's normal x the finger's lean
relative to the stroke (the wrist behind the finger, ahead of it, to its side) x frame rate x
stroke and object, on seeds never used for tuning (7000 and up). Each configuration is rendered,
fused and segmented once (cached under ``--cache``, keyed by the simulation's settings, so a
changed estimator re-runs in seconds); every estimator method then runs on the same frames.

Per configuration and method: coverage of the true stroke (%), mean and max deviation (mm),
step-length std over 15 points (paper Eq. 13, mm), mean lag along the track (mm; positive:
behind the finger), and the points against the frames in contact. Usage::

    .venv/bin/python bench/bench_viewpoints.py --json docs/viewpoints.json --plot docs/img/viewpoints.png
    .venv/bin/python bench/bench_viewpoints.py --quick            # 12 configurations

Results: ``docs/results.md``, section "Viewpoint sweep".
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import pickle
import time
from pathlib import Path

import numpy as np

from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator
from thermoteach_app.core.estimator.source import contact_path_from_points, split_cloud, thin_contact_path
from thermoteach_app.core.evaluation import evaluate_points, project_onto_polyline
from thermoteach_app.core.fusion import fuse_frame
from thermoteach_app.core.segmentation import ClassicalSegmenter, segment
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

METHODS = ("anchor", "divergence", "spatiotemporal")
#: Seeds of the sweep: never used while tuning the estimator (tuning used 100-130 and 900-901).
SEEDS = (7001, 7002, 7003)


def configurations(quick: bool) -> list[dict]:
    """The sweep's simulation settings (each a dict of SimulationConfig fields)."""
    views = (0.0, 30.0, 60.0) if quick else (0.0, 15.0, 30.0, 45.0, 60.0)
    leans = ("along", "against") if quick else ("along", "against", "left")
    out = [
        {"sensor_view_angle_deg": v, "hand_lean": lean, "stroke": "line", "object": "plate"}
        for v, lean in itertools.product(views, leans)
    ]
    rates = (30.0,) if quick else (30.0, 60.0)
    for v, rate in itertools.product((0.0, 45.0), rates):
        out.append({"sensor_view_angle_deg": v, "hand_lean": "against", "frame_rate_hz": rate})
    shapes = [("arc", "plate"), ("line", "cylinder")]
    for (stroke, obj), v in itertools.product(shapes, (0.0, 45.0)):
        out.append({"sensor_view_angle_deg": v, "hand_lean": "against", "stroke": stroke, "object": obj})
    return out


def render(sim: dict, seed: int, args: argparse.Namespace) -> dict:
    """Frames (segmented, split for the estimator), truth and rig of one configuration (cached)."""
    settings = {"depth_scale": args.depth_scale, "rgb_scale": args.rgb_scale, "seed": seed, **sim}
    key = hashlib.sha1(json.dumps([settings, args.segmentation], sort_keys=True).encode()).hexdigest()[:16]
    f = args.cache / f"{key}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    cell = SimulatedCell(SimulationConfig(**settings))
    segmenter = ClassicalSegmenter()
    frames, contact = [], []
    while (frame := cell.read()) is not None:
        truth = cell.truth()
        cloud = fuse_frame(frame, cell.rig)
        labels = segment(cloud, args.segmentation, truth_pixel_labels=truth.labels, segmenter=segmenter)
        frames.append((frame.index, frame.time_s, *split_cloud(cloud, labels)))
        contact.append(truth.contact_point_sensor is not None)
    st = cell.stroke_truth()
    data = {
        "frames": frames,
        "contact": contact,
        "polyline": st.polyline_sensor,
        "times": st.times_s,
        "rig": cell.rig,
    }
    args.cache.mkdir(parents=True, exist_ok=True)
    f.write_bytes(pickle.dumps(data))
    return data


def figures(data: dict, method: str) -> dict:
    """Run one method on cached frames and score it against the true stroke."""
    cfg = EstimatorConfig(method=method)
    est = ContactEstimator(cfg)
    pts = []
    for fr in data["frames"]:
        pts += est.step(*fr)
    pts += est.finish()
    path = contact_path_from_points(pts, [f[0] for f in data["frames"]], data["rig"], cfg)
    poly = data["polyline"]
    out = {"points": len(path), "contact_frames": int(sum(data["contact"])), **est.stats.to_dict()}
    if len(path) < 2:
        return out | {"coverage_pct": 0.0}
    every = evaluate_points(path.positions_sensor_m, poly)
    thinned = thin_contact_path(path, 15)
    thin = evaluate_points(thinned.positions_sensor_m, poly)
    _, arc = project_onto_polyline(path.positions_sensor_m, poly)
    s_poly = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    # the first passage: a pause or rest makes the stroke's times non-decreasing, not increasing
    s_true = np.interp(path.times_s, data["times"], s_poly)
    # the step lengths the true finger made between the thinned points' times: the finger
    # accelerates after touch-down and slows before lift-off, so even a perfect estimate has a
    # step-length std when the 15 points reach into those phases (at 30-60 Hz they do, at 10 Hz
    # the first point comes later); the std of the difference is the estimator's own part
    s_thin = np.interp(thinned.times_s, data["times"], s_poly)
    true_steps = np.diff(s_thin)
    est_steps = np.linalg.norm(np.diff(thinned.positions_sensor_m, axis=0), axis=1)
    return out | {
        "coverage_pct": every.coverage_pct,
        "mean_deviation_mm": every.mean_deviation_mm,
        "max_deviation_mm": every.max_deviation_mm,
        "step_length_std_mm": thin.step_length_std_mm,
        "true_step_std_mm": float(np.std(true_steps) * 1e3),
        "step_error_std_mm": float(np.std(est_steps - true_steps) * 1e3),
        "lag_mm": float(np.mean(s_true - arc) * 1e3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="12 configurations, one seed")
    ap.add_argument("--seeds", type=int, nargs="*", default=None, help=f"seeds (default {SEEDS})")
    ap.add_argument(
        "--depth-scale", type=float, default=0.5, help="3D sensor resolution (default 0.5: the app's)"
    )
    ap.add_argument("--rgb-scale", type=float, default=0.25)
    ap.add_argument("--segmentation", choices=("truth", "classical"), default="truth")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/thermoteach-bench-cache"))
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--plot", type=Path, default=None)
    args = ap.parse_args()
    seeds = args.seeds or (SEEDS[:1] if args.quick else SEEDS)
    rows = []
    t0 = time.perf_counter()
    for sim in configurations(args.quick):
        for seed in seeds:
            data = render(sim, seed, args)
            for method in METHODS:
                r = {"sim": sim, "seed": seed, "method": method, **figures(data, method)}
                rows.append(r)
                print(
                    f"{json.dumps(sim):100s} seed {seed} {method:15s} cov {r['coverage_pct']:5.1f} % "
                    f"mean {r.get('mean_deviation_mm', np.nan):.2f} max {r.get('max_deviation_mm', np.nan):.2f} "
                    f"step std {r.get('step_length_std_mm', np.nan):.2f} (true {r.get('true_step_std_mm', np.nan):.2f}, "
                    f"error {r.get('step_error_std_mm', np.nan):.2f}) lag {r.get('lag_mm', np.nan):+.2f} mm "
                    f"({r['points']}/{r['contact_frames']} points)",
                    flush=True,
                )
    print(f"total {time.perf_counter() - t0:.0f} s")
    summary = summarize(rows)
    for line in summary["lines"]:
        print(line)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rows": rows, "summary": summary["targets"]}, indent=1))
    if args.plot is not None:
        plot(rows, args.plot)


def summarize(rows: list[dict]) -> dict:
    """The issue's targets over all configurations: worst case per method."""

    def worst(method: str, key: str, fn) -> float:  # noqa: ANN001
        vals = [r.get(key, np.nan) for r in rows if r["method"] == method]
        return float(fn(np.array(vals, dtype=float)))

    t = {
        "min_coverage_pct": {m: worst(m, "coverage_pct", np.nanmin) for m in METHODS},
        "max_mean_deviation_mm": {m: worst(m, "mean_deviation_mm", np.nanmax) for m in METHODS},
        "max_step_length_std_mm": {m: worst(m, "step_length_std_mm", np.nanmax) for m in METHODS},
        "max_step_error_std_mm": {m: worst(m, "step_error_std_mm", np.nanmax) for m in METHODS},
        "max_abs_lag_mm": {
            m: float(np.nanmax(np.abs([r.get("lag_mm", np.nan) for r in rows if r["method"] == m])))
            for m in METHODS
        },
    }
    pairs = {}
    for r in rows:
        pairs.setdefault((json.dumps(r["sim"]), r["seed"]), {})[r["method"]] = r.get(
            "mean_deviation_mm", np.nan
        )
    gains = [1 - p["spatiotemporal"] / p["divergence"] for p in pairs.values() if p.get("divergence")]
    t["spatiotemporal_gain_over_divergence"] = {
        "min": float(np.min(gains)),
        "median": float(np.median(gains)),
    }
    lines = [
        "targets (issue 8): coverage >= 90 %, divergence mean <= 1.0 mm and step std <= 1.0 mm, "
        "spatiotemporal >= 20 % better than divergence, |lag| <= 1 mm",
    ]
    for k, v in t.items():
        lines.append(f"  {k}: " + ", ".join(f"{m} {x:.2f}" for m, x in v.items()))
    return {"targets": t, "lines": lines}


def plot(rows: list[dict], out: Path) -> None:
    """Mean deviation and step std per configuration (one bar group per configuration)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    configs = []
    for r in rows:
        k = json.dumps(r["sim"])
        if k not in configs:
            configs.append(k)
    fig, axes = plt.subplots(3, 1, figsize=(14, 10), sharex=True)
    x = np.arange(len(configs))
    for ax, key, title in (
        (axes[0], "mean_deviation_mm", "mean deviation (mm)"),
        (axes[1], "step_length_std_mm", "step-length std, 15 points (mm)"),
        (axes[2], "coverage_pct", "coverage (%)"),
    ):
        for k, method in enumerate(METHODS):
            vals = [
                np.nanmean(
                    [r.get(key, np.nan) for r in rows if r["method"] == method and json.dumps(r["sim"]) == c]
                )
                for c in configs
            ]
            ax.bar(x + (k - 1) * 0.27, vals, 0.27, label=method)
        ax.set_ylabel(title)
    axes[0].axhline(1.0, color="k", lw=0.8, ls="--")
    axes[1].axhline(1.0, color="k", lw=0.8, ls="--")
    axes[2].axhline(90.0, color="k", lw=0.8, ls="--")
    axes[0].legend(fontsize=8)
    labels = []
    for c in configs:
        d = json.loads(c)
        labels.append(
            f"{d.get('sensor_view_angle_deg', 53):.0f} deg, {d.get('hand_lean', 'fixed')}\n"
            f"{d.get('stroke', 'line')}/{d.get('object', 'plate')} {d.get('frame_rate_hz', 10):.0f} Hz"
        )
    axes[2].set_xticks(x, labels, rotation=60, fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print("wrote", out)


if __name__ == "__main__":
    main()
