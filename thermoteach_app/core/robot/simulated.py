"""A simulated UR: plays a path's timed joint trajectory, for the 3D view and dry runs."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from thermoteach_app.core.robot.base import FIRST_RUN_SPEED_SCALE, RobotState, RunGuard, StateCallback
from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig
from thermoteach_app.core.robot.interpolate import pose_vectors, tcp_matrix
from thermoteach_app.core.robot.kinematics import forward_kinematics, get_model
from thermoteach_app.core.robot.path import DEFAULT_SEED, RobotPath
from thermoteach_app.core.robot.timing import DEFAULT_LIMITS, JointTrajectory, RobotLimits


class SimulatedUR:
    """Plays joint trajectories in real time (or ``time_scale`` times faster).

    Parameters
    ----------
    model:
        Arm model name.
    limits:
        Motion limits the trajectory is timed with (scaled by the run's speed scale).
    time_scale:
        Wall-clock speed-up of playback: 1 is real time; tests use a large value.
    rate_hz:
        State updates per simulated second: 50 Hz is smooth in a 3D view.
    on_state:
        Called with each :class:`RobotState` (from the thread that runs ``execute``).
    check_config:
        Thresholds of the checks every path must pass before it plays.
    first_run_speed_scale:
        Cap of the speed scale on the first run of each path (0.25, see
        :data:`~thermoteach_app.core.robot.base.FIRST_RUN_SPEED_SCALE`); 1 lifts the cap for a
        caller that already chose a reduced speed itself (the CLI's ``--speed-scale``).
    clock, sleep:
        Injected time functions (for tests).
    """

    def __init__(
        self,
        model: str = "ur5e",
        limits: RobotLimits = DEFAULT_LIMITS,
        time_scale: float = 1.0,
        rate_hz: float = 50.0,
        on_state: StateCallback | None = None,
        check_config: CheckConfig = DEFAULT_CHECKS,
        first_run_speed_scale: float = FIRST_RUN_SPEED_SCALE,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if time_scale <= 0 or rate_hz <= 0:
            raise ValueError("time_scale and rate_hz must be positive")
        self.model = get_model(model)
        self.limits = limits
        self.time_scale = time_scale
        self.rate_hz = rate_hz
        self.on_state = on_state
        self._guard = RunGuard(check_config, first_run_speed_scale)
        self._clock, self._sleep = clock, sleep
        self._stop = threading.Event()
        q0 = np.array(DEFAULT_SEED)
        self._state = RobotState(0.0, q0, self._tcp_pose(q0, np.zeros(6)), "idle")
        self.last_trajectory: JointTrajectory | None = None
        self.last_speed_scale: float | None = None

    @property
    def is_connected(self) -> bool:
        return True

    def connect(self) -> None:
        """Nothing to open: the simulated arm is always there."""

    def disconnect(self) -> None:
        """Nothing to close."""

    def _tcp_pose(self, q: np.ndarray, tcp: np.ndarray) -> np.ndarray:
        return pose_vectors(forward_kinematics(self.model, q) @ tcp_matrix(tcp))[0]

    def state(self) -> RobotState:
        return self._state

    def stop(self) -> None:
        self._stop.set()

    def execute(self, path: RobotPath, speed_scale: float = FIRST_RUN_SPEED_SCALE) -> None:
        """Play the path; returns when done or stopped (state ``"done"`` or ``"stopped"``)."""
        if path.model.name != self.model.name:
            raise ValueError(f"path is for a {path.model.name}, this robot is a {self.model.name}")
        scale = self._guard.admit(path, speed_scale)
        traj = path.trajectory(self.limits.scaled(scale))
        self.last_trajectory, self.last_speed_scale = traj, scale
        self._stop.clear()
        start = self._clock()
        dt = 1.0 / self.rate_hz
        t_sim = 0.0
        while True:
            done = t_sim >= traj.duration_s
            t = min(t_sim, traj.duration_s)
            q = traj.sample([t])[0]
            wp = int(np.searchsorted(traj.times_s, t, side="right") - 1)
            status = "done" if done else "moving"
            if self._stop.is_set():
                status = "stopped"
            self._state = RobotState(t, q, self._tcp_pose(q, path.tcp), status, wp)
            if self.on_state is not None:
                self.on_state(self._state)
            if done or status == "stopped":
                break
            t_sim += dt
            wait = start + t_sim / self.time_scale - self._clock()
            if wait > 0:
                self._sleep(wait)
        if self._state.status == "done":
            self._guard.completed(path)
