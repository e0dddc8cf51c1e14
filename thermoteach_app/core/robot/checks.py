"""Checks a robot path must pass before it is exported for execution or sent to a robot.

Every waypoint: reachable on the path's IK branch, inside the joint limits, away from the
three UR singularities by a margin, with its elbow above the base's mounting plane and its
TCP inside a workspace box; between consecutive
waypoints: no joint moves more than a bound (a larger step means a branch flip or a jump the
controller would take at full speed). All checks are vectorized over the waypoints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.robot.kinematics import URModel, forward_kinematics_frames

F64 = NDArray[np.float64]

#: Check names, in the order they are reported for one waypoint.
CHECKS = (
    "non_finite",
    "unreachable",
    "joint_limit",
    "shoulder_singularity",
    "elbow_singularity",
    "wrist_singularity",
    "elbow_below_base",
    "workspace",
    "joint_jump",
)


@dataclass(frozen=True)
class CheckConfig:
    """Thresholds of the path checks.

    Attributes
    ----------
    workspace_min_m, workspace_max_m:
        Corners of the allowed TCP box in the base frame; None: a box of +-reach in x and y and
        from -0.02 m (a workpiece on the robot's own table; lower hits the table) to reach in z.
    wrist_margin_rad:
        Least ``|sin q5|`` as an angle: 0.1 rad (5.7 degrees). Near q5 = 0 wrists 1 and 3 align
        and small TCP moves need fast wrist turns.
    elbow_margin_rad:
        Least ``|sin q3|`` as an angle: 0.1 rad; near q3 = 0 the arm is stretched out (edge of
        the workspace).
    shoulder_margin_m:
        Least distance of the wrist centre from the cylinder of radius d4 around the base axis
        where the two shoulder solutions meet: 30 mm.
    joint_limit_margin_rad:
        Keep this far inside the joint limits: 0.01 rad, so that rounding in the exported
        pose never tips the controller over its limit.
    max_joint_step_rad:
        Largest joint change between consecutive waypoints: 0.3 rad (17 degrees). Dense
        resampled paths step far less; more means a jump between IK branches.
    min_elbow_height_m:
        Lowest height of the elbow above the base's mounting plane: 0 m. An elbow below it
        would go through the table the arm stands on; None turns the check off (an arm on a
        narrow pedestal may reach below its base).
    """

    workspace_min_m: tuple[float, float, float] | None = None
    workspace_max_m: tuple[float, float, float] | None = None
    wrist_margin_rad: float = 0.1
    elbow_margin_rad: float = 0.1
    shoulder_margin_m: float = 0.03
    joint_limit_margin_rad: float = 0.01
    max_joint_step_rad: float = 0.3
    min_elbow_height_m: float | None = 0.0

    def box(self, model: URModel) -> tuple[F64, F64]:
        """The workspace box (min, max) in metres for ``model``."""
        r = model.reach_m
        lo = np.array(self.workspace_min_m if self.workspace_min_m is not None else (-r, -r, -0.02))
        hi = np.array(self.workspace_max_m if self.workspace_max_m is not None else (r, r, r))
        return lo, hi


#: The default thresholds (a module-level instance, shared as a default argument).
DEFAULT_CHECKS = CheckConfig()


@dataclass(frozen=True)
class Failure:
    """One failing waypoint: its index, the check's name and a sentence with the values."""

    index: int
    check: str
    detail: str

    def __str__(self) -> str:
        return f"waypoint {self.index}: {self.check}: {self.detail}"


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check_path`; ``ok`` is True when nothing failed."""

    n_waypoints: int
    failures: tuple[Failure, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def failing_indices(self) -> NDArray[np.int64]:
        return np.unique(np.array([f.index for f in self.failures], dtype=np.int64))

    def runs(self) -> list[tuple[int, int, str, str]]:
        """Failures grouped into runs (first, last, check, first detail) of consecutive waypoints."""
        out: list[tuple[int, int, str, str]] = []
        by_check: dict[str, list[Failure]] = {}
        for f in self.failures:
            by_check.setdefault(f.check, []).append(f)
        for check, fs in by_check.items():
            start = prev = fs[0]
            for f in fs[1:] + [None]:  # type: ignore[list-item]
                if f is not None and f.index == prev.index + 1:
                    prev = f
                    continue
                out.append((start.index, prev.index, check, start.detail))
                if f is not None:
                    start = prev = f
        return sorted(out)

    def summary(self, max_items: int = 3) -> str:
        """One line naming the first failing waypoints and why."""
        if self.ok:
            return f"all {self.n_waypoints} waypoints pass"
        parts = []
        for a, b, check, detail in self.runs()[:max_items]:
            where = f"waypoint {a}" if a == b else f"waypoints {a}-{b}"
            parts.append(f"{where}: {check} ({detail})")
        more = len(self.runs()) - max_items
        tail = f"; and {more} more" if more > 0 else ""
        return "; ".join(parts) + tail


def check_path(
    model: URModel,
    T_base_tcp: ArrayLike,  # noqa: N803
    joints_rad: ArrayLike,
    reachable: ArrayLike | None = None,
    config: CheckConfig = DEFAULT_CHECKS,
) -> CheckReport:
    """Check every waypoint of a path.

    Parameters
    ----------
    model:
        The arm.
    T_base_tcp:
        (N, 4, 4) TCP poses in the base frame (metres).
    joints_rad:
        (N, 6) the chosen joint solution of each waypoint (NaN where there is none).
    reachable:
        (N,) False where IK found no solution on the path's branch; default: finite joints.
    config:
        Thresholds.
    """
    T = np.asarray(T_base_tcp, dtype=np.float64).reshape(-1, 4, 4)  # noqa: N806
    q = np.asarray(joints_rad, dtype=np.float64).reshape(-1, 6)
    n = T.shape[0]
    if q.shape[0] != n:
        raise ValueError(f"{n} poses but {q.shape[0]} joint vectors")
    finite_pose = np.all(np.isfinite(T.reshape(n, 16)), axis=1)
    reach = np.all(np.isfinite(q), axis=1)
    if reachable is not None:
        reach &= np.asarray(reachable, dtype=bool).reshape(n)
    reach &= finite_pose
    qs = np.where(reach[:, None], q, 0.0)
    lo = np.asarray(model.joint_min_rad) + config.joint_limit_margin_rad
    hi = np.asarray(model.joint_max_rad) - config.joint_limit_margin_rad
    frames = forward_kinematics_frames(model, qs)
    wrist_centre = frames[:, 5, :3, 3]
    elbow_z = frames[:, 2, 2, 3]
    min_elbow = -np.inf if config.min_elbow_height_m is None else config.min_elbow_height_m
    shoulder = np.hypot(wrist_centre[:, 0], wrist_centre[:, 1]) - model.d[3]
    box_lo, box_hi = config.box(model)
    pos = np.where(finite_pose[:, None], T[:, :3, 3], 0.0)

    bad: dict[str, NDArray[np.bool_]] = {
        "non_finite": ~finite_pose,
        "unreachable": finite_pose & ~reach,
        "joint_limit": reach & np.any((qs < lo) | (qs > hi), axis=1),
        "shoulder_singularity": reach & (np.abs(shoulder) < config.shoulder_margin_m),
        "elbow_singularity": reach & (np.abs(np.sin(qs[:, 2])) < np.sin(config.elbow_margin_rad)),
        "wrist_singularity": reach & (np.abs(np.sin(qs[:, 4])) < np.sin(config.wrist_margin_rad)),
        "elbow_below_base": reach & (elbow_z < min_elbow),
        "workspace": finite_pose & np.any((pos < box_lo) | (pos > box_hi), axis=1),
    }
    jump = np.zeros(n, dtype=bool)
    step = np.zeros(n)
    if n > 1:
        both = reach[1:] & reach[:-1]
        step[1:] = np.where(both, np.max(np.abs(np.diff(qs, axis=0)), axis=1), 0.0)
        jump[1:] = step[1:] > config.max_joint_step_rad
    bad["joint_jump"] = jump

    def detail(check: str, i: int) -> str:
        if check == "non_finite":
            return "pose has NaN or infinite values"
        if check == "unreachable":
            return f"no IK solution on the path's branch for TCP at {np.round(pos[i], 4).tolist()} m"
        if check == "joint_limit":
            j = int(np.argmax((qs[i] < lo) | (qs[i] > hi)))
            return f"joint {j + 1} at {qs[i, j]:.3f} rad outside [{lo[j]:.3f}, {hi[j]:.3f}]"
        if check == "shoulder_singularity":
            return f"wrist centre {abs(shoulder[i]) * 1e3:.1f} mm from the shoulder singularity"
        if check == "elbow_singularity":
            return f"elbow q3 = {qs[i, 2]:.3f} rad (arm nearly stretched)"
        if check == "wrist_singularity":
            return f"wrist 2 q5 = {qs[i, 4]:.3f} rad (wrists 1 and 3 nearly aligned)"
        if check == "elbow_below_base":
            return f"elbow {elbow_z[i] * 1e3:.0f} mm above the base plane (least {min_elbow * 1e3:.0f} mm)"
        if check == "workspace":
            return f"TCP at {np.round(pos[i], 4).tolist()} m outside box {box_lo.tolist()}..{box_hi.tolist()}"
        return f"a joint moves {step[i]:.3f} rad from waypoint {i - 1} (limit {config.max_joint_step_rad})"

    failures = []
    for check in CHECKS:
        for i in np.flatnonzero(bad[check]):
            failures.append(Failure(int(i), check, detail(check, int(i))))
    failures.sort(key=lambda f: (f.index, CHECKS.index(f.check)))
    return CheckReport(n, tuple(failures))
