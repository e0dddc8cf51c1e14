"""The robot path model: TCP waypoints in the base frame with their joint solution.

:class:`RobotPath` is immutable: an edit builds a new path. The joint solution is solved once
at construction along one continuous IK branch (seeded by ``q_seed``), so every path knows
whether it is reachable; :meth:`RobotPath.check` runs the full checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig, CheckReport, check_path
from thermoteach_app.core.robot.interpolate import (
    continuous_rotvecs,
    flange_poses,
    pose_matrices,
    pose_vectors,
)
from thermoteach_app.core.robot.kinematics import URModel, get_model, solve_path_ik
from thermoteach_app.core.robot.timing import DEFAULT_LIMITS, JointTrajectory, RobotLimits, time_parameterize

F64 = NDArray[np.float64]

APPROACH, CONTACT, RETREAT = 0, 1, 2
KIND_NAMES = ("approach", "contact", "retreat")
#: A typical UR working pose (rad): elbow up, tool pointing down, clear of all singularities.
DEFAULT_SEED = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)


def _frozen(a: ArrayLike, dtype: Any = np.float64) -> NDArray[Any]:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class RobotPath:
    """A TCP path in the robot base frame.

    Attributes
    ----------
    model:
        The arm (a :class:`URModel` or its name).
    positions_m:
        (N, 3) TCP positions, metres, base frame.
    rotations:
        (N, 3, 3) TCP orientations ``R_base_tcp``; column 2 is the tool axis (into the surface).
    kinds:
        (N,) int8: 0 approach, 1 contact, 2 retreat.
    tcp:
        (6,) ``set_tcp`` vector [x, y, z, rx, ry, rz] of the tool on the flange (m, rad).
    q_seed:
        (6,) joints (rad) the IK branch is chosen near.
    source:
        Provenance: ``recording``, ``contact_path``, ``calibration`` (strings or None) and
        ``T_base_sensor`` (a Transform dict or None); from the planner also ``outliers``,
        ``strokes``, ``contact_points_base_m`` and ``contact_strokes``
        (see :func:`~thermoteach_app.core.robot.planner.plan_robot_path`).
    branch:
        IK branch to follow (None: chosen at the first reachable waypoint).
    dwell_s:
        (N,) seconds to wait at each waypoint after reaching it (0: none); the tool stops there.
    """

    model: URModel
    positions_m: F64
    rotations: F64
    kinds: NDArray[np.int8]
    tcp: F64 = field(default_factory=lambda: np.zeros(6))
    q_seed: F64 = field(default_factory=lambda: np.array(DEFAULT_SEED))
    source: dict[str, Any] = field(default_factory=dict)
    branch: int | None = None
    dwell_s: F64 | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", get_model(self.model))
        p = _frozen(self.positions_m)
        n = p.shape[0] if p.ndim == 2 else -1
        if p.ndim != 2 or p.shape[1] != 3 or n < 1:
            raise ValueError(f"positions_m must have shape (N, 3) with N >= 1, got {p.shape}")
        r = _frozen(self.rotations)
        if r.shape != (n, 3, 3):
            raise ValueError(f"rotations must have shape ({n}, 3, 3), got {r.shape}")
        k = _frozen(self.kinds, np.int8)
        if k.shape != (n,) or np.any((k < 0) | (k > 2)):
            raise ValueError(f"kinds must be ({n},) values in 0..2")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise ValueError("positions and rotations must be finite")
        ortho = np.abs(np.einsum("nji,njk->nik", r, r) - np.eye(3)).max(axis=(1, 2))
        if np.any(ortho > 1e-6) or np.any(np.linalg.det(r) < 0):
            raise ValueError(f"rotation of waypoint {int(np.argmax(ortho))} is not a rotation matrix")
        tcp = _frozen(np.asarray(self.tcp, dtype=np.float64).reshape(6))
        seed = _frozen(np.asarray(self.q_seed, dtype=np.float64).reshape(6))
        dwell = _frozen(np.zeros(n) if self.dwell_s is None else np.asarray(self.dwell_s, dtype=np.float64))
        if dwell.shape != (n,) or not np.all(np.isfinite(dwell)) or np.any(dwell < 0):
            raise ValueError(f"dwell_s must be ({n},) finite non-negative seconds")
        if not np.all(np.isfinite(tcp)):
            raise ValueError("tcp must be finite")
        for name, v in (
            ("positions_m", p),
            ("rotations", r),
            ("kinds", k),
            ("tcp", tcp),
            ("q_seed", seed),
            ("dwell_s", dwell),
        ):
            object.__setattr__(self, name, v)
        q, ok, b = solve_path_ik(self.model, flange_poses(self.poses, tcp), seed, self.branch)
        object.__setattr__(self, "_joints", _frozen(q))
        object.__setattr__(self, "_reachable", _frozen(ok, bool))
        object.__setattr__(self, "branch", b)

    def __len__(self) -> int:
        return int(self.positions_m.shape[0])

    @property
    def poses(self) -> F64:
        """(N, 4, 4) TCP poses ``T_base_tcp``."""
        return pose_matrices(self.positions_m, self.rotations)

    @property
    def pose_vectors(self) -> F64:
        """(N, 6) TCP poses as URScript vectors [x, y, z, rx, ry, rz] (m, axis-angle rad).

        Consecutive rotation vectors are continuous (:func:`continuous_rotvecs`): near a half
        turn each takes the equivalent form nearest the one before, as an integrator reading
        the script expects of a tool that does not spin.
        """
        v = pose_vectors(self.poses)
        v[:, 3:] = continuous_rotvecs(v[:, 3:])
        return v

    @property
    def joints(self) -> F64:
        """(N, 6) joint solution on the path's branch, radians (NaN where unreachable)."""
        return self._joints  # type: ignore[attr-defined,no-any-return]

    @property
    def reachable(self) -> NDArray[np.bool_]:
        return self._reachable  # type: ignore[attr-defined,no-any-return]

    @property
    def tool_axes(self) -> F64:
        """(N, 3) tool z axes (into the surface); the surface normal is their negative."""
        return self.rotations[:, :, 2]

    @property
    def rest_indices(self) -> NDArray[np.int64]:
        """Waypoints where the tool comes to rest: the ends, touch-down, lift-off and dwells.

        These are the first and last contact waypoints of each stroke (next to an approach or
        retreat), the waypoints with a dwell, and the path's ends; the exported moves have
        blend radius 0 there, so the controller stops on them, and the timing stops there too.
        """
        k, idx = self.kinds, np.arange(len(self))
        change = np.zeros(len(self), dtype=bool)
        change[:-1] |= k[:-1] != k[1:]
        change[1:] |= k[1:] != k[:-1]
        ends = (idx == 0) | (idx == len(self) - 1)
        return np.flatnonzero((change & (k == CONTACT)) | ends | (self.dwell_s > 0))

    def check(self, config: CheckConfig = DEFAULT_CHECKS) -> CheckReport:
        """Run :func:`~thermoteach_app.core.robot.checks.check_path` on this path."""
        src = self.source or {}
        surface = src.get("contact_points_base_m")
        return check_path(
            self.model,
            self.poses,
            self.joints,
            self.reachable,
            config,
            kinds=self.kinds,
            tcp=self.tcp,
            surface_points_m=None if not surface else np.asarray(surface, dtype=np.float64),
            surface_strokes=src.get("contact_strokes"),
        )

    def trajectory(self, limits: RobotLimits = DEFAULT_LIMITS) -> JointTrajectory:
        """The time-parameterized joint trajectory (the path must be reachable everywhere)."""
        if not self.reachable.all():
            i = int(np.argmin(self.reachable))
            raise ValueError(f"waypoint {i} is unreachable; cannot time the path")
        return time_parameterize(
            self.joints,
            self.positions_m,
            limits,
            self.model.max_joint_speed_rad_s,
            self.rest_indices,
            segment_speed_m_s=self.segment_speeds(limits),
        )

    def segment_speeds(self, limits: RobotLimits = DEFAULT_LIMITS) -> F64:
        """(N-1,) TCP speed (m/s) each move is planned at.

        The contact speed between two contact waypoints, the free-move speed elsewhere
        (approach, retreat, transfer).
        """
        k = self.kinds
        contact = (k[:-1] == CONTACT) & (k[1:] == CONTACT)
        return np.where(contact, limits.contact_speed_m_s, limits.tcp_speed_m_s)

    def with_waypoints(
        self,
        positions_m: ArrayLike,
        rotations: ArrayLike,
        kinds: ArrayLike,
        keep_branch: bool = True,
        dwell_s: ArrayLike | None = None,
    ) -> RobotPath:
        """A copy with other waypoints (same model, TCP, seed, source and IK branch).

        The dwell times are none unless given.
        """
        return replace(
            self,
            positions_m=positions_m,
            rotations=rotations,
            kinds=kinds,
            dwell_s=None if dwell_s is None else np.asarray(dwell_s, dtype=np.float64),
            branch=self.branch if keep_branch and self.branch is not None and self.branch >= 0 else None,
        )
