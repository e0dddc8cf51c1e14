"""Benchmark: check and time-parameterize a 10,000-waypoint UR5e path.

Target (issue 4): checks + time parameterization within 200 ms on 2 cores. Also timed: the
same with the path's construction (analytic IK of every waypoint, branch choice and
unwrapping), i.e. from TCP poses to a checked, timed path. The same-process baseline is one
vectorized forward kinematics of the same 10,000 joint vectors, so the printed ratio (our time
/ FK time) stays comparable across machines and loads. Best of 7 runs each.

Run: .venv/bin/python bench/bench_robot_path.py
"""

from __future__ import annotations

import time

import numpy as np

from thermoteach_app.core.robot.kinematics import forward_kinematics
from thermoteach_app.core.robot.path import RobotPath

N = 10_000
REPEATS = 7


def make_path(n: int = N) -> RobotPath:
    """A 3-turn spiral on a table, tool pointing down, about 0.1 mm between waypoints."""
    t = np.linspace(0.0, 1.0, n)
    ang = 6 * np.pi * t
    radius = 0.05 + 0.05 * t
    pos = np.column_stack([0.1 + radius * np.cos(ang), 0.45 + radius * np.sin(ang), np.full(n, 0.08)])
    rot = np.repeat(np.diag([1.0, -1.0, -1.0])[None], n, axis=0)
    return RobotPath("ur5e", pos, rot, np.ones(n, dtype=np.int8))


def best_of(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    t0 = time.perf_counter()
    path = make_path()
    t_build = time.perf_counter() - t0
    report = path.check()
    assert report.ok, report.summary()
    t_check = best_of(path.check)
    t_time = best_of(path.trajectory)
    t_both = best_of(lambda: (path.check(), path.trajectory()))
    t_ik = best_of(lambda: RobotPath("ur5e", path.positions_m, path.rotations, path.kinds))
    t_all = best_of(
        lambda: (lambda p: (p.check(), p.trajectory()))(
            RobotPath("ur5e", path.positions_m, path.rotations, path.kinds)
        )
    )
    t_base = best_of(lambda: forward_kinematics(path.model, path.joints))
    traj = path.trajectory()
    print(
        f"waypoints: {len(path)}, path length {np.sum(np.linalg.norm(np.diff(path.positions_m, axis=0), axis=1)):.3f} m"
    )
    print(f"build (IK of all waypoints, first call, imports included): {t_build * 1e3:.1f} ms")
    print(f"build (IK of all waypoints, branch, unwrap): {t_ik * 1e3:.1f} ms")
    print(
        f"checks: {t_check * 1e3:.1f} ms; time parameterization: {t_time * 1e3:.1f} ms "
        f"(trajectory {traj.duration_s:.2f} s)"
    )
    print(f"checks + timing: {t_both * 1e3:.1f} ms (target 200 ms) -> {'PASS' if t_both < 0.2 else 'FAIL'}")
    print(
        f"IK + checks + timing: {t_all * 1e3:.1f} ms (target 200 ms) -> {'PASS' if t_all < 0.2 else 'FAIL'}"
    )
    print(f"baseline (vectorized FK of the same joints): {t_base * 1e3:.2f} ms; ratio {t_both / t_base:.1f}x")


if __name__ == "__main__":
    main()
