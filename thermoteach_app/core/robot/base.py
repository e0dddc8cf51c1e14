"""The ``Robot`` protocol: what the app needs from an arm, simulated or real.

Execution is synchronous (``execute`` returns when the path is done or raises); a UI runs it in
its worker thread and calls ``stop`` from the GUI thread. Backends never connect at import time
and never retry on their own: a protective stop or a lost connection ends the run with a clear
error, and the user decides what happens next.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.robot.checks import CheckConfig
from thermoteach_app.core.robot.errors import PathCheckError
from thermoteach_app.core.robot.path import RobotPath

#: The first run of a path is capped at this speed scale: a quarter of the planned speed gives
#: the operator time to reach the stop button if the path is not what they taught.
FIRST_RUN_SPEED_SCALE = 0.25


@dataclass(frozen=True)
class RobotState:
    """A snapshot of the arm for a 3D view.

    Attributes
    ----------
    time_s:
        Time since the start of the current motion (s).
    joints_rad:
        (6,) joint angles.
    tcp_pose:
        (6,) TCP pose [x, y, z, rx, ry, rz] in the base frame (m, axis-angle rad).
    status:
        ``"idle"``, ``"moving"``, ``"stopped"`` (by the user), ``"protective_stop"``,
        ``"disconnected"`` or ``"done"``.
    waypoint:
        Index of the last waypoint passed, or -1.
    """

    time_s: float
    joints_rad: NDArray[np.float64]
    tcp_pose: NDArray[np.float64]
    status: str
    waypoint: int = -1


StateCallback = Callable[[RobotState], None]


@runtime_checkable
class Robot(Protocol):
    """An arm that runs checked robot paths."""

    @property
    def is_connected(self) -> bool: ...

    def connect(self) -> None:
        """Open the connection (a simulated arm is always ready)."""

    def disconnect(self) -> None:
        """Close the connection; safe to call twice."""

    def execute(self, path: RobotPath, speed_scale: float = FIRST_RUN_SPEED_SCALE) -> None:
        """Run a path that passes its checks, at ``speed_scale`` (0, 1] of its planned speed."""

    def stop(self) -> None:
        """Stop at once (decelerate to rest); may be called from another thread."""

    def state(self) -> RobotState:
        """The current state."""


@dataclass
class RunGuard:
    """Shared bookkeeping of the backends: the checks gate and the first-run speed cap.

    A path that fails its checks is refused before anything moves; the first run of a path
    (identified by its waypoints) is capped at :data:`FIRST_RUN_SPEED_SCALE`.
    """

    check_config: CheckConfig = field(default_factory=CheckConfig)
    first_run_speed_scale: float = FIRST_RUN_SPEED_SCALE
    _done: set[bytes] = field(default_factory=set)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.first_run_speed_scale) and 0 < self.first_run_speed_scale <= 1):
            raise ValueError(f"first-run speed scale must lie in (0, 1], got {self.first_run_speed_scale}")

    @staticmethod
    def fingerprint(path: RobotPath) -> bytes:
        return np.round(path.pose_vectors, 6).tobytes() + np.round(path.tcp, 6).tobytes()

    def admit(self, path: RobotPath, speed_scale: float) -> float:
        """Check the path and return the speed scale to run it at (raises PathCheckError)."""
        if not (np.isfinite(speed_scale) and 0 < speed_scale <= 1):
            raise ValueError(f"speed scale must lie in (0, 1], got {speed_scale}")
        report = path.check(self.check_config)
        if not report.ok:
            raise PathCheckError(report)
        if self.fingerprint(path) not in self._done:
            return min(speed_scale, self.first_run_speed_scale)
        return speed_scale

    def completed(self, path: RobotPath) -> None:
        self._done.add(self.fingerprint(path))
