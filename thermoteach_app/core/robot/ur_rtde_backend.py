"""A real UR through ur_rtde (``RTDEControlInterface`` / ``RTDEReceiveInterface``).

ur_rtde is imported only inside :meth:`URRtdeRobot.connect`. Moves are started asynchronously
and polled, so that :meth:`URRtdeRobot.stop` (from another thread) takes effect at once and a
protective stop or a lost connection is noticed while the arm moves. Nothing is retried: any
such event ends the run with an error that says what happened.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.robot.base import FIRST_RUN_SPEED_SCALE, RobotState, RunGuard
from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig
from thermoteach_app.core.robot.errors import ProtectiveStopError, RobotConnectionError, RobotError
from thermoteach_app.core.robot.path import RobotPath
from thermoteach_app.core.robot.timing import DEFAULT_LIMITS, RobotLimits
from thermoteach_app.core.robot.urscript import MAX_MOVES_PER_PROGRAM, blend_radii, move_speeds

Factory = Callable[[str], Any]


class URRtdeRobot:
    """A UR arm over RTDE.

    Parameters
    ----------
    host:
        Controller IP address or host name.
    limits:
        Planned motion limits; a run scales speeds by its speed scale, accelerations by its square.
    check_config:
        Thresholds of the checks every path must pass before anything moves.
    first_run_speed_scale:
        Cap of the speed scale on the first run of each path (0.25); 1 lifts the cap for a
        caller that already chose a reduced speed itself (the CLI's ``--speed-scale``).
    blend_max_m:
        Largest blend radius of the moveL path (see :func:`~thermoteach_app.core.robot.urscript.blend_radii`).
    stop_decel_m_s2, stop_decel_rad_s2:
        Deceleration of :meth:`stop`: 2 m/s^2 and 3 rad/s^2 stop a teaching-speed move within a
        few centimetres, without the jerk of the controller's 10 m/s^2 default.
    control_factory, receive_factory:
        Build the two interfaces from the host; default: ur_rtde's classes (imported on connect).
    poll_s, sleep:
        Status polling period while a move runs (10 ms) and the sleep function (for tests).
    start_grace_s:
        A move counts as finished when the controller reports no running asynchronous
        operation after having reported one; if it never does within 1 s (a move shorter than
        the first poll), it counts as finished then.
    max_moves:
        Waypoints per ``moveL`` call (1000, as a URScript program part: ur_rtde sends each path
        to the controller as a script); the arm comes to rest between parts.
    """

    def __init__(
        self,
        host: str,
        limits: RobotLimits = DEFAULT_LIMITS,
        check_config: CheckConfig = DEFAULT_CHECKS,
        first_run_speed_scale: float = FIRST_RUN_SPEED_SCALE,
        blend_max_m: float = 0.002,
        stop_decel_m_s2: float = 2.0,
        stop_decel_rad_s2: float = 3.0,
        control_factory: Factory | None = None,
        receive_factory: Factory | None = None,
        poll_s: float = 0.01,
        sleep: Callable[[float], None] = time.sleep,
        start_grace_s: float = 1.0,
        max_moves: int = MAX_MOVES_PER_PROGRAM,
    ) -> None:
        self.host = host
        self.limits = limits
        self.blend_max_m = blend_max_m
        self.stop_decel_m_s2 = stop_decel_m_s2
        self.stop_decel_rad_s2 = stop_decel_rad_s2
        self._factories = (control_factory, receive_factory)
        self._guard = RunGuard(check_config, first_run_speed_scale)
        self._poll_s, self._sleep = poll_s, sleep
        self.start_grace_s = start_grace_s
        self.max_moves = max_moves
        self._ctl: Any = None
        self._rx: Any = None
        self._stop = threading.Event()
        self._status = "idle"

    @property
    def is_connected(self) -> bool:
        return self._ctl is not None and bool(self._ctl.isConnected()) and bool(self._rx.isConnected())

    def connect(self) -> None:
        control_factory, receive_factory = self._factories
        if control_factory is None or receive_factory is None:
            try:
                import rtde_control
                import rtde_receive
            except ImportError as exc:
                raise RobotConnectionError(f"ur_rtde is not installed ({exc}); pip install ur-rtde") from None
            control_factory = control_factory or rtde_control.RTDEControlInterface
            receive_factory = receive_factory or rtde_receive.RTDEReceiveInterface
        try:
            self._rx = receive_factory(self.host)
            self._ctl = control_factory(self.host)
        except Exception as exc:  # ur_rtde raises RuntimeError, the OS raises OSError
            self._ctl = self._rx = None
            raise RobotConnectionError(f"cannot connect to the UR controller at {self.host}: {exc}") from None
        self._status = "idle"

    def disconnect(self) -> None:
        for iface in (self._ctl, self._rx):
            if iface is not None:
                try:
                    iface.disconnect()
                except Exception:  # noqa: BLE001 - closing a dead connection may fail; nothing to do
                    pass
        self._ctl = self._rx = None
        self._status = "disconnected"

    def stop(self) -> None:
        """Decelerate to rest now (stopL and stopJ; whichever move runs)."""
        self._stop.set()
        if self._ctl is not None:
            self._ctl.stopL(self.stop_decel_m_s2)
            self._ctl.stopJ(self.stop_decel_rad_s2)

    def state(self) -> RobotState:
        if self._rx is None:
            return RobotState(0.0, np.full(6, np.nan), np.full(6, np.nan), "disconnected")
        q = np.asarray(self._rx.getActualQ(), dtype=np.float64)
        pose = np.asarray(self._rx.getActualTCPPose(), dtype=np.float64)
        status = "protective_stop" if self._rx.isProtectiveStopped() else self._status
        return RobotState(0.0, q, pose, status)

    def set_freedrive(self, on: bool) -> None:
        """Freedrive on or off: the technician guides the arm by hand (touch-point registration).

        Refused while a path runs and when not connected; the controller's refusal is an error.
        """
        if self._ctl is None:
            raise RobotConnectionError(f"not connected to {self.host}; connect first")
        if self._status == "moving":
            raise RobotError(f"the robot at {self.host} is running a path: no freedrive now")
        self._health("when switching freedrive " + ("on" if on else "off"))
        ok = self._ctl.freedriveMode() if on else self._ctl.endFreedriveMode()
        if not ok:
            raise RobotError(f"the controller at {self.host} refused freedrive {'on' if on else 'off'}")
        self._status = "freedrive" if on else "idle"

    def tcp_offset(self) -> NDArray[np.float64]:
        """(6,) the controller's active TCP offset from the flange [x, y, z, rx, ry, rz] (m, rad)."""
        if self._ctl is None:
            raise RobotConnectionError(f"not connected to {self.host}; connect first")
        return np.asarray(self._ctl.getTCPOffset(), dtype=np.float64)

    def _health(self, during: str) -> None:
        if not self.is_connected:
            self._status = "disconnected"
            raise RobotConnectionError(
                f"connection to the UR controller at {self.host} was lost {during}; the run is aborted "
                "and not retried: check the robot, then start the run again"
            )
        if self._rx.isEmergencyStopped():
            self._status = "protective_stop"
            raise ProtectiveStopError(f"emergency stop on the robot at {self.host} {during}")
        if self._rx.isProtectiveStopped():
            self._status = "protective_stop"
            raise ProtectiveStopError(
                f"protective stop on the robot at {self.host} {during}: clear it on the teach pendant, "
                "check the path, then run it again (nothing is retried automatically)"
            )

    def _wait(self, started: bool, what: str) -> bool:
        """Poll an asynchronous move until done; False if stopped by :meth:`stop`."""
        if not started:
            self._health(f"when starting the {what}")
            raise RobotError(f"the controller at {self.host} refused the {what}")
        seen_running, waited = False, 0
        grace_polls = int(np.ceil(self.start_grace_s / self._poll_s - 1e-9))
        while True:
            self._health(f"during the {what}")
            if self._stop.is_set():
                self._status = "stopped"
                return False
            if self._ctl.getAsyncOperationProgress() >= 0:
                seen_running = True
            elif seen_running or waited >= grace_polls:
                # finished (or never reported progress within the grace time: a very short move)
                return True
            self._sleep(self._poll_s)
            waited += 1

    def plan_calls(self, path: RobotPath, limits: RobotLimits) -> list[tuple[str, tuple[Any, ...]]]:
        """The ur_rtde calls that run ``path`` at ``limits``: ``(method, args)`` in order.

        ``("setTcp", (tcp,))``, ``("moveJ", (q0, speed, accel, True))``, then one
        ``("moveL", (path, True))`` per part, each row ``[x, y, z, rx, ry, rz, v, a, blend]``
        (a part ends at blend 0, at most ``max_moves`` rows, and also where the path dwells),
        and ``("sleep", (seconds,))`` for a dwell (the backend waits, the arm rests).
        """
        calls: list[tuple[str, tuple[Any, ...]]] = [("setTcp", ([float(v) for v in path.tcp],))]
        q0 = [float(v) for v in path.joints[0]]
        calls.append(("moveJ", (q0, float(limits.joint_speed_rad_s), float(limits.joint_accel_rad_s2), True)))
        poses = path.pose_vectors
        radii = blend_radii(path.positions_m, self.blend_max_m, kinds=path.kinds)
        radii[path.dwell_s > 0] = 0.0
        speeds = move_speeds(path, limits)
        step = max(int(self.max_moves), 1)
        part: list[list[float]] = []
        for k in range(1, len(path)):
            part.append(
                [*(float(v) for v in poses[k]), float(speeds[k]), limits.tcp_accel_m_s2, float(radii[k])]
            )
            dwell = float(path.dwell_s[k]) if k < len(path) - 1 else 0.0
            if len(part) == step or dwell > 0 or k == len(path) - 1:
                # ur_rtde turns a moveL path into one script on the controller: long paths go in
                # parts, each ending at rest (blend 0) where the next one starts
                part[-1][8] = 0.0
                calls.append(("moveL", (part, True)))
                part = []
                if dwell > 0:
                    calls.append(("sleep", (dwell,)))
        return calls

    def execute(self, path: RobotPath, speed_scale: float = FIRST_RUN_SPEED_SCALE) -> None:
        """Move to the path start (moveJ) and along the path (moveL), at a reduced first-run speed.

        Raises :class:`PathCheckError` before anything moves if the path fails its checks.
        """
        if self._ctl is None:
            raise RobotConnectionError(f"not connected to {self.host}; call connect() first")
        if self._status == "freedrive":
            raise RobotError(f"the robot at {self.host} is in freedrive: end it before a run")
        scale = self._guard.admit(path, speed_scale)
        lim = self.limits.scaled(scale)
        calls = self.plan_calls(path, lim)
        self._health("before the run")
        self._stop.clear()
        self._status = "moving"
        moves = sum(1 for name, _ in calls if name == "moveL")
        done = 0
        for name, args in calls:
            if name == "setTcp":
                if not self._ctl.setTcp(*args):
                    raise RobotError(f"the controller at {self.host} refused set_tcp")
            elif name == "moveJ":
                if not self._wait(self._ctl.moveJ(*args), "moveJ to the start"):
                    return
            elif name == "moveL":
                done += 1
                what = "moveL along the path" if moves == 1 else f"moveL along part {done} of {moves}"
                if not self._wait(self._ctl.moveL(*args), what):
                    return
            else:  # a dwell: the arm rests at the waypoint
                self._sleep(float(args[0]))
        self._status = "done"
        self._guard.completed(path)
