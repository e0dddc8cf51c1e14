"""Where the robot's tool tip is: the touch-point registration's source of TCP positions.

The registration pairs board corners (3D sensor frame) with the TCP's position when the tool
tip rests on each of them (robot base frame). A :class:`TouchProbe` gives that position: the
simulated calibration cell's UR (jogged by buttons,
:class:`~thermoteach_app.core.calibration.simulated_cell.SimulatedCalibrationCell`) or a real
arm (:class:`RobotTouchProbe` over any :class:`~thermoteach_app.core.robot.base.Robot` that
reports its TCP pose; a UR over RTDE also switches freedrive and reports its active TCP).

The position is only as right as the TCP the controller uses: a TCP left at the flange (zero)
or set for another tool moves every touch point by the tool's length. :func:`tcp_problem`
compares the controller's active TCP with the tool the technician says is mounted.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.geometry import Transform

#: Active and stated TCP agree when their positions are within this (m) ...
TCP_POSITION_TOLERANCE_M = 0.0005
#: ... and their orientations within this (rad, 0.5 degrees).
TCP_ROTATION_TOLERANCE_RAD = np.deg2rad(0.5)


@runtime_checkable
class TouchProbe(Protocol):
    """A tool tip whose position in the robot base frame can be read.

    Attributes
    ----------
    description:
        What it is, for the wizard ("simulated UR5e", "UR at 192.168.1.10").
    can_jog, can_freedrive:
        Whether :meth:`jog` (buttons move the TCP) or :meth:`set_freedrive` (the technician
        guides the arm by hand) are available.
    """

    description: str
    can_jog: bool
    can_freedrive: bool

    @property
    def is_connected(self) -> bool: ...

    def connect(self) -> None:
        """Open the connection (blocking: a caller with a GUI runs it off its thread)."""

    def disconnect(self) -> None:
        """Close the connection (freedrive off first); safe to call twice."""

    def read_tcp(self) -> tuple[float, float, float]:
        """The TCP position the robot reports now (base frame, m); raises when it cannot."""

    def read_pose(self) -> Transform:
        """The TCP pose the robot reports now, ``T_base_tcp``; raises when it cannot.

        Named ``"flange"`` -> ``"base"``: for hand-eye, the board's mount is then found
        relative to the TCP.
        """

    def jog(self, axis: int, step_m: float) -> None:
        """Move the TCP along base axis ``axis`` (0 x, 1 y, 2 z) by ``step_m`` metres."""

    def set_freedrive(self, on: bool) -> None:
        """Freedrive on or off."""

    def active_tcp(self) -> NDArray[np.float64] | None:
        """(6,) the controller's active TCP [x, y, z, rx, ry, rz] (m, rad), or None when unknown."""


class TouchProbeError(RuntimeError):
    """The probe cannot give a position now (not connected, protective stop, no valid pose)."""


class RobotTouchProbe:
    """A real (or any) arm as a touch probe: its reported TCP pose, freedrive where it has one.

    Parameters
    ----------
    robot:
        A :class:`~thermoteach_app.core.robot.base.Robot`;
        :class:`~thermoteach_app.core.robot.ur_rtde_backend.URRtdeRobot` adds ``set_freedrive``
        and ``tcp_offset``.
    description:
        Shown by the wizard; default from the robot's ``host``.
    """

    can_jog = False

    def __init__(self, robot: Any, description: str | None = None) -> None:
        self.robot = robot
        host = getattr(robot, "host", None)
        self.description = description or (f"UR at {host}" if host else type(robot).__name__)
        self.can_freedrive = callable(getattr(robot, "set_freedrive", None))
        self.freedrive = False

    @property
    def is_connected(self) -> bool:
        return bool(self.robot.is_connected)

    def connect(self) -> None:
        self.robot.connect()

    def disconnect(self) -> None:
        if self.freedrive and self.is_connected:
            try:
                self.set_freedrive(False)
            except Exception:  # noqa: BLE001 - closing anyway; the controller ends freedrive on disconnect
                pass
        self.freedrive = False
        self.robot.disconnect()

    def read_tcp(self) -> tuple[float, float, float]:
        p = self._tcp_pose()[:3]
        return (float(p[0]), float(p[1]), float(p[2]))

    def read_pose(self) -> Transform:
        p = self._tcp_pose()
        return Transform.from_rotvec(p[3:], p[:3], "flange", "base")

    def _tcp_pose(self) -> NDArray[np.float64]:
        """(6,) [x, y, z, rx, ry, rz] (m, rad) the controller reports, checked."""
        if not self.is_connected:
            raise TouchProbeError(f"{self.description}: not connected")
        state = self.robot.state()
        if state.status == "protective_stop":
            raise TouchProbeError(f"{self.description}: protective stop; clear it on the teach pendant")
        p = np.asarray(state.tcp_pose, dtype=np.float64).ravel()
        if p.shape != (6,) or not np.all(np.isfinite(p)):
            raise TouchProbeError(f"{self.description}: the controller reports no valid TCP pose")
        return p

    def jog(self, axis: int, step_m: float) -> None:
        raise TouchProbeError(f"{self.description}: no jogging from here; use freedrive or the pendant")

    def set_freedrive(self, on: bool) -> None:
        if not self.can_freedrive:
            raise TouchProbeError(f"{self.description}: this robot has no freedrive from here")
        self.robot.set_freedrive(on)
        self.freedrive = bool(on)

    def active_tcp(self) -> NDArray[np.float64] | None:
        offset = getattr(self.robot, "tcp_offset", None)
        if not callable(offset) or not self.is_connected:
            return None
        tcp = np.asarray(offset(), dtype=np.float64)
        return tcp if tcp.shape == (6,) and np.all(np.isfinite(tcp)) else None


def tcp_problem(active: NDArray[np.float64] | None, stated: tuple[float, ...] | None) -> str:
    """Why touch points taken with the ``active`` TCP would be wrong ("" when they would not).

    Parameters
    ----------
    active:
        (6,) the controller's active TCP [x, y, z, rx, ry, rz] (m, axis-angle rad), or None
        when the controller cannot tell (a simulated arm, an older controller): no problem
        can be seen then.
    stated:
        (6,) the TCP of the tool the technician says is mounted, or None when none was set.
    """
    if active is None:
        return ""
    a = np.asarray(active, dtype=np.float64)
    if np.linalg.norm(a[:3]) < 1e-6:
        return (
            "the robot's active TCP is the flange (zero offset): set the probe tip's TCP on the "
            "teach pendant, or every touch point is off by the tool's length"
        )
    if stated is None:
        return ""
    s = np.asarray(stated, dtype=np.float64)
    from scipy.spatial.transform import Rotation

    dp = float(np.linalg.norm(a[:3] - s[:3]))
    dr = float((Rotation.from_rotvec(a[3:]).inv() * Rotation.from_rotvec(s[3:])).magnitude())
    if dp > TCP_POSITION_TOLERANCE_M or dr > TCP_ROTATION_TOLERANCE_RAD:
        return (
            f"the robot's active TCP ({_mm(a)}) is not the tool's ({_mm(s)}): "
            f"{1000 * dp:.1f} mm, {np.degrees(dr):.1f} deg apart; set the tool's TCP on the pendant "
            "or correct the tool in Settings > Robot"
        )
    return ""


def _mm(tcp: NDArray[np.float64]) -> str:
    return ", ".join(f"{1000 * v:.1f}" for v in tcp[:3]) + " mm"
