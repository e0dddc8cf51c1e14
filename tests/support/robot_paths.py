"""Robot paths and takes for the editor's UI tests (planned by the core planner, no recording)."""

from __future__ import annotations

import numpy as np

from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
from thermoteach_app.core.teach_processing import EditScene, TakeResult

#: The sensor 0.95 m above the table looking down, 0.45 m in front of the robot base.
T_BASE_SENSOR = Transform.from_rt(
    np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]), [0.0, 0.45, 0.95], "sensor", "base"
)


def s_stroke_path(n: int = 15, length: float = 0.15, model: str = "ur5e", **plan):
    """A UR path over a gentle S stroke on a flat part (z = 0.05 m in the base frame); passes its checks."""
    t = np.linspace(0.0, 1.0, n)
    base = np.stack([-0.08 + length * t, 0.45 + 0.02 * np.sin(2 * np.pi * t), np.full(n, 0.05)], axis=1)
    inv = T_BASE_SENSOR.inverse()
    normals = inv.apply_vectors(np.tile([0.0, 0.0, 1.0], (n, 1)))
    return plan_robot_path(inv.apply(base), normals, T_BASE_SENSOR, model, PlanConfig(**plan))


def take_of(path, n_cloud: int = 3000, seed: int = 0) -> TakeResult:
    """A take showing ``path``: a flat cloud under it and the contact points it was planned from."""
    rng = np.random.default_rng(seed)
    p = np.asarray(path.positions_m)
    lo, hi = p.min(axis=0) - 0.03, p.max(axis=0) + 0.03
    cloud = np.c_[rng.uniform(lo[0], hi[0], n_cloud), rng.uniform(lo[1], hi[1], n_cloud), np.full(n_cloud, 0.05)]
    contacts = np.asarray(path.source.get("contact_points_base_m") or p, dtype=np.float64)
    report = path.check()
    ok = np.ones(len(path), dtype=bool)
    failures: dict[int, list[str]] = {}
    for f in report.failures:
        ok[f.index] = False
        failures.setdefault(f.index, []).append(f"{f.check}: {f.detail}")
    scene = EditScene(
        object_points_m=cloud,
        object_temperature_c=22.0 + 6.0 * rng.random(n_cloud),
        frame_index=3,
        contact_points_m=contacts,
        contact_confidence=np.linspace(0.3, 0.95, len(contacts)),
        waypoints_m=p.copy(),
        waypoint_ok=ok,
        failures=failures,
    )
    return TakeResult(None, path, report, scene)
