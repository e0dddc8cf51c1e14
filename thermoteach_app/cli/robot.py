"""``thermoteach export|check|run``: robot paths from contact paths, checked, exported, executed.

Each command takes either a contact path (``thermoteach.contact_path``, planned here with the
default planning parameters) or a robot path (``thermoteach.robot_path``). A path that fails
its checks is printed waypoint by waypoint and the command exits with 1; nothing is exported
for execution or sent.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from thermoteach_app.cli import CliError
from thermoteach_app.cli._outputs import existing_parts, output_file
from thermoteach_app.core.robot.base import FIRST_RUN_SPEED_SCALE
from thermoteach_app.core.robot.checks import DEFAULT_CHECKS
from thermoteach_app.core.robot.kinematics import UR_MODELS
from thermoteach_app.core.robot.path import RobotPath
from thermoteach_app.core.robot.planner import DEFAULT_PLAN, PlanConfig
from thermoteach_app.core.robot.segments import describe_lift
from thermoteach_app.core.robot.timing import RobotLimits

EXIT_CHECK_FAILED = 1

#: Bounds of the motion options: (flag, least, largest, unit). Below the least a path takes
#: hours (and URScript prints v=0.0000); above the largest it is no teaching speed any more.
BOUNDS = {
    "speed": ("--speed", 0.001, 1.0, "m/s"),
    "accel": ("--accel", 0.01, 5.0, "m/s^2"),
    "joint_speed": ("--joint-speed", 0.01, 3.0, "rad/s"),
    "joint_accel": ("--joint-accel", 0.01, 20.0, "rad/s^2"),
    "speed_scale": ("--speed-scale", 0.01, 1.0, ""),
}
#: The contact speed without --speed: 50 mm/s (RobotLimits.contact_speed_m_s).
DEFAULT_SPEED_M_S = 0.05


def _bounded(args: argparse.Namespace, key: str) -> float | None:
    value = getattr(args, key, None)
    if value is None:
        return None
    flag, lo, hi, unit = BOUNDS[key]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise CliError(f"{flag} {value:g}{' ' + unit if unit else ''} must lie in [{lo:g}, {hi:g}]")
    return float(value)


def _limits(args: argparse.Namespace) -> RobotLimits:
    """The motion limits of the command line, each bounded (checked before any planning).

    ``--speed`` is the constant TCP speed along the contact part; the free moves (approach,
    retreat, transfers) go no faster.
    """
    speed = _bounded(args, "speed")
    speed = DEFAULT_SPEED_M_S if speed is None else speed
    d = RobotLimits()
    accel = _bounded(args, "accel")
    joint_speed = _bounded(args, "joint_speed")
    joint_accel = _bounded(args, "joint_accel")
    return RobotLimits(
        tcp_speed_m_s=speed,
        tcp_accel_m_s2=d.tcp_accel_m_s2 if accel is None else accel,
        joint_speed_rad_s=d.joint_speed_rad_s if joint_speed is None else joint_speed,
        joint_accel_rad_s2=d.joint_accel_rad_s2 if joint_accel is None else joint_accel,
        contact_speed_m_s=speed,
    )


def parse_tcp(text: str) -> tuple[float, float, float, float, float, float]:
    """``--tcp x,y,z,rx,ry,rz`` (m, axis-angle rad) as a 6-tuple; argparse type."""
    parts = text.replace(" ", "").split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not 6 numbers x,y,z,rx,ry,rz (m, rad)") from None
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} is not 6 finite numbers x,y,z,rx,ry,rz (m, rad)")
    if max(abs(v) for v in values[:3]) > 1.0 or max(abs(v) for v in values[3:]) > 2 * math.pi:
        raise argparse.ArgumentTypeError(f"{text!r}: offsets within 1 m and rotations within 2 pi rad")
    return values  # type: ignore[return-value]


def parse_roll(text: str) -> tuple[str, float]:
    """``--roll travel|fixed[:DEG]`` as (mode, roll offset in rad); argparse type."""
    mode, _, deg = text.partition(":")
    if mode == "travel" and not deg:
        return "travel", 0.0
    if mode == "fixed":
        try:
            value = float(deg) if deg else 0.0
        except ValueError:
            raise argparse.ArgumentTypeError(f"--roll fixed:DEG needs degrees, got {deg!r}") from None
        if not (math.isfinite(value) and abs(value) <= 360):
            raise argparse.ArgumentTypeError(f"--roll fixed:DEG needs degrees within 360, got {deg!r}")
        return "fixed", math.radians(value)
    raise argparse.ArgumentTypeError(f"--roll must be travel, fixed or fixed:DEG, got {text!r}")


def _tcp_setting(args: argparse.Namespace) -> tuple[tuple[float, ...] | None, str | None]:
    """The TCP the user gave (``--tcp``, else the device configuration's), and its origin."""
    if getattr(args, "tcp", None) is not None:
        return tuple(args.tcp), "--tcp"
    if getattr(args, "config", None):
        from thermoteach_app.core.devices import load_device_config

        cfg = load_device_config(args.config)
        if cfg.robot.tcp is not None:
            return cfg.robot.tcp, f"robot.tcp in {args.config}"
    return None, None


def plan_config(args: argparse.Namespace, limits: RobotLimits) -> PlanConfig:
    """Planning parameters of the command line: TCP, roll, dwell; the roll rate from the limits.

    The roll rate is bounded so that wrist 3 (the roll) stays within 70 % of the joint speed
    at the contact speed, and at most 5 degrees per millimetre: the rest is left to wrist 3's
    share of the translation and of the tilt (at 80 % a UR10e slowed to 86 % of ``--speed``
    round the stroke corpus's 150 degree "V").
    """
    tcp, _ = _tcp_setting(args)
    mode, offset = getattr(args, "roll", None) or ("travel", 0.0)
    rate = min(0.7 * limits.joint_speed_rad_s / limits.contact_speed_m_s, math.radians(5.0) / 1e-3)
    return replace(
        DEFAULT_PLAN,
        tcp=tuple(tcp) if tcp is not None else DEFAULT_PLAN.tcp,
        roll_mode=mode,
        roll_offset_rad=offset,
        max_roll_rate_rad_m=min(rate, DEFAULT_PLAN.max_roll_rate_rad_m * 5),
        dwell=bool(getattr(args, "dwell", False)),
    )


def load_path(file: str | Path, robot: str | None, config: PlanConfig | None = None) -> RobotPath:
    """A robot path from a contact path or robot path JSON file (format detected from its content).

    A contact path is planned with ``config`` (default: the default planning parameters); a
    robot path file fixes the arm and the TCP (a ``config`` with another non-zero TCP is refused).
    """
    from thermoteach_app.core.contact_path import FORMAT as CONTACT_FORMAT
    from thermoteach_app.core.contact_path import load_contact_path
    from thermoteach_app.core.robot.pathjson import FORMAT as ROBOT_FORMAT
    from thermoteach_app.core.robot.pathjson import MAX_FILE_BYTES, load_robot_path
    from thermoteach_app.core.robot.planner import plan_from_contact_path

    config = config or DEFAULT_PLAN
    file = Path(file)
    try:
        size = file.stat().st_size
        if size > MAX_FILE_BYTES:
            raise CliError(f"{file}: {size} bytes is more than the limit of {MAX_FILE_BYTES}")
        head = json.loads(file.read_text(encoding="utf-8"), parse_constant=lambda c: None)
    except FileNotFoundError:
        raise CliError(f"{file}: file not found") from None
    except RecursionError:
        raise CliError(f"{file}: cannot read a JSON path (nested too deeply)") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise CliError(f"{file}: cannot read a JSON path ({exc})") from None
    fmt = head.get("format") if isinstance(head, dict) else None
    if fmt == ROBOT_FORMAT:
        path = load_robot_path(file)
        if robot is not None and robot != path.model.name:
            raise CliError(f"{file}: the path is for a {path.model.name}, not a {robot}")
        if any(config.tcp) and not np.allclose(config.tcp, path.tcp, atol=1e-9):
            raise CliError(
                f"{file}: the path was planned for TCP {list(np.round(path.tcp, 6))}, not "
                f"{list(config.tcp)}; plan it again from its contact path"
            )
        return path
    if fmt == CONTACT_FORMAT:
        contact = load_contact_path(file)
        try:
            return plan_from_contact_path(contact, robot or "ur5e", config, contact_path_file=str(file))
        except ValueError as exc:
            raise CliError(f"{file}: cannot plan a robot path: {exc}") from None
    raise CliError(f"{file}: 'format' is {fmt!r}, expected {CONTACT_FORMAT!r} or {ROBOT_FORMAT!r}")


def _load(args: argparse.Namespace) -> tuple[RobotPath, RobotLimits]:
    """Bounds first, then plan or load; the outliers removed are reported on stderr."""
    limits = _limits(args)
    if getattr(args, "speed_scale", None) is not None:
        _bounded(args, "speed_scale")
    path = load_path(args.path, args.robot, plan_config(args, limits))
    outliers = path.source.get("outliers") or []
    if outliers:
        frames = ", ".join(str(o["frame_index"]) for o in outliers[:20]) + (
            " ..." if len(outliers) > 20 else ""
        )
        reasons = sorted({o["reason"] for o in outliers})
        print(
            f"note: {len(outliers)} implausible contact point(s) left out ({', '.join(reasons)}) at frames {frames}",
            file=sys.stderr,
        )
    if path.source.get("strokes", 1) > 1:
        lifts = path.source.get("lifts") or []
        where = "; ".join(describe_lift(lift) for lift in lifts[:5]) + ("; ..." if len(lifts) > 5 else "")
        print(
            f"note: {path.source['strokes']} strokes: the tool lifts off and approaches again {where or 'between them'}"
            " (check that the finger was lifted there)",
            file=sys.stderr,
        )
    return path, limits


def _print_failures(path: RobotPath, out=None) -> bool:
    """Print the check result (failures to ``out``, default stdout); True if the path passes."""
    out = out or sys.stdout
    report = path.check(DEFAULT_CHECKS)
    if report.ok:
        print(f"ok: all {len(path)} waypoints pass the checks ({path.model.name})")
        return True
    for failure in report.failures:
        print(f"FAIL {failure}", file=out)
    print(f"{len(report.failing_indices)} of {len(path)} waypoints fail: {report.summary()}", file=out)
    return False


def _warn_slow_contact(path: RobotPath, limits: RobotLimits) -> None:
    """A note where a joint limit holds a contact move below 90 % of the contact speed."""
    from thermoteach_app.core.robot.path import CONTACT
    from thermoteach_app.core.robot.urscript import move_speeds

    v = move_speeds(path, limits)[1:]
    contact = (path.kinds[1:] == CONTACT) & (path.kinds[:-1] == CONTACT)
    slow = np.flatnonzero(contact & (v < 0.9 * limits.contact_speed_m_s)) + 1
    if slow.size:
        print(
            f"note: the joint speed limit holds {slow.size} contact move(s) below 90 % of "
            f"{limits.contact_speed_m_s:g} m/s (slowest {v[slow - 1].min():.4f} m/s at waypoint {slow[0]})",
            file=sys.stderr,
        )


def _write_texts_atomic(files: list[Path], texts: list[str]) -> None:
    """Write each text to its file through a temporary file and a rename.

    All parts are written to temporary files first and renamed only when every one was
    written, so a failure (disk full, bad folder) leaves any previous files untouched.
    """
    tmps: list[str] = []
    try:
        for f, text in zip(files, texts, strict=True):
            f.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{f.name}.", suffix=".tmp", dir=f.parent)
            tmps.append(tmp)
            with os.fdopen(fd, "w", encoding="ascii", newline="\n") as out:
                out.write(text)
                out.flush()
                os.fsync(out.fileno())
        for f, tmp in zip(files, tmps, strict=True):
            os.replace(tmp, f)
    except BaseException:
        for tmp in tmps:
            Path(tmp).unlink(missing_ok=True)
        raise


def _part_files(out: Path, count: int) -> list[Path]:
    """``out`` and, for a program split into parts, ``OUT_2.ext``, ``OUT_3.ext`` ..."""
    return [out] + [out.with_name(f"{out.stem}_{i + 1}{out.suffix}") for i in range(1, count)]


def cmd_export(args: argparse.Namespace) -> int:
    """``thermoteach export``: write URScript or robot path JSON of a path that passes its checks."""
    from thermoteach_app.core.robot.pathjson import save_robot_path
    from thermoteach_app.core.robot.urscript import servoj_programs, urscript_programs

    out = output_file(args.out, overwrite=args.overwrite)
    parts = existing_parts(out)
    if parts and not args.overwrite:
        raise CliError(
            f"{parts[0]}: a part of an earlier export of {out.name}; give --overwrite to replace it"
        )
    path, limits = _load(args)
    if not _print_failures(path, sys.stderr):
        return EXIT_CHECK_FAILED
    _warn_slow_contact(path, limits)
    if args.format == "json":
        try:
            save_robot_path(out, path, path.trajectory(limits), limits)
        except OSError as exc:
            raise CliError(f"{out}: cannot write the robot path: {exc}") from None
        print(f"wrote {out} ({len(path)} waypoints)")
        return 0
    if args.streaming:
        programs = servoj_programs(path, path.trajectory(limits), args.name, limits=limits)
    else:
        programs = urscript_programs(path, args.name, limits, move=args.move)
    files = _part_files(out, len(programs))
    try:
        _write_texts_atomic(files, programs)
    except OSError as exc:
        raise CliError(f"{out}: cannot write the URScript program: {exc}") from None
    for f in files:
        print(f"wrote {f}")
    # parts of an earlier, longer export under the same name would look like a continuation
    stale = [f for f in _part_files(out, len(programs) + 10)[len(programs) :] if f.exists()]
    if stale:
        print(
            f"warning: {', '.join(map(str, stale))} are left from an earlier export and are not part "
            f"of this {len(programs)}-part program",
            file=sys.stderr,
        )
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """``thermoteach check``: print each failing waypoint; exit 1 if any fails."""
    path, _ = _load(args)
    return 0 if _print_failures(path) else EXIT_CHECK_FAILED


def cmd_run(args: argparse.Namespace) -> int:
    """``thermoteach run``: run a checked path on a UR (or simulate it with ``--dry-run``).

    The default ``--speed-scale`` 0.25 is the reduced-speed first run; a larger value the user
    gives is honoured (the backends' own first-run cap is lifted here, since this command
    already starts at the reduced speed unless told otherwise).
    """
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot
    from thermoteach_app.core.robot.urscript import urscript_programs

    path, limits = _load(args)
    if not _print_failures(path, sys.stderr):
        return EXIT_CHECK_FAILED
    scale = float(args.speed_scale)
    tcp, origin = _tcp_setting(args)
    if not np.any(path.tcp) and tcp is None:
        raise CliError(
            "the TCP is zero: the flange itself would be driven onto the part, and the controller's "
            "own tool setting would be overridden; give the tool with --tcp x,y,z,rx,ry,rz (m, rad) or "
            "robot.tcp in --config (--tcp 0,0,0,0,0,0 to really drive the flange)"
        )
    if scale > FIRST_RUN_SPEED_SCALE:
        print(
            f"note: speed scale {scale:g} is above the reduced first-run speed {FIRST_RUN_SPEED_SCALE:g}",
            file=sys.stderr,
        )
    lim = limits.scaled(scale)
    if args.dry_run:
        traj = path.trajectory(lim)
        print(
            f"dry run: {len(path)} waypoints, {traj.duration_s:.2f} s at speed scale {scale:g}; "
            f"nothing sent, would connect to {args.robot_ip} ({args.via}); TCP "
            f"{[round(float(v), 6) for v in path.tcp]}"
            + (f" from {origin}" if origin else " from the path file")
        )
        if args.via == "script":
            programs = urscript_programs(path, "thermoteach_run", lim, call=False)
            print(f"--- would send to {args.robot_ip}:{args.script_port} ---")
            print(programs[0], end="")
            if len(programs) > 1:
                print(f"(and {len(programs) - 1} more part(s): refused over the script port, use --via rtde)")
        else:
            calls = URRtdeRobot(args.robot_ip, limits, first_run_speed_scale=1.0).plan_calls(path, lim)
            print(f"--- would call on {args.robot_ip} (ur_rtde) ---")
            for name, call_args in calls:
                print(_format_call(name, call_args))
        return 0
    if args.via == "script":
        return _run_via_script(path, args.robot_ip, args.script_port, lim, scale)
    robot = URRtdeRobot(args.robot_ip, limits, first_run_speed_scale=1.0)
    robot.connect()
    try:
        robot.execute(path, scale)
        print(f"done: {len(path)} waypoints on {args.robot_ip} (status {robot.state().status})")
    except KeyboardInterrupt:
        robot.stop()  # Ctrl-C must stop the arm, not just the program
        raise
    finally:
        robot.disconnect()
    return 0


def _format_call(name: str, args: tuple) -> str:
    """One ur_rtde call as text; a moveL path one row per line."""
    if name == "moveL":
        rows = "\n".join("    [" + ", ".join(f"{v:.6f}" for v in row) + "]," for row in args[0])
        return f"moveL([  # {len(args[0])} rows: x, y, z, rx, ry, rz, v, a, blend\n{rows}\n  ], {args[1]})"
    if name == "sleep":
        return f"sleep({args[0]:.3f})  # dwell"
    parts = []
    for a in args:
        parts.append("[" + ", ".join(f"{v:.6f}" for v in a) + "]" if isinstance(a, list) else repr(a))
    return f"{name}({', '.join(parts)})"


def _run_via_script(path: RobotPath, host: str, port: int, limits: RobotLimits, scale: float) -> int:
    """Send the path as one URScript program (its def ... end block) to the controller's script port."""
    from thermoteach_app.core.robot.script_sender import URScriptSender
    from thermoteach_app.core.robot.urscript import urscript_programs

    programs = urscript_programs(path, "thermoteach_run", limits, call=False)
    if len(programs) > 1:
        raise CliError(
            f"the path needs {len(programs)} URScript programs; the script port cannot tell when one "
            "ends, so run it with --via rtde"
        )
    reply = URScriptSender(host, port).send(programs[0])
    print(
        f"sent: a {len(path)}-waypoint URScript program to {host}:{port} at speed scale {scale:g} "
        f"(the controller answered {len(reply)} bytes, no error)"
    )
    return 0


def _add_planning(p: argparse.ArgumentParser, models: list[str]) -> None:
    """The options every path command shares: the arm, the tool, the roll, the speeds."""
    p.add_argument(
        "path", help="contact path (thermoteach.contact_path) or robot path (thermoteach.robot_path) JSON"
    )
    p.add_argument(
        "--robot",
        choices=models,
        default=None,
        help="arm model (default: the robot path's own; ur5e for a contact path)",
    )
    p.add_argument(
        "--tcp",
        type=parse_tcp,
        default=None,
        metavar="X,Y,Z,RX,RY,RZ",
        help="tool centre point on the flange in m and axis-angle rad, as set_tcp takes it "
        "(default: robot.tcp of --config, else zero: the flange)",
    )
    p.add_argument(
        "--config", default=None, metavar="FILE", help="device configuration (TOML) whose robot.tcp to use"
    )
    p.add_argument(
        "--roll",
        type=parse_roll,
        default=None,
        metavar="travel|fixed[:DEG]",
        help="roll about the tool axis: travel (default) follows the direction of travel, smoothed, "
        "held through stalls, its rate bounded; fixed[:DEG] keeps a fixed roll of DEG degrees "
        "relative to the base x axis",
    )
    p.add_argument(
        "--dwell",
        action="store_true",
        help="stop and wait where the finger rested (0.5 s or more) as long as it rested",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        help=f"constant TCP speed along the contact part in m/s, in [0.001, 1]; approach, retreat and "
        f"transfers go no faster (default {DEFAULT_SPEED_M_S:g})",
    )
    p.add_argument(
        "--accel", type=float, default=None, help="TCP acceleration in m/s^2, in [0.01, 5] (default 0.5)"
    )
    p.add_argument(
        "--joint-speed",
        type=float,
        default=None,
        help="joint speed in rad/s, in [0.01, 3] (default 1): the first movej and the joint limit of every move",
    )
    p.add_argument(
        "--joint-accel",
        type=float,
        default=None,
        help="joint acceleration in rad/s^2, in [0.01, 20] (default 2)",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export``, ``check`` and ``run`` subcommands."""
    models = sorted(UR_MODELS)

    p = subparsers.add_parser(
        "export",
        help="export a checked robot path as URScript or JSON",
        description="Plan (from a contact path) or load (a robot path), check, time and write the "
        "path. A path that fails its checks is printed, nothing is written and the exit code is 1.",
    )
    _add_planning(p, models)
    p.add_argument("--format", choices=("urscript", "json"), required=True, help="output format")
    p.add_argument(
        "--out", required=True, help="output file (a URScript program split into parts adds OUT_2, OUT_3 ...)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file (and its parts)")
    p.add_argument(
        "--name", default="thermoteach_path", help="URScript program name; sanitized to an identifier"
    )
    p.add_argument(
        "--move", choices=("movel", "movep"), default="movel", help="URScript move (default movel)"
    )
    p.add_argument(
        "--streaming", action="store_true", help="URScript as servoj streaming of the timed joint trajectory"
    )
    p.set_defaults(func=cmd_export)

    p = subparsers.add_parser(
        "check",
        help="check a robot path; prints each failing waypoint",
        description="Plan or load the path and run its checks (reach, joint limits, singularities, "
        "elbow height, workspace box, joint and Cartesian jumps, tool turn and roll rate, contact "
        "waypoints on the recorded surface, flange above the surface). Prints one FAIL line per "
        "failing waypoint and check; exit code 0 if all pass, 1 if any fails, 2 on bad input.",
    )
    _add_planning(p, models)
    p.set_defaults(func=cmd_check)

    p = subparsers.add_parser(
        "run",
        help="run a checked path on a UR (ur_rtde or the script port)",
        description="Check the path, then run it on a UR through ur_rtde (default) or as a URScript "
        "program sent to the controller's script port. A failing path exits with 1 and nothing "
        "is sent. A zero TCP is refused unless given explicitly (--tcp 0,0,0,0,0,0). Nothing is "
        "retried after a protective stop or a lost connection.",
    )
    _add_planning(p, models)
    p.add_argument("--robot-ip", required=True, help="controller address")
    p.add_argument(
        "--speed-scale",
        type=float,
        default=0.25,
        help="fraction [0.01, 1] of the planned speed; accelerations scale with its square "
        "(default 0.25: a first run at reduced speed)",
    )
    p.add_argument(
        "--via",
        choices=("rtde", "script"),
        default="rtde",
        help="rtde: ur_rtde moveJ/moveL, polled, stoppable with Ctrl-C (default); script: send one "
        "URScript program to the script port",
    )
    p.add_argument("--script-port", type=int, default=30002, help="controller script port for --via script")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check and time only, and print what would be sent (the script, or the ur_rtde calls); "
        "nothing connects",
    )
    p.set_defaults(func=cmd_run)
