"""``thermoteach calibrate``: intrinsics, stereo pair, rig session, robot registration, simulated session."""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from thermoteach_app.cli import CliError
from thermoteach_app.cli._outputs import output_file, output_folder
from thermoteach_app.errors import InputFileError, ThermoTeachError

if TYPE_CHECKING:
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord

#: Fewest board views a calibration session is simulated with (intrinsics need 4).
MIN_VIEWS = 4


def _board(args: argparse.Namespace):
    """The board of ``--board`` and ``--square``; a bad value is an error naming the option."""
    from thermoteach_app.core.calibration.board import BoardError, ChessboardModel, parse_board_size

    try:
        cols, rows = parse_board_size(args.board)
    except BoardError as exc:
        raise CliError(f"--board {args.board}: {exc}") from None
    try:
        return ChessboardModel(cols=cols, rows=rows, square_m=args.square)
    except BoardError as exc:
        flag, value = ("--square", f"{args.square:g}") if "square" in str(exc) else ("--board", args.board)
        raise CliError(f"{flag} {value}: {exc}") from None


def _yaml_out(args: argparse.Namespace) -> Path:
    return output_file(args.out, overwrite=args.overwrite, suffixes=(".yaml", ".yml"))


def _write(out: Path, rec: CalibrationRecord) -> Path:
    from thermoteach_app.core.calibration.calibration_file import write_calibration

    try:
        return write_calibration(out, rec)
    except OSError as exc:  # checked before the work; a full disk can still fail here
        raise CliError(f"{out}: cannot write the calibration: {exc}") from None


def session_out(args: argparse.Namespace) -> Path:
    """The calibration session folder of ``--out``, checked (shared with ``simulate``)."""
    return output_folder(
        args.out, overwrite=args.overwrite, kind="calibration session", markers=["session.json"]
    )


#: File name endings read as images (thermal frames also as .npy arrays in degrees C).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".npy")
#: After this many images in which no board of the given size is found, the size is reported as wrong.
EARLY_VIEWS = 5


def _files(pattern: str) -> list[Path]:
    """Files matching ``pattern``, sorted; those that are not images are skipped with a warning."""
    files = sorted(Path(p) for p in glob.glob(pattern))
    if not files:
        raise InputFileError(pattern, "no files match this pattern")
    images = [f for f in files if f.suffix.lower() in IMAGE_SUFFIXES and f.is_file()]
    for f in files:
        if f not in images:
            print(f"warning: {f}: not an image file, skipped", file=sys.stderr)
    if not images:
        raise InputFileError(pattern, f"none of the {len(files)} matching files is an image")
    return images


def _read_image(path: Path, modality: str) -> np.ndarray:
    """A colour image (RGB order), or a thermal frame: .npy in degrees C, or an 8/16-bit image."""
    if path.suffix.lower() == ".npy":
        try:
            return np.load(path)
        except (OSError, ValueError) as exc:
            raise InputFileError(path, f"cannot read the array ({exc})") from exc
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputFileError(path, "not a readable image")
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB)
        if modality == "thermal":
            img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    return img


def _detect(
    files: list[Path], board, modality: str
) -> tuple[dict[str, np.ndarray], dict[str, str], tuple[int, int]]:
    from thermoteach_app.core.calibration.detect import detect_rgb, detect_thermal

    corners, failed, size = {}, {}, None
    for k, f in enumerate(files):
        img = _read_image(f, modality)
        det = detect_thermal(img, board) if modality == "thermal" else detect_rgb(img, board)
        if size is not None and det.image_size != size:
            raise InputFileError(f, f"image size {det.image_size} differs from the first image's {size}")
        size = det.image_size
        if det.found:
            corners[f.name] = det.corners
        else:
            failed[f.name] = det.reason
        if k + 1 == EARLY_VIEWS and not corners and len(files) > EARLY_VIEWS:
            reasons = "; ".join(sorted({r.split(":")[0] for r in failed.values()}))
            raise CliError(
                f"--board {board.cols}x{board.rows}: no board of {board.cols}x{board.rows} inner corners "
                f"found in the first {EARLY_VIEWS} images ({files[0].name} to {f.name}: {reasons}); count "
                "the inner corners (where four squares meet) along a row and a column"
            )
    assert size is not None
    return corners, failed, size


def _need_views(corners: dict, failed: dict[str, str], board, label: str) -> None:
    """Too few usable views: one line per view with its reason."""
    if len(corners) >= 4:
        return
    lines = [f"{label}: {len(corners)} usable views of {len(corners) + len(failed)}, need at least 4"]
    lines += [f"  {vid}: {reason}" for vid, reason in sorted(failed.items())]
    if failed and all("not found" in r for r in failed.values()):
        lines.append(f"  (is --board {board.cols}x{board.rows} the count of inner corners?)")
    raise CliError("\n".join(lines))


def _print_intrinsics(label: str, res, failed: dict[str, str], board) -> None:
    cam = res.camera
    print(
        f"{label}: RMS {res.rms_px:.4f} px ({res.rms_mm:.3f} mm at 1 m), fx {cam.fx:.2f} fy {cam.fy:.2f} px"
    )
    for vid, err in sorted(res.per_view_rms_px.items()):
        mark = "  REJECTED: " + res.rejected[vid] if vid in res.rejected else ""
        print(f"  {vid}: {err:.4f} px{mark}")
    for vid, reason in sorted(failed.items()):
        print(f"  {vid}: not used: {reason}")
    _print_model_error(res, board)


def _print_model_error(res, board, distance_m: float = 1.0) -> None:
    """Coverage and the model's error over the whole image (a finished batch: no next-view hint)."""
    from thermoteach_app.core.calibration.uncertainty import model_error_map

    kept = {v: c for v, c in res.corners.items() if v in res.poses}
    if res.coverage is not None:
        print(f"  coverage: the views reach {100 * res.coverage.area_fraction:.0f}% of the image")
    if len(kept) < 2:
        return
    m = model_error_map(kept, res.poses, board, res.camera, distance_m)
    verdict = "" if m.corner_px <= 0.5 else ": take views with the board near the image corners"
    print(
        f"  model error over the whole image (1 sigma): {m.centre_px:.2f} px at the centre, "
        f"{m.corner_px:.2f} px at the worst corner{verdict}"
    )


def _cmd_intrinsics(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord
    from thermoteach_app.core.calibration.intrinsics import calibrate_intrinsics

    out = _yaml_out(args)
    board = _board(args)
    corners, failed, size = _detect(_files(args.images), board, args.modality)
    _need_views(corners, failed, board, args.modality)
    res = calibrate_intrinsics(corners, board, size, args.modality)
    _print_intrinsics(args.modality, res, failed, board)
    rec = CalibrationRecord(board=board)
    rec.cameras[args.modality] = res.camera
    rec.camera_rms_px[args.modality] = res.rms_px
    rec.camera_rms_mm[args.modality] = res.rms_mm
    print(f"wrote {_write(out, rec)}")
    return 0


def _cmd_stereo(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord
    from thermoteach_app.core.calibration.extrinsics import calibrate_extrinsics
    from thermoteach_app.core.calibration.intrinsics import calibrate_intrinsics

    out = _yaml_out(args)
    board = _board(args)
    files_a, files_b = _files(args.images_a), _files(args.images_b)
    if len(files_a) != len(files_b):
        raise InputFileError(
            args.images_b, f"{len(files_b)} images, but --images-a has {len(files_a)}: need pairs"
        )
    res = {}
    views = {}
    for name, files, modality in (("a", files_a, args.modality_a), ("b", files_b, args.modality_b)):
        c, failed, size = _detect(files, board, modality)
        by_index = {str(i): c[f.name] for i, f in enumerate(files) if f.name in c}
        _need_views(by_index, failed, board, f"camera {name}")
        res[name] = calibrate_intrinsics(by_index, board, size, name)
        views[name] = by_index
        _print_intrinsics(f"camera {name}", res[name], failed, board)
    ext = calibrate_extrinsics(views["a"], views["b"], board, res["a"].camera, res["b"].camera)
    print(
        f"stereo: RMS {ext.rms_px:.4f} px over {ext.n_views} pairs, baseline {1000 * ext.baseline_m:.2f} mm"
    )
    rec = CalibrationRecord(board=board)
    for name in ("a", "b"):
        rec.cameras[name] = res[name].camera
        rec.camera_rms_px[name] = res[name].rms_px
    rec.transforms["T_a_b"] = ext.T_ref_cam
    rec.quality["rms_px_a_b"] = ext.rms_px
    rec.quality["baseline_mm"] = 1000 * ext.baseline_m
    print(f"wrote {_write(out, rec)}")
    return 0


def _cmd_rig(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.session import CalibrationSession

    out = _yaml_out(args)
    session = CalibrationSession.load(args.session_dir)
    res = session.compute()
    if res.robot is None:
        raise CliError(f"{args.session_dir}: no robot registration (no touch points, no hand-eye poses)")
    for vid, fails in sorted(res.failures.items()):
        for modality, reason in fails.items():
            print(f"{vid} {modality}: {reason}")
    for name, intr in res.intrinsics.items():
        ref = res.refined[name]
        print(
            f"{name}: RMS {ref.rms_cam_px:.4f} px (intrinsics alone {intr.rms_px:.4f} px, "
            f"{len(intr.rejected)} views rejected); T_sensor_{name} baseline "
            f"{1000 * np.linalg.norm(ref.T_ref_cam.translation):.2f} mm; the views reach "
            f"{100 * intr.coverage.area_fraction:.0f}% of the image"
        )
        for vid, reason in intr.rejected.items():
            print(f"  {vid} rejected: {reason}")
    if np.isfinite(res.rgb_thermal_rms_px):
        print(f"rgb -> thermal through the rig: RMS {res.rgb_thermal_rms_px:.4f} px")
    if res.robot is not None:
        print(
            f"robot ({res.robot.method}): residual RMS {res.robot.rms_mm:.3f} mm, max {res.robot.max_mm:.3f} mm"
        )
    rec = session.record(res)
    if args.resolution_scale != 1.0:
        from thermoteach_app.core.calibration.resolution import scale_camera

        f = args.resolution_scale
        for name in ("sensor", "rgb"):
            cam = rec.cameras[name]
            rec.cameras[name] = scale_camera(cam, int(round(cam.width * f)), int(round(cam.height * f)))
            print(
                f"{name}: intrinsics scaled from {cam.width}x{cam.height} to "
                f"{rec.cameras[name].width}x{rec.cameras[name].height} (--resolution-scale {f:g})"
            )
    print(f"wrote {_write(out, rec)}")
    return 0


def read_pairs(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Touch-point pairs from a CSV with header ``base_x,base_y,base_z,sensor_x,sensor_y,sensor_z`` (m)."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "pairs file not found")
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    want = ["base_x", "base_y", "base_z", "sensor_x", "sensor_y", "sensor_z"]
    if header != want:
        raise InputFileError(path, f"header must be {','.join(want)}, got {','.join(header)!r}")
    rows = []
    for k, ln in enumerate(lines[1:], start=2):
        try:
            vals = [float(x) for x in ln.split(",")]
        except ValueError as exc:
            raise InputFileError(path, f"line {k}: not numbers ({exc})") from exc
        if len(vals) != 6:
            raise InputFileError(path, f"line {k}: {len(vals)} values, expected 6")
        rows.append(vals)
    arr = np.array(rows, float).reshape(-1, 6)
    return arr[:, 3:], arr[:, :3]


def _cmd_robot(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord
    from thermoteach_app.core.calibration.robot_registration import register_touch_points

    out = _yaml_out(args)
    p_sensor, p_base = read_pairs(args.pairs)
    res = register_touch_points(p_sensor, p_base)
    print(
        f"T_base_sensor from {len(p_base)} touch points: residual RMS {res.rms_mm:.3f} mm, max {res.max_mm:.3f} mm"
    )
    if res.rms_mm > args.max_residual:
        worst = np.argsort(res.residuals_m)[::-1][:3]
        names = ", ".join(f"pair {k + 1} ({1000 * res.residuals_m[k]:.1f} mm)" for k in worst)
        msg = (
            f"residual RMS {res.rms_mm:.3f} mm is above --max-residual {args.max_residual:g} mm; worst: {names}. "
            "Check that each line pairs the TCP with the same corner the sensor measured"
        )
        if not args.force:
            print(f"error: {msg}; nothing written (--force writes anyway)", file=sys.stderr)
            return 1
        print(f"warning: {msg}; writing anyway (--force)", file=sys.stderr)
    rec = CalibrationRecord()
    rec.transforms["T_base_sensor"] = res.T_base_sensor
    rec.quality["robot_rms_mm"] = res.rms_mm
    rec.quality["robot_max_mm"] = res.max_mm
    print(f"wrote {_write(out, rec)}")
    return 0


def _cmd_handeye(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord
    from thermoteach_app.core.calibration.robot_registration import register_hand_eye
    from thermoteach_app.core.calibration.session import CalibrationSession

    out = _yaml_out(args)
    session = CalibrationSession.load(args.session_dir)
    poses, flanges = [], []
    for vid, view in session.views.items():
        if view.T_base_flange is None:
            print(f"{vid}: no robot pose, skipped")
            continue
        d = session.detections(vid).board3d
        if d is None or d.T_sensor_board is None:
            reason = "no 3D sensor images" if d is None else d.reason or d.detection.reason
            print(f"{vid}: not used: {reason}")
            continue
        poses.append(d.T_sensor_board)
        flanges.append(view.T_base_flange)
    if len(poses) < 3:
        raise CliError(
            f"{args.session_dir}: {len(poses)} usable robot poses with the board seen, need at least 3"
        )
    res = register_hand_eye(poses, flanges, session.board.object_points())
    print(
        f"T_base_sensor from {len(poses)} robot poses (hand-eye, board on the flange): residual RMS "
        f"{res.rms_mm:.3f} mm, max {res.max_mm:.3f} mm"
    )
    if res.rms_mm > args.max_residual and not args.force:
        print(
            f"error: residual RMS {res.rms_mm:.3f} mm is above --max-residual {args.max_residual:g} mm; "
            "nothing written (--force writes anyway)",
            file=sys.stderr,
        )
        return 1
    rec = CalibrationRecord(board=session.board)
    rec.cameras["sensor"] = session.depth_camera
    rec.transforms["T_base_sensor"] = res.T_base_sensor
    assert res.T_flange_board is not None
    rec.transforms["T_flange_board"] = res.T_flange_board
    rec.quality["robot_rms_mm"] = res.rms_mm
    rec.quality["robot_max_mm"] = res.max_mm
    print(f"wrote {_write(out, rec)}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from thermoteach_app.core.calibration.simulate import write_simulated_session

    if args.views < MIN_VIEWS:
        raise ThermoTeachError(f"--views must be at least {MIN_VIEWS}, got {args.views}")
    out = session_out(args)
    if args.hand_eye:
        from thermoteach_app.core.calibration.simulate import write_simulated_hand_eye

        write_simulated_hand_eye(out, n_views=args.views, seed=args.seed)
        print(f"wrote a simulated hand-eye session with {args.views} robot poses to {out}")
        return 0
    write_simulated_session(out, n_views=args.views, seed=args.seed, poses=args.poses)
    print(f"wrote a simulated calibration session with {args.views} {args.poses} views to {out}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``calibrate`` and its subcommands."""
    p = subparsers.add_parser("calibrate", help="calibrate cameras, the sensor rig and the robot base")
    sub = p.add_subparsers(dest="calibrate_command", metavar="STEP", required=True)

    def board_args(q: argparse.ArgumentParser) -> None:
        q.add_argument("--board", required=True, help="inner corners COLSxROWS, e.g. 9x6")
        q.add_argument("--square", required=True, type=float, help="square size in metres")
        yaml_out(q)

    def yaml_out(q: argparse.ArgumentParser) -> None:
        q.add_argument("--out", required=True, help="calibration YAML to write (.yaml or .yml)")
        q.add_argument("--overwrite", action="store_true", help="replace an existing --out file")

    q = sub.add_parser("intrinsics", help="one camera's intrinsics from board images")
    q.add_argument("--images", required=True, help="glob of images (thermal: .npy in degrees C or 8/16-bit)")
    q.add_argument("--modality", choices=["rgb", "thermal"], default="rgb")
    board_args(q)
    q.set_defaults(func=_cmd_intrinsics)

    q = sub.add_parser("stereo", help="two cameras: intrinsics, then R and T of camera b in camera a")
    q.add_argument("--images-a", required=True, help="glob of camera a's images (paired by sorted order)")
    q.add_argument("--images-b", required=True, help="glob of camera b's images")
    q.add_argument("--modality-a", choices=["rgb", "thermal"], default="rgb")
    q.add_argument("--modality-b", choices=["rgb", "thermal"], default="rgb")
    board_args(q)
    q.set_defaults(func=_cmd_stereo)

    q = sub.add_parser("rig", help="the whole rig from a calibration session folder")
    q.add_argument("session_dir", help="session folder (session.json and view files)")
    q.add_argument(
        "--resolution-scale",
        type=float,
        default=1.0,
        metavar="F",
        help="write the 3D sensor's and RGB camera's intrinsics for images F times the session's size "
        "(same lenses; the thermal camera keeps its size), e.g. 2 for a session taken at half resolution",
    )
    yaml_out(q)
    q.set_defaults(func=_cmd_rig)

    def residual_args(q: argparse.ArgumentParser) -> None:
        q.add_argument(
            "--max-residual",
            type=float,
            default=2.0,
            metavar="MM",
            help="refuse (exit 1, write nothing) when the residual RMS is above this (default 2 mm)",
        )
        q.add_argument("--force", action="store_true", help="write even when the residual is above the limit")

    q = sub.add_parser("robot", help="T_base_sensor from touch-point pairs")
    q.add_argument("--pairs", required=True, help="CSV base_x,base_y,base_z,sensor_x,sensor_y,sensor_z (m)")
    residual_args(q)
    yaml_out(q)
    q.set_defaults(func=_cmd_robot)

    q = sub.add_parser("handeye", help="T_base_sensor with the board on the flange (robot poses and images)")
    q.add_argument(
        "session_dir",
        help="session folder whose views carry the flange pose (T_base_flange) and 3D-sensor images",
    )
    residual_args(q)
    yaml_out(q)
    q.set_defaults(func=_cmd_handeye)

    q = sub.add_parser("simulate-session", help="write a calibration session from the simulated cell")
    q.add_argument("--out", required=True, help="session folder to write")
    q.add_argument("--overwrite", action="store_true", help="replace the calibration session in --out")
    q.add_argument("--views", type=int, default=30, help="number of board views (default 30)")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument(
        "--poses",
        choices=["guided", "random"],
        default="guided",
        help="board poses that follow the coverage hints (default) or random ones",
    )
    q.add_argument(
        "--hand-eye", action="store_true", help="a hand-eye session: the board on the robot's flange"
    )
    q.set_defaults(func=_cmd_simulate)
