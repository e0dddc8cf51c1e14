"""``thermoteach export|check|run``: robot paths from contact paths, checked, exported, executed.

Each command takes either a contact path (``thermoteach.contact_path``, planned here with the
default planning parameters) or a robot path (``thermoteach.robot_path``). A path that fails
its checks is printed waypoint by waypoint and the command exits with 1; nothing is exported
for execution or sent.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from thermoteach_app.cli import CliError
from thermoteach_app.core.robot.checks import DEFAULT_CHECKS
from thermoteach_app.core.robot.kinematics import UR_MODELS
from thermoteach_app.core.robot.path import RobotPath
from thermoteach_app.core.robot.timing import RobotLimits

EXIT_CHECK_FAILED = 1


def load_path(file: str | Path, robot: str | None) -> RobotPath:
    """A robot path from a contact path or robot path JSON file (format detected from its content)."""
    from thermoteach_app.core.contact_path import FORMAT as CONTACT_FORMAT
    from thermoteach_app.core.contact_path import load_contact_path
    from thermoteach_app.core.robot.pathjson import FORMAT as ROBOT_FORMAT
    from thermoteach_app.core.robot.pathjson import load_robot_path
    from thermoteach_app.core.robot.planner import plan_from_contact_path

    file = Path(file)
    try:
        head = json.loads(file.read_text(encoding="utf-8"), parse_constant=lambda c: None)
    except FileNotFoundError:
        raise CliError(f"{file}: file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CliError(f"{file}: cannot read a JSON path ({exc})") from None
    fmt = head.get("format") if isinstance(head, dict) else None
    if fmt == ROBOT_FORMAT:
        path = load_robot_path(file)
        if robot is not None and robot != path.model.name:
            raise CliError(f"{file}: the path is for a {path.model.name}, not a {robot}")
        return path
    if fmt == CONTACT_FORMAT:
        contact = load_contact_path(file)
        try:
            return plan_from_contact_path(contact, robot or "ur5e", contact_path_file=str(file))
        except ValueError as exc:
            raise CliError(f"{file}: cannot plan a robot path: {exc}") from None
    raise CliError(f"{file}: 'format' is {fmt!r}, expected {CONTACT_FORMAT!r} or {ROBOT_FORMAT!r}")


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


def _limits(speed: float | None) -> RobotLimits:
    if speed is None:
        return RobotLimits()
    if not 0 < speed <= 1.0:
        raise CliError(f"--speed {speed} m/s must lie in (0, 1]")
    return RobotLimits(tcp_speed_m_s=speed)


def cmd_export(args: argparse.Namespace) -> int:
    """``thermoteach export``: write URScript or robot path JSON of a path that passes its checks."""
    from thermoteach_app.core.robot.pathjson import save_robot_path
    from thermoteach_app.core.robot.urscript import servoj_programs, urscript_programs

    path = load_path(args.path, args.robot)
    if not _print_failures(path, sys.stderr):
        return EXIT_CHECK_FAILED
    limits = _limits(args.speed)
    out = Path(args.out)
    if args.format == "json":
        save_robot_path(out, path, path.trajectory(limits), limits)
        print(f"wrote {out} ({len(path)} waypoints)")
        return 0
    if args.streaming:
        programs = servoj_programs(path, path.trajectory(limits), args.name, limits=limits)
    else:
        programs = urscript_programs(path, args.name, limits, move=args.move)
    files = [out] + [out.with_name(f"{out.stem}_{i + 1}{out.suffix}") for i in range(1, len(programs))]
    for f, program in zip(files, programs, strict=True):
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(program, encoding="ascii")
        print(f"wrote {f}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """``thermoteach check``: print each failing waypoint; exit 1 if any fails."""
    path = load_path(args.path, args.robot)
    return 0 if _print_failures(path) else EXIT_CHECK_FAILED


def cmd_run(args: argparse.Namespace) -> int:
    """``thermoteach run``: run a checked path on a UR (or simulate it with ``--dry-run``)."""
    from thermoteach_app.core.robot.simulated import SimulatedUR
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot

    path = load_path(args.path, args.robot)
    if not _print_failures(path, sys.stderr):
        return EXIT_CHECK_FAILED
    if not 0 < args.speed_scale <= 1:
        raise CliError(f"--speed-scale {args.speed_scale} must lie in (0, 1]")
    if args.dry_run:
        sim = SimulatedUR(path.model.name, time_scale=1e6)
        sim.execute(path, args.speed_scale)
        traj = sim.last_trajectory
        assert traj is not None
        print(
            f"dry run: {len(path)} waypoints, {traj.duration_s:.2f} s at speed scale "
            f"{sim.last_speed_scale:g}; would connect to {args.robot_ip}"
        )
        return 0
    robot = URRtdeRobot(args.robot_ip)
    robot.connect()
    try:
        robot.execute(path, args.speed_scale)
        print(f"done: {len(path)} waypoints on {args.robot_ip} (status {robot.state().status})")
    except KeyboardInterrupt:
        robot.stop()  # Ctrl-C must stop the arm, not just the program
        raise
    finally:
        robot.disconnect()
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export``, ``check`` and ``run`` subcommands."""
    models = sorted(UR_MODELS)
    help_path = "contact path (thermoteach.contact_path) or robot path (thermoteach.robot_path) JSON"

    p = subparsers.add_parser("export", help="export a checked robot path as URScript or JSON")
    p.add_argument("path", help=help_path)
    p.add_argument("--robot", choices=models, default=None, help="arm model (default: the file's, or ur5e)")
    p.add_argument("--format", choices=("urscript", "json"), required=True)
    p.add_argument("--out", required=True, help="output file (long URScript adds FILE_2, FILE_3 ...)")
    p.add_argument("--speed", type=float, default=None, help="TCP speed in m/s (default 0.25)")
    p.add_argument("--name", default="thermoteach_path", help="URScript program name (sanitized)")
    p.add_argument("--move", choices=("movel", "movep"), default="movel", help="URScript move command")
    p.add_argument("--streaming", action="store_true", help="URScript as servoj streaming (dense paths)")
    p.set_defaults(func=cmd_export)

    p = subparsers.add_parser("check", help="check a robot path; prints each failing waypoint")
    p.add_argument("path", help=help_path)
    p.add_argument("--robot", choices=models, default=None, help="arm model (default: the file's, or ur5e)")
    p.set_defaults(func=cmd_check)

    p = subparsers.add_parser("run", help="run a checked path on a UR through ur_rtde")
    p.add_argument("path", help=help_path)
    p.add_argument("--robot-ip", required=True, help="controller address")
    p.add_argument("--robot", choices=models, default=None, help="arm model (default: the file's, or ur5e)")
    p.add_argument("--speed-scale", type=float, default=0.25, help="fraction of planned speed (default 0.25)")
    p.add_argument("--dry-run", action="store_true", help="check and simulate only; nothing connects")
    p.set_defaults(func=cmd_run)
