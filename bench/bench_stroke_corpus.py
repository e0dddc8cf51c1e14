"""A corpus of varied simulated strokes, from the teaching cell to a checked, exported UR program.

Each stroke is rendered, fused and segmented (classical segmentation, as ``process``), its
contact path estimated (``EstimatorConfig()`` defaults), and planned, checked and exported for a
UR5e and a UR10e at the rig's placement with the planning parameters ``check``/``export`` use
(roll from the direction of travel, its rate bound from the joint speed, ``--speed``, a TCP).
Per stroke it measures:

* contact accuracy: the estimator's contact points against the true stroke (mean, p95, max, mm);
* coverage: the fraction of the true stroke's length within 3 mm of the robot's contact path,
  and the stretches of the true stroke without a kept contact point within 3 mm
  (``contact_gaps_mm``: start and end along the stroke, mm; 3 mm or longer);
* outliers removed by the planner;
* roll change about the tool axis between consecutive contact waypoints (max, p95, degrees),
  and the roll turned at the places where the finger rested (a pause, the rest at the end);
* the commanded TCP speed of every contact move (``move_speeds``) against ``--speed``;
* the robot path's deviation from the true stroke: the contact part sampled every 0.2 mm along
  the straight moves the URScript ``movel`` program makes, and along the joint-space playback
  (FK of linearly interpolated joints: the simulated arm and ``servoj``), both against the true
  polyline in the base frame (max, p95, mm);
* ``check`` (default checks) and the URScript export, for both arms.

Targets (issue 9): check and export pass; robot deviation <= 2 mm max and <= 1 mm p95; roll
change <= 5 degrees per waypoint and no turn at a rest (<= 1 degree); commanded contact speed
within 10 % of ``--speed``.

Rendering costs about a second a frame at depth scale 0.5 on two cores, so the rendered, fused
and segmented frames of each stroke are cached under ``--cache`` (default
``/tmp/thermoteach_corpus``), keyed by the simulation config and the source of the simulator,
fusion and segmentation (not the estimator's); the contact paths are cached keyed by that and
the estimator's config and source, so after an estimator change only the estimator runs again,
and after a planner change only the (cheap) planning. Usage::

    PYTHONPATH=. .venv/bin/python bench/bench_stroke_corpus.py --json docs/stroke_corpus.json \
        --plots docs/img

``--only NAME`` (repeatable, prefix match) runs a subset. Results: ``docs/results.md``,
section "Stroke corpus".
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "thermoteach_app"
#: Sources whose change invalidates the rendered frames (estimator excluded on purpose).
RENDER_SOURCES = (
    "core/sensors/simulated",
    "core/fusion",
    "core/segmentation",
    "core/frames.py",
    "core/geometry.py",
)
#: Sources whose change invalidates the contact paths.
ESTIMATOR_SOURCES = ("core/estimator", "core/contact_path.py")

#: Targets of issue 9.
MAX_DEV_MM, P95_DEV_MM = 2.0, 1.0
MAX_ROLL_STEP_DEG, MAX_STALL_TURN_DEG = 5.0, 1.0
SPEED_TOLERANCE = 0.10
COVERAGE_RADIUS_M = 0.003
#: The tool of the corpus: 150 mm straight along the flange axis (as the README's run example).
TCP = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
ROBOTS = ("ur5e", "ur10e")

# Polylines with sharp corners, object frame (m): a right-angle "L", a 135-degree hairpin "N",
# a square with three 90-degree corners and a 30-degree "V".
L_SHAPE = ((-0.06, -0.04), (0.04, -0.04), (0.04, 0.05))
N_SHAPE = ((-0.06, -0.04), (-0.03, 0.04), (0.0, -0.04), (0.03, 0.04))
SQUARE = ((-0.04, -0.04), (0.04, -0.04), (0.04, 0.04), (-0.04, 0.04))
V_SHAPE = ((-0.05, 0.05), (0.0, -0.04), (0.025, 0.05))


@dataclass(frozen=True)
class Stroke:
    """One corpus stroke: a name, a seed (5000+, never used for tuning) and simulator settings.

    ``tilt_deg`` tilts the plate about the table's x axis toward the sensor (a mesh object);
    ``scale`` is the 3D sensor's resolution factor (the RGB camera gets half of it, at least 0.25).
    """

    name: str
    seed: int
    sim: dict[str, Any] = field(default_factory=dict)
    scale: float = 0.5
    tilt_deg: float = 0.0


def _corpus() -> list[Stroke]:
    s: list[Stroke] = []

    def add(name: str, scale: float = 0.5, tilt: float = 0.0, **sim: Any) -> None:
        s.append(Stroke(name, 5000 + len(s), sim, scale, tilt))

    # fast ones at quarter resolution first (the slow test runs some of them)
    add("q-line-plate-80", 0.25, stroke="line", speed_m_s=0.08, length_m=0.15)
    add("q-arc-plate-50", 0.25, stroke="arc", speed_m_s=0.05, length_m=0.12)
    add("q-zigzag-plate-50", 0.25, stroke="zigzag", speed_m_s=0.05, length_m=0.12)
    add("q-L-plate-50", 0.25, stroke="polyline", speed_m_s=0.05, polyline_object_m=L_SHAPE)
    add("q-line-tilt30-50", 0.25, 30.0, stroke="line", speed_m_s=0.05, length_m=0.12)
    add("q-arc-cyl-50", 0.25, stroke="arc", object="cylinder", speed_m_s=0.05, length_m=0.12)
    add("q-line-free-50", 0.25, stroke="line", object="freeform", speed_m_s=0.05, length_m=0.15)
    add("q-line-pause-50", 0.25, stroke="line", speed_m_s=0.05, length_m=0.10, pauses=((0.05, 1.0),))
    add("q-line-lift-50", 0.25, stroke="line", speed_m_s=0.05, length_m=0.12, lifts=((0.06, 1.0),))
    add("q-line-rest-50", 0.25, stroke="line", speed_m_s=0.05, length_m=0.10, rest_end_s=1.0)
    add("q-spiral-plate-30", 0.25, stroke="spiral", speed_m_s=0.03, length_m=0.12)
    add("q-V-plate-30", 0.25, stroke="polyline", speed_m_s=0.03, polyline_object_m=V_SHAPE)
    add("q-zigzag-tilt45-30", 0.25, 45.0, stroke="zigzag", speed_m_s=0.03, length_m=0.10)
    add("q-zigzag-free-80", 0.25, stroke="zigzag", object="freeform", speed_m_s=0.08, length_m=0.15)
    # the corpus proper, depth scale 0.5
    add("line-plate-10", stroke="line", speed_m_s=0.01, length_m=0.05)
    add("line-plate-30", stroke="line", speed_m_s=0.03, length_m=0.12)
    add("arc-plate-20", stroke="arc", speed_m_s=0.02, length_m=0.10)
    add("arc-plate-80", stroke="arc", speed_m_s=0.08, length_m=0.15)
    add("zigzag-plate-30", stroke="zigzag", speed_m_s=0.03, length_m=0.12)
    add("zigzag-plate-80", stroke="zigzag", speed_m_s=0.08, length_m=0.15)
    add("spiral-plate-50", stroke="spiral", speed_m_s=0.05, length_m=0.15)
    add("N-plate-30", stroke="polyline", speed_m_s=0.03, polyline_object_m=N_SHAPE)
    add("square-plate-50", stroke="polyline", speed_m_s=0.05, polyline_object_m=SQUARE)
    add("line-tilt15-30", 0.5, 15.0, stroke="line", speed_m_s=0.03, length_m=0.12)
    add("arc-tilt30-30", 0.5, 30.0, stroke="arc", speed_m_s=0.03, length_m=0.10)
    add("zigzag-tilt45-50", 0.5, 45.0, stroke="zigzag", speed_m_s=0.05, length_m=0.12)
    add("L-tilt45-30", 0.5, 45.0, stroke="polyline", speed_m_s=0.03, polyline_object_m=L_SHAPE)
    add(
        "line-cyl-across-30",
        stroke="polyline",
        object="cylinder",
        speed_m_s=0.03,
        polyline_object_m=((0.0, -0.07), (0.0, 0.07)),
    )
    add("zigzag-cyl-50", stroke="zigzag", object="cylinder", speed_m_s=0.05, length_m=0.12)
    add("spiral-cyl-30", stroke="spiral", object="cylinder", speed_m_s=0.03, length_m=0.10)
    add("arc-free-30", stroke="arc", object="freeform", speed_m_s=0.03, length_m=0.12)
    add("L-free-50", stroke="polyline", object="freeform", speed_m_s=0.05, polyline_object_m=L_SHAPE)
    add("pause-line-30", stroke="line", speed_m_s=0.03, length_m=0.10, pauses=((0.05, 1.0),))
    add("pause-zigzag-50", stroke="zigzag", speed_m_s=0.05, length_m=0.12, pauses=((0.045, 1.0),))
    add(
        "pause-arc-cyl-20",
        stroke="arc",
        object="cylinder",
        speed_m_s=0.02,
        length_m=0.08,
        pauses=((0.04, 1.0),),
    )
    add("lift-line-30", stroke="line", speed_m_s=0.03, length_m=0.12, lifts=((0.06, 1.0),))
    add("lift-arc-tilt30-50", 0.5, 30.0, stroke="arc", speed_m_s=0.05, length_m=0.12, lifts=((0.06, 1.0),))
    add("rest-line-30", stroke="line", speed_m_s=0.03, length_m=0.10, rest_end_s=1.0)
    add(
        "rest-zigzag-free-50",
        stroke="zigzag",
        object="freeform",
        speed_m_s=0.05,
        length_m=0.12,
        rest_end_s=1.0,
    )
    # full resolution: short and fast (a frame costs about 4 s)
    add("f-line-plate-80", 1.0, stroke="line", speed_m_s=0.08, length_m=0.10)
    add("f-zigzag-plate-80", 1.0, stroke="zigzag", speed_m_s=0.08, length_m=0.10)
    add("f-L-tilt30-80", 1.0, 30.0, stroke="polyline", speed_m_s=0.08, polyline_object_m=L_SHAPE)
    return s


CORPUS: tuple[Stroke, ...] = tuple(_corpus())
#: The seeds of the corpus (5000 + position); none was used to tune anything.
SEEDS = tuple(s.seed for s in CORPUS)


# --------------------------------------------------------------------------------------------
# the cache


def _source_hash(parts: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for part in parts:
        p = PKG / part
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(str(f.relative_to(PKG)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _key(*items: Any) -> str:
    return hashlib.sha256(json.dumps(items, sort_keys=True, default=str).encode()).hexdigest()[:20]


def tilted_plate(cache: Path, tilt_deg: float) -> Path:
    """An OFF mesh of the simulator's plate (0.30 x 0.20 x 0.01 m) tilted about x toward the sensor.

    The simulator has no tilted plate, but takes any mesh and sets it on the table; the plate
    turns about the table's x axis so that its normal leans toward the sensor head (at azimuth
    -90, on the -y side), which sees it at 53 - tilt degrees instead of at a grazing angle.
    """
    f = cache / f"plate_tilt{tilt_deg:g}.off"
    if f.exists():
        return f
    a = math.radians(tilt_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    c = np.array([[x, y, z] for x in (-0.15, 0.15) for y in (-0.10, 0.10) for z in (-0.005, 0.005)])
    v = c @ rx.T
    quads = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
    tris = [t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    lines = ["OFF", f"{len(v)} {len(tris)} 0", *(f"{x:.9f} {y:.9f} {z:.9f}" for x, y, z in v)]
    lines += [f"3 {i} {j} {k}" for i, j, k in tris]
    cache.mkdir(parents=True, exist_ok=True)
    tmp = f.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(f)
    return f


def sim_config(stroke: Stroke, cache: Path) -> Any:
    """The :class:`SimulationConfig` of a corpus stroke."""
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    sim = dict(stroke.sim)
    if stroke.tilt_deg:
        sim["object"] = str(tilted_plate(cache, stroke.tilt_deg))
    return SimulationConfig(
        material="abs",
        depth_scale=stroke.scale,
        rgb_scale=max(0.25, stroke.scale / 2),
        tail_s=1.0,
        seed=stroke.seed,
        **sim,
    )


def _config_key_dict(stroke: Stroke, cfg: Any) -> dict[str, Any]:
    d = asdict(cfg)
    if stroke.tilt_deg:
        d["object"] = f"tilted plate {stroke.tilt_deg:g} deg"  # the path is in the cache
    return d


#: The segmentations each stroke's frames are stored for (one render serves both).
SEGMENTATIONS = ("classical", "truth")


def render(stroke: Stroke, cache: Path) -> Path:
    """Rendered, fused and segmented frames of a stroke (cached); returns the folder.

    The folder holds ``<segmentation>_NNNN.npz`` for each of :data:`SEGMENTATIONS` (the
    estimator's inputs: object points float32 m, temperatures float32 C, hand points float32 m,
    depth-pixel indices int32) and ``truth.json`` (rig, true stroke, per-frame true contact
    point, the config). The estimator always reads the stored copies, so a first run and a
    cached run give the same numbers.
    """
    from thermoteach_app.core.estimator.source import split_cloud
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import ClassicalSegmenter, segment
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

    cfg = sim_config(stroke, cache)
    key = _key(_config_key_dict(stroke, cfg), SEGMENTATIONS, _source_hash(RENDER_SOURCES))
    folder = cache / "frames" / f"{stroke.name}-{key}"
    if (folder / "truth.json").exists():
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    cell = SimulatedCell(cfg)
    segmenter = ClassicalSegmenter()
    contacts: list[list[float] | None] = []
    times = []
    t0 = time.perf_counter()
    while (frame := cell.read()) is not None:
        truth = cell.truth()
        cloud = fuse_frame(frame, cell.rig)
        for seg in SEGMENTATIONS:
            labels = segment(cloud, seg, truth_pixel_labels=truth.labels, segmenter=segmenter)
            obj, temp, hand, pix = split_cloud(cloud, labels)
            np.savez(
                folder / f"{seg}_{frame.index:04d}.npz",
                index=frame.index,
                time_s=frame.time_s,
                obj=obj.astype(np.float32),
                temp=temp.astype(np.float32),
                hand=hand.astype(np.float32),
                pix=pix.astype(np.int32),
            )
        c = truth.contact_point_sensor
        contacts.append(None if c is None else [float(v) for v in c])
        times.append(float(frame.time_s))
    st = cell.stroke_truth()
    extra = {k: v for k, v in st.extra.items() if k != "normals_sensor" and k != "pressure"}
    doc = {
        "config": _config_key_dict(stroke, cfg),
        "rig": cell.rig.to_dict(),
        "polyline_sensor": st.polyline_sensor.tolist(),
        "stroke_times_s": st.times_s.tolist(),
        "normals_sensor": np.asarray(st.extra["normals_sensor"]).tolist(),
        "extra": json.loads(json.dumps(extra, default=lambda o: np.asarray(o).tolist())),
        "frame_times_s": times,
        "frame_contacts_sensor": contacts,
        "render_s": time.perf_counter() - t0,
    }
    tmp = folder / "truth.tmp"
    tmp.write_text(json.dumps(doc))
    tmp.replace(folder / "truth.json")
    return folder


def estimate(folder: Path, cache: Path, segmentation: str, overrides: dict[str, Any]) -> tuple[Any, float]:
    """The contact path of a rendered stroke (cached by estimator config and source), and its seconds."""
    from thermoteach_app.core.contact_path import load_contact_path, save_contact_path
    from thermoteach_app.core.estimator.config import EstimatorConfig
    from thermoteach_app.core.estimator.pipeline import ContactEstimator
    from thermoteach_app.core.estimator.source import contact_path_from_points
    from thermoteach_app.core.frames import Rig

    est_cfg = EstimatorConfig(**overrides)
    key = _key(folder.name, segmentation, est_cfg.to_dict(), _source_hash(ESTIMATOR_SOURCES))
    out = cache / "contact" / f"{folder.name}-{segmentation}-{key}.json"
    if out.exists():
        return load_contact_path(out), float(json.loads(out.read_text())["parameters"].get("estimator_s", 0))
    truth = json.loads((folder / "truth.json").read_text())
    rig = Rig.from_dict(truth["rig"])
    est = ContactEstimator(est_cfg)
    pts, processed = [], []
    t0 = time.perf_counter()
    for f in sorted(folder.glob(f"{segmentation}_*.npz")):
        z = np.load(f)
        i = int(z["index"])
        pts += est.step(
            i,
            float(z["time_s"]),
            z["obj"].astype(np.float64),
            z["temp"].astype(np.float64),
            z["hand"].astype(np.float64),
            z["pix"].astype(np.int64),
        )
        processed.append(i)
    pts += est.finish()
    dt = time.perf_counter() - t0
    path = contact_path_from_points(
        pts, processed, rig, est_cfg, extra_parameters={"segmentation": segmentation, "estimator_s": dt}
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    save_contact_path(out, path)  # atomic
    return path, dt


# --------------------------------------------------------------------------------------------
# planning and figures


def plan_setup(speed_m_s: float) -> tuple[Any, Any]:
    """(RobotLimits, PlanConfig) as ``check``/``export`` build them for ``--speed`` and ``--tcp TCP``.

    Mirrors ``cli.robot._limits`` and ``cli.robot.plan_config`` with the other flags left out
    (``tests/core/robot/test_corpus_strokes.py`` checks that the two agree).
    """
    from thermoteach_app.core.robot.planner import DEFAULT_PLAN
    from thermoteach_app.core.robot.timing import RobotLimits

    limits = RobotLimits(tcp_speed_m_s=speed_m_s, contact_speed_m_s=speed_m_s)
    rate = min(0.7 * limits.joint_speed_rad_s / limits.contact_speed_m_s, math.radians(5.0) / 1e-3)
    plan = replace(DEFAULT_PLAN, tcp=TCP, max_roll_rate_rad_m=min(rate, DEFAULT_PLAN.max_roll_rate_rad_m * 5))
    return limits, plan


def _roll_steps(rot: np.ndarray) -> np.ndarray:
    """(N-1,) roll about the tool axis between consecutive rotations, radians (as ``check``)."""
    rel = np.einsum("nji,njk->nik", rot[:-1], rot[1:])
    return np.abs(np.arctan2(rel[:, 1, 0] - rel[:, 0, 1], rel[:, 0, 0] + rel[:, 1, 1]))


def _contact_runs(kinds: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the runs of consecutive contact waypoints."""
    from thermoteach_app.core.robot.path import CONTACT

    idx = np.flatnonzero(kinds == CONTACT)
    if idx.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) > 1) + 1
    return np.split(idx, cuts)


def _dense(points: np.ndarray, step_m: float = 2e-4) -> np.ndarray:
    """A polyline sampled every ``step_m`` or finer (vertices kept)."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        out.append(a + np.linspace(0, 1, k + 1)[1:, None] * (b - a))
    return np.concatenate(out)


def _stats_mm(d: np.ndarray) -> dict[str, float | None]:
    if d.size == 0:
        return {"mean": None, "p95": None, "max": None}
    d = d * 1e3
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max())}


def _rest_points(truth: dict[str, Any], poly_sensor: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Where the finger rested (sensor frame): each pause's spot and the end with a rest."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly_sensor, axis=0), axis=1))])
    out = []
    for pause in truth["extra"].get("pauses") or []:
        at = float(pause[0])
        out.append((f"pause at {at * 1e3:.0f} mm", poly_sensor[int(np.argmin(np.abs(s - at)))]))
    if float(truth["extra"].get("rest_end_s") or 0) > 0:
        out.append(("rest at the end", poly_sensor[-1]))
    return out


def evaluate_robot(
    path: Any, limits: Any, poly_base: np.ndarray, contact_base: np.ndarray, rests_base: list
) -> dict[str, Any]:
    """Check, export and the robot-side figures of one planned path (base frame)."""
    from thermoteach_app.core.evaluation import point_polyline_distances
    from thermoteach_app.core.robot.checks import DEFAULT_CHECKS
    from thermoteach_app.core.robot.interpolate import tcp_matrix
    from thermoteach_app.core.robot.kinematics import forward_kinematics
    from thermoteach_app.core.robot.urscript import move_speeds, urscript_programs

    report = path.check(DEFAULT_CHECKS)
    out: dict[str, Any] = {
        "waypoints": len(path),
        "check_ok": bool(report.ok),
        "check_failures": sorted({f.check for f in report.failures}),
        "check_summary": None if report.ok else report.summary(),
    }
    try:
        programs = urscript_programs(path, "corpus", limits)
        out["export_ok"], out["export_moves"] = True, sum(p.count("\n  move") for p in programs)
    except Exception as exc:  # noqa: BLE001 - a bench reports any refusal
        out["export_ok"], out["export_error"] = False, str(exc).splitlines()[0]
    runs = _contact_runs(path.kinds)
    # the movel program: straight lines between the contact waypoints
    lin = [_dense(path.positions_m[r]) for r in runs]
    d_lin = point_polyline_distances(np.concatenate(lin), poly_base) if lin else np.zeros(0)
    # the joint-space playback: FK of linearly interpolated joints
    q, T_tcp = path.joints, tcp_matrix(path.tcp)  # noqa: N806
    jp = []
    for r in runs:
        for a, b in zip(r[:-1], r[1:], strict=True):
            k = max(2, int(np.ceil(np.linalg.norm(path.positions_m[b] - path.positions_m[a]) / 2e-4)))
            u = np.linspace(0, 1, k + 1)[:, None]
            jp.append((forward_kinematics(path.model, q[a] + u * (q[b] - q[a])) @ T_tcp)[:, :3, 3])
    d_joint = point_polyline_distances(np.concatenate(jp), poly_base) if jp else np.zeros(0)
    out["robot_dev_mm"] = _stats_mm(d_lin)
    out["playback_dev_mm"] = _stats_mm(d_joint)
    # the planner's input: the kept contact points against the true stroke (the estimator's
    # share of the robot path's deviation; the rest is the planner's)
    out["kept_contact_dev_mm"] = _stats_mm(
        point_polyline_distances(contact_base, poly_base) if len(contact_base) else np.zeros(0)
    )
    if d_lin.size:
        worst = np.concatenate(lin)[int(np.argmax(d_lin))]
        near = np.linalg.norm(contact_base - worst, axis=1) < 0.005
        cp = point_polyline_distances(contact_base[near], poly_base) if near.any() else np.zeros(1)
        out["worst_robot_point_base_m"] = worst.tolist()
        out["contact_dev_near_worst_mm"] = float(cp.max() * 1e3)
        out["contact_gap_at_worst_mm"] = float(np.min(np.linalg.norm(contact_base - worst, axis=1)) * 1e3)
    # roll between consecutive contact waypoints
    roll = np.concatenate([_roll_steps(path.rotations[r]) for r in runs if r.size > 1] or [np.zeros(0)])
    out["roll_step_deg"] = {
        "max": float(np.degrees(roll.max())) if roll.size else 0.0,
        "p95": float(np.degrees(np.percentile(roll, 95))) if roll.size else 0.0,
    }
    turns = []
    for label, p in rests_base:
        turn = 0.0
        for r in runs:
            inside = np.linalg.norm(path.positions_m[r] - p, axis=1) < 0.002
            both = inside[1:] & inside[:-1]
            if r.size > 1 and both.any():
                turn += float(np.degrees(_roll_steps(path.rotations[r])[both].sum()))
        turns.append({"where": label, "roll_turn_deg": turn})
    out["rest_turns"] = turns
    # the commanded speed of every contact move
    v = move_speeds(path, limits)[1:]
    from thermoteach_app.core.robot.path import CONTACT

    cmove = (path.kinds[1:] == CONTACT) & (path.kinds[:-1] == CONTACT)
    vc = v[cmove] / limits.contact_speed_m_s
    out["contact_speed_ratio"] = {
        "min": float(vc.min()) if vc.size else None,
        "max": float(vc.max()) if vc.size else None,
    }
    return out


def measure(stroke: Stroke, folder: Path, contact: Any, speed_m_s: float) -> dict[str, Any]:
    """All figures of one stroke from its truth and contact path."""
    from thermoteach_app.core.evaluation import point_polyline_distances
    from thermoteach_app.core.geometry import Transform
    from thermoteach_app.core.robot.planner import plan_from_contact_path

    truth = json.loads((folder / "truth.json").read_text())
    poly = np.asarray(truth["polyline_sensor"])
    T = Transform.from_dict(truth["rig"]["T_base_sensor"])  # noqa: N806 - the rig's placement
    poly_base = T.apply(poly)
    n_true = sum(c is not None for c in truth["frame_contacts_sensor"])
    r: dict[str, Any] = {
        "name": stroke.name,
        "seed": stroke.seed,
        "scale": stroke.scale,
        "tilt_deg": stroke.tilt_deg,
        "sim": {k: v for k, v in stroke.sim.items()},
        "frames": len(truth["frame_times_s"]),
        "contact_frames_true": n_true,
        "contact_points": len(contact),
        "render_s": truth["render_s"],
    }
    d_est = point_polyline_distances(contact.positions_sensor_m, poly) if len(contact) else np.zeros(0)
    r["contact_dev_mm"] = _stats_mm(d_est)
    if len(d_est):
        w = int(np.argmax(d_est))
        r["worst_contact"] = {"frame": int(contact.frame_indices[w]), "dev_mm": float(d_est[w] * 1e3)}
    limits, plan = plan_setup(speed_m_s)
    rests = [(label, T.apply(p[None])[0]) for label, p in _rest_points(truth, poly)]
    r["robots"] = {}
    for robot in ROBOTS:
        try:
            path = plan_from_contact_path(contact, robot, plan)
        except ValueError as exc:
            r["robots"][robot] = {"planned": False, "error": str(exc), "check_ok": False, "export_ok": False}
            continue
        kept = np.asarray(path.source["contact_points_base_m"])
        rr = {"planned": True, **evaluate_robot(path, limits, poly_base, kept, rests)}
        rr["outliers"] = [(o["frame_index"], o["reason"]) for o in path.source["outliers"]]
        rr["strokes"] = path.source["strokes"]
        if robot == ROBOTS[0]:
            from thermoteach_app.core.robot.path import CONTACT

            cpos = path.positions_m[path.kinds == CONTACT]
            dense = _dense(cpos) if len(cpos) > 1 else cpos
            near = (
                point_polyline_distances(poly_base, dense) <= COVERAGE_RADIUS_M
                if len(dense)
                else poly_base[:, 0] < -1e9
            )
            seg = np.linalg.norm(np.diff(poly_base, axis=0), axis=1)
            r["coverage"] = float(np.sum(seg * (near[1:] & near[:-1])) / max(seg.sum(), 1e-12))
            r["contact_gaps_mm"] = contact_gaps_mm(poly_base, kept)
            r["_plot"] = {
                "truth": poly_base,
                "contact": kept,
                "robot": cpos,
                "outliers": T.apply(
                    np.asarray([o["position_sensor_m"] for o in path.source["outliers"]]).reshape(-1, 3)
                ),
            }
        r["robots"][robot] = rr
    r["targets"] = targets(r)
    r["dev_causes"] = dev_causes(r)
    return r


def contact_gaps_mm(
    polyline_m: np.ndarray, points_m: np.ndarray, radius_m: float = COVERAGE_RADIUS_M, min_len_mm: float = 3.0
) -> list[list[float]]:
    """Stretches of the true stroke with no contact point within ``radius_m``: [start, end] in mm along it.

    The polyline is sampled every 0.5 mm; stretches shorter than ``min_len_mm`` are left out
    (the half-spacing between samples of a fast finger).
    """
    from scipy.spatial import cKDTree

    poly = np.asarray(polyline_m, dtype=np.float64)
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    ss = np.arange(0.0, s[-1], 0.0005)
    dense = np.column_stack([np.interp(ss, s, poly[:, k]) for k in range(3)])
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return [[0.0, round(1000 * float(s[-1]), 1)]]
    far = cKDTree(pts).query(dense)[0] > radius_m
    out, i = [], 0
    while i < len(far):
        if far[i]:
            j = i
            while j < len(far) and far[j]:
                j += 1
            a, b = 1000 * ss[i], 1000 * ss[j - 1]
            if b - a >= min_len_mm:
                out.append([round(float(a), 1), round(float(b), 1)])
            i = j
        else:
            i += 1
    return out


def dev_causes(r: dict[str, Any]) -> dict[str, str]:
    """Who misses each deviation target on the UR5e's path: ``"estimator"`` or ``"planner"``.

    The maximum: the estimator where the kept contact points within 5 mm of the worst robot
    point are themselves more than 2 mm off the true stroke (the planner was given a stroke
    outside the target there), or where no kept contact point lies within 4 mm of it (the
    estimator found none there: the path crosses a gap, a corner the contact points skip),
    else the planner. The p95: the estimator where the kept contact
    points' own p95 is above 1 mm, else the planner. Only for missed targets.
    """
    a = r["robots"][ROBOTS[0]]
    out: dict[str, str] = {}
    if not a.get("planned"):
        return out
    if not r["targets"]["dev_max"]:
        near = a.get("contact_dev_near_worst_mm")
        gap = a.get("contact_gap_at_worst_mm")
        off = near is not None and near > MAX_DEV_MM
        out["dev_max"] = "estimator" if off or (gap is not None and gap > 4.0) else "planner"
    if not r["targets"]["dev_p95"]:
        kept = a["kept_contact_dev_mm"]["p95"]
        out["dev_p95"] = "estimator" if kept is not None and kept > P95_DEV_MM else "planner"
    return out


def targets(r: dict[str, Any]) -> dict[str, bool]:
    """Which of issue 9's targets the stroke meets (each over both arms)."""
    robots = list(r["robots"].values())
    planned = all(x["planned"] for x in robots)

    def each(f: Any) -> bool:
        return planned and all(f(x) for x in robots)

    return {
        "check": each(lambda x: x["check_ok"]),
        "export": each(lambda x: x["export_ok"]),
        "dev_max": each(
            lambda x: x["robot_dev_mm"]["max"] is not None and x["robot_dev_mm"]["max"] <= MAX_DEV_MM
        ),
        "dev_p95": each(
            lambda x: x["robot_dev_mm"]["p95"] is not None and x["robot_dev_mm"]["p95"] <= P95_DEV_MM
        ),
        "roll_step": each(lambda x: x["roll_step_deg"]["max"] <= MAX_ROLL_STEP_DEG),
        "rest_turn": each(lambda x: all(t["roll_turn_deg"] <= MAX_STALL_TURN_DEG for t in x["rest_turns"])),
        "speed": each(
            lambda x: (
                x["contact_speed_ratio"]["min"] is not None
                and abs(x["contact_speed_ratio"]["min"] - 1) <= SPEED_TOLERANCE
                and abs(x["contact_speed_ratio"]["max"] - 1) <= SPEED_TOLERANCE
            )
        ),
    }


# --------------------------------------------------------------------------------------------
# output

TARGET_NAMES = ("check", "export", "dev_max", "dev_p95", "roll_step", "rest_turn", "speed")


def _f(v: float | None, fmt: str = ".2f") -> str:
    return "-" if v is None else format(v, fmt)


def table(results: list[dict[str, Any]], markdown: bool = False) -> str:
    """One row per stroke (the UR5e's path; check/export for both arms) and a count per target."""
    head = (
        "stroke",
        "seed",
        "scale",
        "contact mean/p95/max mm",
        "cover",
        "outl",
        "robot max/p95 mm",
        "playback max mm",
        "roll max/p95 deg",
        "rest turn deg",
        "speed min/max",
        "check 5e/10e",
        "missed",
        "dev cause max/p95",
    )
    rows = []
    for r in results:
        a = r["robots"][ROBOTS[0]]
        c = r["contact_dev_mm"]
        if not a["planned"]:
            rows.append(
                (
                    r["name"],
                    str(r["seed"]),
                    f"{r['scale']:g}",
                    f"{_f(c['mean'])}/{_f(c['p95'])}/{_f(c['max'])}",
                    "-",
                    "-",
                    "no path",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-/-",
                    a["error"][:40],
                    "-",
                )
            )
            continue
        rd, pd, rl, sp = a["robot_dev_mm"], a["playback_dev_mm"], a["roll_step_deg"], a["contact_speed_ratio"]
        turns = ",".join(f"{t['roll_turn_deg']:.1f}" for t in a["rest_turns"]) or "-"
        checks = "/".join("ok" if r["robots"][m]["check_ok"] else "FAIL" for m in ROBOTS)
        missed = ",".join(k for k in TARGET_NAMES if not r["targets"][k]) or "-"
        rows.append(
            (
                r["name"],
                str(r["seed"]),
                f"{r['scale']:g}",
                f"{_f(c['mean'])}/{_f(c['p95'])}/{_f(c['max'])}",
                f"{100 * r['coverage']:.0f}%",
                str(len(a["outliers"])),
                f"{_f(rd['max'])}/{_f(rd['p95'])}",
                _f(pd["max"]),
                f"{rl['max']:.1f}/{rl['p95']:.1f}",
                turns,
                f"{_f(sp['min'], '.2f')}/{_f(sp['max'], '.2f')}",
                checks,
                missed,
                "/".join(
                    {"estimator": "est", "planner": "plan"}.get(r["dev_causes"].get(k, ""), "-")
                    for k in ("dev_max", "dev_p95")
                ),
            )
        )
    n = len(results)
    causes = {
        f"{k} {c}": sum(r.get("dev_causes", {}).get(k) == c for r in results)
        for k in ("dev_max", "dev_p95")
        for c in ("estimator", "planner")
    }
    cause_line = ", ".join(f"{k} {v}" for k, v in causes.items())
    counts = "  ".join(f"{k} {sum(r['targets'][k] for r in results)}/{n}" for k in TARGET_NAMES)
    covered = sum(r.get("coverage", 0.0) >= 0.95 for r in results)
    gapped = sum(sum(b - a for a, b in r.get("contact_gaps_mm") or []) >= 10.0 for r in results)
    coverage_line = (
        f"coverage >= 95 % {covered}/{n}; contact points missing over 10 mm of stroke or more "
        f"(contact_gaps_mm) {gapped}/{n} (not issue 9 targets: the deviation is the robot path's "
        "distance to the stroke, which a chord across a gap can meet)"
    )
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return (
            "\n".join(lines)
            + f"\n\nStrokes meeting each target: {counts}\n\nDeviation misses by cause: {cause_line}\n"
            + f"\nCoverage: {coverage_line}\n"
        )
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:{w}s}}" for w in widths)
    return "\n".join(
        [
            fmt.format(*head),
            *(fmt.format(*row) for row in rows),
            "",
            f"meeting each target: {counts}",
            f"deviation misses by cause: {cause_line}",
            f"coverage: {coverage_line}",
        ]
    )


def plot(results: list[dict[str, Any]], plot_dir: Path, prefix: str = "stroke_corpus") -> list[Path]:
    """Every stroke (true, contact points, robot path, outliers; base frame, top view) and the figures."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    shown = [r for r in results if "_plot" in r]
    cols = 7
    rows = max(1, math.ceil(len(shown) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.5 * rows), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, r in zip(axes.flat, shown, strict=False):
        p = r["_plot"]
        o = p["truth"][0]
        ax.plot(*(1e3 * (p["truth"] - o)[:, :2].T), "c-", lw=2.5, alpha=0.6)
        ax.plot(*(1e3 * (p["contact"] - o)[:, :2].T), ".", color="0.3", ms=2)
        if len(p["outliers"]):
            ax.plot(*(1e3 * (p["outliers"] - o)[:, :2].T), "rx", ms=4)
        ax.plot(*(1e3 * (p["robot"] - o)[:, :2].T), "-", color="m", lw=0.8)
        a = r["robots"][ROBOTS[0]]
        ok = all(r["targets"].values())
        ax.set_title(
            f"{r['name']}\n{_f(a['robot_dev_mm']['max'])} mm max", fontsize=7, color="k" if ok else "r"
        )
        ax.set_aspect("equal")
        ax.set_axis_on()
        ax.tick_params(labelsize=5)
    fig.suptitle(
        "true stroke (cyan), contact points (grey), outliers (red x), UR5e contact path (magenta); "
        "base frame x/y, mm; red title: a target missed",
        fontsize=9,
    )
    fig.tight_layout()
    files = [plot_dir / f"{prefix}_paths.png"]
    fig.savefig(files[0], dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(12, 8), sharex=True)
    x = np.arange(len(results))
    names = [r["name"] for r in results]

    def series(key: str, sub: str) -> np.ndarray:
        return np.array(
            [
                np.nan
                if not r["robots"][ROBOTS[0]]["planned"] or r["robots"][ROBOTS[0]][key][sub] is None
                else r["robots"][ROBOTS[0]][key][sub]
                for r in results
            ],
            dtype=float,
        )

    cmax = np.array(
        [np.nan if r["contact_dev_mm"]["max"] is None else r["contact_dev_mm"]["max"] for r in results]
    )
    axes[0].bar(x - 0.2, series("robot_dev_mm", "max"), 0.4, label="robot path, max")
    axes[0].bar(x + 0.2, series("robot_dev_mm", "p95"), 0.4, label="robot path, p95")
    axes[0].plot(x, cmax, "k.", label="contact points, max")
    axes[0].axhline(MAX_DEV_MM, color="r", lw=0.8)
    axes[0].axhline(P95_DEV_MM, color="r", lw=0.8, ls="--")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("deviation from the true stroke (mm)")
    axes[0].legend(fontsize=7)
    axes[1].bar(x, series("roll_step_deg", "max"), 0.6, label="max")
    axes[1].plot(x, series("roll_step_deg", "p95"), "k.", label="p95")
    axes[1].axhline(MAX_ROLL_STEP_DEG, color="r", lw=0.8)
    axes[1].set_ylabel("roll per waypoint (deg)")
    axes[1].legend(fontsize=7)
    axes[2].plot(x, series("contact_speed_ratio", "min"), "v", label="min")
    axes[2].plot(x, series("contact_speed_ratio", "max"), "^", label="max")
    axes[2].axhspan(1 - SPEED_TOLERANCE, 1 + SPEED_TOLERANCE, color="g", alpha=0.15)
    axes[2].set_ylabel("contact speed / --speed")
    axes[2].legend(fontsize=7)
    axes[2].set_xticks(x, names, rotation=90, fontsize=6)
    fig.tight_layout()
    files.append(plot_dir / f"{prefix}_figures.png")
    fig.savefig(files[1], dpi=100)
    plt.close(fig)
    return files


def run_corpus(
    strokes: list[Stroke],
    cache: Path,
    speed_m_s: float = 0.05,
    segmentation: str = "classical",
    overrides: dict[str, Any] | None = None,
    log: Any = None,
) -> list[dict[str, Any]]:
    """Render (cached), estimate (cached) and plan each stroke in turn; the per-stroke figures."""
    results = []
    for k, stroke in enumerate(strokes):
        t0 = time.perf_counter()
        folder = render(stroke, cache)
        t1 = time.perf_counter()
        contact, est_s = estimate(folder, cache, segmentation, overrides or {})
        t2 = time.perf_counter()
        r = measure(stroke, folder, contact, speed_m_s)
        r["estimator_s"] = est_s
        results.append(r)
        if log is not None:
            a = r["robots"][ROBOTS[0]]
            missed = ",".join(t for t in TARGET_NAMES if not r["targets"][t]) or "none"
            dev = _f(a.get("robot_dev_mm", {}).get("max"))
            print(
                f"[{k + 1}/{len(strokes)}] {stroke.name} seed {stroke.seed}: render {t1 - t0:.0f} s, "
                f"estimate {t2 - t1:.0f} s; robot dev max {dev} mm; missed {missed}",
                file=log,
                flush=True,
            )
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=Path("/tmp/thermoteach_corpus"))
    ap.add_argument(
        "--only", action="append", default=[], metavar="NAME", help="strokes whose name starts so"
    )
    ap.add_argument("--speed", type=float, default=0.05, help="--speed of check/export, m/s (default 0.05)")
    ap.add_argument("--segmentation", choices=("classical", "truth"), default="classical")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override an EstimatorConfig default (repeatable)",
    )
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--plots", type=Path, default=None)
    ap.add_argument("--plot-prefix", default="stroke_corpus", help="file name prefix of the plots")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    args = ap.parse_args(argv)
    overrides = {n: json.loads(v) for n, _, v in (s.partition("=") for s in args.set)}
    strokes = [s for s in CORPUS if not args.only or any(s.name.startswith(o) for o in args.only)]
    t0 = time.perf_counter()
    results = run_corpus(strokes, args.cache, args.speed, args.segmentation, overrides, log=sys.stderr)
    print(table(results, args.markdown))
    print(
        f"{len(results)} strokes, --speed {args.speed:g} m/s, TCP {list(TCP)}, "
        f"segmentation {args.segmentation}; {time.perf_counter() - t0:.0f} s"
    )
    if args.plots is not None:
        for f in plot(results, args.plots, args.plot_prefix):
            print("wrote", f)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        clean = [{k: v for k, v in r.items() if k != "_plot"} for r in results]
        summary = {k: sum(r["targets"][k] for r in results) for k in TARGET_NAMES}
        summary["dev_miss_causes"] = {
            k: {c: sum(r["dev_causes"].get(k) == c for r in results) for c in ("estimator", "planner")}
            for k in ("dev_max", "dev_p95")
        }
        settings = {
            "speed_m_s": args.speed,
            "tcp": list(TCP),
            "segmentation": args.segmentation,
            "estimator_overrides": overrides,
            "robots": list(ROBOTS),
        }
        args.json.write_text(
            json.dumps({"settings": settings, "targets_met": summary, "strokes": clean}, indent=1)
        )
        print("wrote", args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
