"""``thermoteach simulate``: record a stroke in the simulated teaching cell, with ground truth."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from thermoteach_app.cli._outputs import output_folder
from thermoteach_app.cli._progress import terminal_bar
from thermoteach_app.cli.cell_options import add_cell_arguments, build_config
from thermoteach_app.core.sensors.base import Sensor
from thermoteach_app.errors import ThermoTeachError

#: Files of which a recording folder holds at least one (docs/recording-format.md).
RECORDING_MARKERS = ("metadata.json", "index.jsonl")


class SimulateError(ThermoTeachError):
    """Invalid simulation parameters or an output folder that cannot be written."""


#: SimulationConfig field -> (the option that sets it, its argparse dest).
CONFIG_FLAGS = {
    "object": ("--object", "object"),
    "stroke": ("--stroke", "stroke"),
    "length_m": ("--length", "length"),
    "speed_m_s": ("--speed", "speed"),
    "material": ("--material", "material"),
    "seconds": ("--seconds", "seconds"),
    "frame_rate_hz": ("--fps", "fps"),
    "seed": ("--seed", "seed"),
    "depth_scale": ("--resolution-scale", "resolution_scale"),
    "rgb_scale": ("--resolution-scale", "resolution_scale"),
}
_CONFIG_ERROR = re.compile(r"SimulationConfig\.(\w+)=.*?: (.*)", re.DOTALL)


def flag_message(message: str, args: argparse.Namespace) -> str:
    """A SimulationConfig error in the user's terms: the option and the value given, not the field.

    ``SimulationConfig.depth_scale=0.0: must lie in (0.05, 2.0]`` becomes
    ``--resolution-scale 0: must lie in (0.05, 2.0]``; other messages are returned unchanged.
    """
    m = _CONFIG_ERROR.fullmatch(message)
    if m is None or m.group(1) not in CONFIG_FLAGS:
        return message
    flag, dest = CONFIG_FLAGS[m.group(1)]
    value = getattr(args, dest)
    shown = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{flag} {shown}: {m.group(2).replace('must be None or in', 'must lie in')}"


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="record a finger stroke in the simulated teaching cell (with ground truth)",
        description="Render a finger stroke over a work object in the simulated teaching cell "
        "(3D sensor, RGB and thermal camera from a physically based heat trace) and write it as a "
        "recording folder with ground truth (true contact points, stroke, hand labels, rig).",
    )
    p.add_argument(
        "--object",
        default="plate",
        help="plate, cylinder, freeform, or the path of an STL/PLY/OBJ mesh in metres (default: plate)",
    )
    p.add_argument(
        "--stroke",
        default="line",
        choices=["line", "arc", "zigzag", "spiral"],
        help="path shape (default: line)",
    )
    p.add_argument(
        "--length", type=float, default=0.15, metavar="M", help="stroke length in metres (default: 0.15)"
    )
    p.add_argument(
        "--speed", type=float, default=0.03, metavar="M_PER_S", help="fingertip speed in m/s (default: 0.03)"
    )
    p.add_argument(
        "--material",
        default="abs",
        choices=["abs", "pla", "wood", "aluminium"],
        help="material of the work object (default: abs)",
    )
    p.add_argument(
        "--seconds",
        type=float,
        default=None,
        metavar="S",
        help="recording duration in seconds (default: the whole stroke, lift-off and 2 s after)",
    )
    p.add_argument(
        "--fps",
        "--frame-rate",
        dest="fps",
        type=float,
        default=10.0,
        help="frames per second of the streams (default: 10)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default: 0)")
    p.add_argument(
        "--resolution-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="scale of the 3D sensor's and RGB camera's resolution, for quick trials (default: 1.0)",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        default=None,
        metavar="FILE.yaml",
        help="write this rig calibration (from 'thermoteach calibrate rig') into the recording instead of "
        "the simulator's true rig, so that fusion runs on an estimated calibration as on a real cell",
    )
    p.add_argument(
        "--scale-calibration",
        action="store_true",
        help="with --calibration: scale its intrinsics when it was made at another image resolution "
        "(same lenses), and say so",
    )
    p.add_argument(
        "--calibration-session",
        action="store_true",
        help="write a simulated calibration session (chessboard views and robot touch points) instead of a stroke",
    )
    p.add_argument("--views", type=int, default=30, help="views of a calibration session (default: 30)")
    p.add_argument(
        "--poses",
        choices=["guided", "random"],
        default="guided",
        help="calibration session: board poses that follow the coverage hints as in the app's wizard "
        "(default), or random poses seen by all three sensors (they miss the RGB image's corners)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace the recording (or calibration session) in --out"
    )
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="recording folder to create")
    add_cell_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the recording (or calibration session) and print where it is."""
    if args.calibration_session:
        return _calibration_session(args)
    output_folder(args.out, overwrite=args.overwrite, kind="recording", markers=RECORDING_MARKERS)
    from thermoteach_app.core.recording import record
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

    try:
        config = build_config(
            args,
            object=args.object,
            stroke=args.stroke,
            length_m=args.length,
            speed_m_s=args.speed,
            material=args.material,
            seconds=args.seconds,
            frame_rate_hz=args.fps,
            seed=args.seed,
            depth_scale=args.resolution_scale,
            rgb_scale=args.resolution_scale,
        )
        cell = SimulatedCell(config)
    except ValueError as exc:
        raise SimulateError(flag_message(str(exc), args)) from None
    sensor: Sensor = cell
    if args.calibration is not None:
        from thermoteach_app.core.calibration.calibration_file import load_rig
        from thermoteach_app.core.calibration.resolution import scale_rig, size_ratio_hint
        from thermoteach_app.core.sensors.calibrated import CalibratedSensor

        rig = load_rig(args.calibration)  # a bad file raises an error naming it
        if args.scale_calibration:
            own = cell.rig
            sizes = {
                n: (getattr(own, n).width, getattr(own, n).height)
                for n in ("depth_camera", "rgb_camera", "thermal_camera")
            }
            try:
                rig, notes = scale_rig(rig, sizes)
            except ValueError as exc:
                cell.close()
                raise SimulateError(f"--scale-calibration: {exc}") from None
            for note in notes:
                print(f"calibration {args.calibration}: {note}")
        try:
            sensor = CalibratedSensor(cell, rig, calibration_source=str(args.calibration))
        except ValueError as exc:
            hint = size_ratio_hint(rig, cell.rig)
            cell.close()
            raise SimulateError(f"{exc}; {hint}" if hint else str(exc)) from None
    bar = terminal_bar(cell.n_frames, "simulating")
    try:
        record(
            sensor,
            args.out,
            overwrite=args.overwrite,
            progress=(lambda done, total: bar.update(1)) if bar is not None else None,
        )
    finally:
        if bar is not None:
            bar.close()
        cell.close()
    span_s = (cell.n_frames - 1) / config.frame_rate_hz
    print(f"wrote {cell.n_frames} frames spanning {span_s:.1f} s to {args.out}")
    return 0


def _calibration_session(args: argparse.Namespace) -> int:
    from thermoteach_app.cli.calibrate import MIN_VIEWS, session_out
    from thermoteach_app.core.calibration.simulate import write_simulated_session

    if args.views < MIN_VIEWS:
        raise SimulateError(f"--views must be at least {MIN_VIEWS}, got {args.views}")
    out = session_out(args)
    write_simulated_session(out, n_views=args.views, seed=args.seed, poses=args.poses)
    print(f"wrote a simulated calibration session with {args.views} {args.poses} views to {out}")
    return 0
