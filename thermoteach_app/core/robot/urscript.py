"""URScript export: a ``def NAME(): ... end`` program with movel/movep, or servoj streaming.

Units at this edge are the controller's: metres, axis-angle radians, m/s, m/s^2. Poses are TCP
poses in the base frame after ``set_tcp``. The first move is a ``movej`` to the first
waypoint's checked joint solution (so the robot starts on the checked IK branch), with blend 0;
the last move has blend 0; each blend radius in between is at most ``blend_fraction`` (40 %)
of the shorter neighbouring segment, so two neighbouring blends never overlap (their sum is at
most 80 % of the segment between them), also on sharp corners.

Only a path that passed its checks is exported (:class:`PathCheckError` otherwise).
"""

from __future__ import annotations

import keyword
import re

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig
from thermoteach_app.core.robot.errors import PathCheckError
from thermoteach_app.core.robot.path import CONTACT, RobotPath
from thermoteach_app.core.robot.timing import DEFAULT_LIMITS, JointTrajectory, RobotLimits, time_parameterize

F64 = NDArray[np.float64]

DEFAULT_NAME = "thermoteach_path"
#: URScript words a program name must not be: keywords, and built-ins that the exported
#: programs call or that a program commonly uses (a ``def stopj():`` would shadow the
#: controller's own ``stopj`` that the servoj variant ends with).
_RESERVED = {
    "def", "end", "if", "elif", "else", "while", "for", "return", "thread", "run", "kill", "join",
    "global", "local", "sec", "halt", "break", "continue", "and", "or", "not", "xor", "True",
    "False", "textmsg", "popup", "movej", "movel", "movep", "movec", "servoj", "servoc", "speedj",
    "speedl", "stopj", "stopl", "sleep", "sync", "set_tcp", "set_payload", "get_actual_tcp_pose",
    "get_actual_joint_positions", "get_inverse_kin", "get_forward_kin", "pose_trans", "pose_inv",
    "pose_add", "pose_sub", "pose_dist", "force_mode", "end_force_mode", "socket_open",
    "socket_close", "socket_send_string", "set_digital_out", "set_standard_digital_out",
    "set_tool_digital_out", "powerdown", "protective_stop", "p", "pi",
}  # fmt: skip
#: A controller compiles a script before it runs it; programs much longer than a few thousand
#: lines take seconds to compile or are refused, so long paths are split at this many moves.
MAX_MOVES_PER_PROGRAM = 1000


def sanitize_program_name(name: str | None) -> str:
    r"""A safe URScript identifier from user text.

    Everything but ASCII letters, digits and ``_`` becomes ``_``; a leading digit or
    underscore gets a ``p_`` prefix; reserved words get a ``_prog`` suffix; at most 40
    characters. Nothing the user types can therefore close the ``def`` line or add a statement.

    >>> sanitize_program_name('x():\n  popup("hi")')
    'x______popup__hi__'
    """
    text = "" if name is None else str(name)
    ident = re.sub(r"[^A-Za-z0-9_]", "_", text)[:40]
    if not ident.strip("_"):
        return DEFAULT_NAME
    if not ident[0].isalpha():
        ident = "p_" + ident
    if ident in _RESERVED or keyword.iskeyword(ident):
        ident += "_prog"
    return ident[:44]


def _fmt(v: F64, digits: int) -> str:
    return ", ".join(f"{float(x):.{digits}f}" for x in v)


def blend_radii(
    positions_m: F64,
    blend_max_m: float = 0.002,
    blend_fraction: float = 0.4,
    kinds: NDArray[np.int8] | None = None,
    blend_tolerance_m: float = 0.25e-3,
) -> F64:
    """Blend radius (m) of each move: 0 at both ends, else min(max, fraction x shorter segment).

    With ``kinds`` (N,), the first and last contact waypoints get 0 too, so that the tool
    really touches down at the first contact point and lifts off at the last one.

    At a waypoint where the path turns by ``phi``, a blend from ``r`` before it to ``r`` after
    it (a quadratic curve with the waypoint as its middle control point) passes
    ``r sin(phi / 2) / 2`` inside the waypoint; the radius is bounded so that this stays within
    ``blend_tolerance_m`` (0.25 mm, half the resampling's chord tolerance): a 106 degree corner
    of a zigzag is blended over 0.63 mm instead of 2 mm (which cut it by 0.8 mm), a waypoint on a
    smooth curve keeps the full radius.
    """
    p = np.asarray(positions_m, dtype=np.float64)
    n = p.shape[0]
    r = np.zeros(n)
    if n > 2:
        d = np.diff(p, axis=0)
        seg = np.linalg.norm(d, axis=1)
        r[1:-1] = np.minimum(blend_max_m, blend_fraction * np.minimum(seg[:-1], seg[1:]))
        u = d / np.maximum(seg, 1e-12)[:, None]
        half = np.sin(0.5 * np.arccos(np.clip(np.sum(u[:-1] * u[1:], axis=1), -1.0, 1.0)))
        with np.errstate(divide="ignore"):
            r[1:-1] = np.minimum(r[1:-1], np.where(half > 1e-9, 2.0 * blend_tolerance_m / half, np.inf))
    if kinds is not None and n > 1:
        k = np.asarray(kinds).reshape(n)
        change = np.zeros(n, dtype=bool)
        change[:-1] |= k[:-1] != k[1:]
        change[1:] |= k[1:] != k[:-1]
        r[change & (k == CONTACT)] = 0.0
    return r


def move_speeds(path: RobotPath, limits: RobotLimits = DEFAULT_LIMITS) -> F64:
    """TCP speed ``v`` (m/s) of the move into each waypoint: the planned speed of its segment.

    Along the contact part that is the constant contact speed (``limits.contact_speed_m_s``),
    elsewhere the free-move speed (``limits.tcp_speed_m_s``); the controller accelerates and
    decelerates with the move's ``a`` where the path stops (blend 0: touch-down, lift-off, a
    dwell, the ends), as a trapezoid along the path. A Cartesian move only limits the TCP
    speed; where that speed would turn a joint faster than the joint speed limit (near a
    singularity, or a quick roll of the tool), the segment's speed is lowered until the
    fastest joint moves at its limit. A move that only turns the tool keeps the planned speed
    (the controller times its rotation). Entry 0 (the start) is 0.
    """
    caps = path.segment_speeds(limits)
    vj = np.minimum(limits.joint_speed_rad_s, np.asarray(path.model.max_joint_speed_rad_s, dtype=np.float64))
    dq = np.abs(np.diff(path.joints, axis=0))
    dp = np.linalg.norm(np.diff(path.positions_m, axis=0), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        joint_v = np.where(dp > 1e-6, dp * np.min(np.where(dq > 1e-12, vj / dq, np.inf), axis=1), np.inf)
    return np.concatenate([[0.0], np.minimum(caps, joint_v)])


#: How the written program is loaded on the robot (the header of every exported file).
LOAD_NOTE = (
    "  # Pendant: copy this file to the robot (USB stick or the programs folder), add a Script\n"
    "  # node (Program > Advanced > Script), set it to File and choose this file; the last line\n"
    "  # runs it. The script port (30002) takes the def ... end block alone, without that line\n"
    "  # (thermoteach run --via script sends it so)."
)


def _require_ok(path: RobotPath, check_config: CheckConfig) -> None:
    report = path.check(check_config)
    if not report.ok:
        raise PathCheckError(report)


def urscript_programs(
    path: RobotPath,
    name: str | None = DEFAULT_NAME,
    limits: RobotLimits = DEFAULT_LIMITS,
    move: str = "movel",
    blend_max_m: float = 0.002,
    max_moves: int = MAX_MOVES_PER_PROGRAM,
    check_config: CheckConfig = DEFAULT_CHECKS,
    call: bool = True,
) -> list[str]:
    """URScript programs for a checked path, split into parts of at most ``max_moves`` moves.

    Parameters
    ----------
    path:
        The path (checked here; a failing path raises :class:`PathCheckError`).
    name:
        Program name from the user (sanitized); parts after the first get ``_2``, ``_3``...
    limits:
        ``a`` of the moves and the limits of :func:`move_speeds` (their ``v``); joint limits
        for the first movej.
    move:
        ``"movel"`` (straight segments, constant-speed blends) or ``"movep"`` (process move:
        constant tool speed through blends, the usual choice for dispensing and gluing).
    blend_max_m:
        Largest blend radius: 2 mm, under the paper's 2 to 3 mm contact accuracy.
    max_moves:
        Moves per program; each part starts where the previous one ended (blend 0 there).
    check_config:
        Thresholds of the checks.
    call:
        End each program with a line that calls it (the file for the pendant's Script node);
        False: the ``def ... end`` block alone, ``end`` its last line, as the script port
        takes it.

    Each move's ``v`` is :func:`move_speeds`' (the constant contact speed along the contact
    part); a waypoint with a dwell is reached with blend 0 and followed by ``sleep``.
    """
    if move not in ("movel", "movep"):
        raise ValueError(f"move must be 'movel' or 'movep', got {move!r}")
    _require_ok(path, check_config)
    base = sanitize_program_name(name)
    poses = path.pose_vectors
    joints = path.joints
    speeds = move_speeds(path, limits)
    n = len(path)
    bounds = list(range(0, n - 1, max(int(max_moves), 1))) + [n - 1]
    programs = []
    for part, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        pname = base if part == 0 else f"{base}_{part + 1}"
        radii = blend_radii(path.positions_m[a : b + 1], blend_max_m, kinds=path.kinds[a : b + 1])
        radii[path.dwell_s[a : b + 1] > 0] = 0.0
        lines = [
            f"def {pname}():",
            f"  # thermoteach robot path, {path.model.name}, waypoints {a}..{b} of {n - 1}, "
            f"contact speed {limits.contact_speed_m_s:.4f} m/s",
            *(LOAD_NOTE.splitlines() if call else []),
            f"  set_tcp(p[{_fmt(path.tcp, 6)}])",
            f"  movej([{_fmt(joints[a], 6)}], a={limits.joint_accel_rad_s2:.4f}, "
            f"v={limits.joint_speed_rad_s:.4f}, r=0)",
        ]
        for k in range(a + 1, b + 1):
            lines.append(
                f"  {move}(p[{_fmt(poses[k], 6)}], a={limits.tcp_accel_m_s2:.4f}, "
                f"v={speeds[k]:.5f}, r={radii[k - a]:.5f})"
            )
            if path.dwell_s[k] > 0 and k < b:
                lines.append(f"  sleep({path.dwell_s[k]:.3f})")
        lines += ["end", f"{pname}()", ""] if call else ["end", ""]
        programs.append("\n".join(lines))
    return programs


def urscript_program(path: RobotPath, name: str | None = DEFAULT_NAME, **kwargs) -> str:
    """One URScript program for the whole path (see :func:`urscript_programs`)."""
    return urscript_programs(path, name, max_moves=max(len(path), 1), **kwargs)[0]


def _servoj_parts(
    path: RobotPath, trajectory: JointTrajectory, limits: RobotLimits, max_samples: int
) -> tuple[JointTrajectory, list[tuple[float, float]]]:
    """Split a trajectory into parts of at most ``max_samples`` servo periods, each ending at rest.

    A program that ends stops the arm, and a stop while the joints still move overshoots the
    path; so parts end only where the trajectory is at rest. Touch-down, lift-off and the ends
    are such points already; where they lie too far apart, the trajectory is retimed with rests
    at more waypoints, spaced at most 0.8 of a part's duration.

    Returns the (possibly retimed) trajectory and the (start, end) time of each part.
    """
    dt = path.model.servo_period_s
    budget = (max_samples - 1) * dt
    rests = set(path.rest_indices.tolist())
    traj = trajectory
    for _ in range(30):
        times = traj.times_s
        seg = np.diff(times)
        if seg.size and seg.max() > budget:
            k = int(np.argmax(seg))
            raise ValueError(
                f"segment {k}..{k + 1} takes {seg[k]:.2f} s, longer than one servoj program part "
                f"({budget:.2f} s); resample the path more densely"
            )
        stops = sorted(rests)
        t_stops = times[stops]
        parts: list[tuple[float, float]] = []
        start, too_long = 0, []
        while start < len(stops) - 1:
            reach = np.flatnonzero(t_stops <= t_stops[start] + budget + 1e-12)
            end = int(reach[-1])
            if end == start:  # the next rest is too far: add rests between the two
                too_long.append((stops[start], stops[start + 1]))
                end = start + 1
            parts.append((float(t_stops[start]), float(t_stops[end])))
            start = end
        if not too_long:
            return traj, parts
        for a, b in too_long:
            marks = np.arange(times[a], times[b], 0.8 * budget)[1:]
            rests.update(int(np.searchsorted(times, m)) for m in marks)
            rests.add(int(np.searchsorted(times, 0.5 * (times[a] + times[b]))))
        traj = time_parameterize(
            path.joints, path.positions_m, limits, path.model.max_joint_speed_rad_s, sorted(rests)
        )
    raise ValueError("could not split the servoj stream into parts that end at rest")


def servoj_programs(
    path: RobotPath,
    trajectory: JointTrajectory | None = None,
    name: str | None = DEFAULT_NAME,
    lookahead_time_s: float = 0.1,
    gain: int = 300,
    max_lines: int = 5000,
    limits: RobotLimits = DEFAULT_LIMITS,
    check_config: CheckConfig = DEFAULT_CHECKS,
    call: bool = True,
) -> list[str]:
    """Streaming variant for dense paths: the timed joint trajectory as ``servoj`` commands.

    The trajectory (default: ``path.trajectory(limits)``) is sampled at the controller's period
    (2 ms e-Series, 8 ms CB3); each ``servoj(q, t=period, lookahead_time, gain)`` blocks for one
    period, so the robot follows the time parameterization. A program of more than
    ``max_lines`` samples is split into parts that each end where the trajectory is at rest
    (see :func:`_servoj_parts`; the trajectory is retimed with ``limits`` and extra rests where
    needed), sent one after another; each starts with a ``movej`` to its first sample and ends
    by holding its last sample for the lookahead time, then ``stopj``. ``lookahead_time`` 0.1 s
    and ``gain`` 300 are UR's defaults (smooth tracking).
    """
    _require_ok(path, check_config)
    if max_lines < 10:
        raise ValueError(f"max_lines must be at least 10, got {max_lines}")
    base = sanitize_program_name(name)
    dt = path.model.servo_period_s
    traj = trajectory if trajectory is not None else path.trajectory(limits)
    hold = int(np.ceil(lookahead_time_s / dt))
    if traj.duration_s / dt + 1 + hold <= max_lines:
        parts = [(0.0, traj.duration_s)]
    else:
        traj, parts = _servoj_parts(path, traj, limits, max_lines - hold)
    programs = []
    for part, (ta, tb) in enumerate(parts):
        t = np.append(np.arange(ta, tb, dt), tb)
        if t.size > 1 and t[-1] - t[-2] < 1e-9:
            t = t[:-1]
        chunk = traj.sample(t)
        chunk = np.vstack([chunk, np.repeat(chunk[-1:], hold, axis=0)])  # settle on the last sample
        pname = base if part == 0 else f"{base}_{part + 1}"
        lines = [
            f"def {pname}():",
            f"  set_tcp(p[{_fmt(path.tcp, 6)}])",
            f"  movej([{_fmt(chunk[0], 6)}], a={limits.joint_accel_rad_s2:.4f}, "
            f"v={limits.joint_speed_rad_s:.4f}, r=0)",
        ]
        lines += [
            f"  servoj([{_fmt(qk, 6)}], t={dt:.4f}, lookahead_time={lookahead_time_s:.3f}, gain={int(gain)})"
            for qk in chunk[1:]
        ]
        lines += ["  stopj(2.0)", "end", f"{pname}()", ""] if call else ["  stopj(2.0)", "end", ""]
        programs.append("\n".join(lines))
    return programs
