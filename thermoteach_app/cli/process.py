"""``thermoteach process REC --out path.json`` and ``thermoteach evaluate path.json --truth REC``.

``process`` runs the contact estimator (paper modules 2-3) over a recording and writes the
contact path (``docs/path-format.md``); ``evaluate`` prints the paper's figures of a contact path
against the recording's true stroke (``docs/estimator.md``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from thermoteach_app.cli._outputs import output_file
from thermoteach_app.errors import InputFileError, ThermoTeachError

METHODS = ("anchor", "temperature", "divergence", "spatiotemporal")


#: Exit code of ``process`` when the recording gave no, or far too few, contact points.
EXIT_SHORTFALL = 1


class EstimationError(ThermoTeachError):
    """The estimator cannot run on this input (no truth labels for ``--segmentation truth``, ...)."""


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``process`` and ``evaluate`` subcommands."""
    p = subparsers.add_parser(
        "process",
        help="estimate the contact path of a recorded stroke",
        description="Run the contact estimator over a recording: fusion, hand/object segmentation, "
        "anchor points, candidate regions and the Bayesian contact point per frame. Writes the "
        "contact path as JSON (format thermoteach.contact_path, docs/path-format.md) with the "
        "recording's folder and identity. Classical segmentation reads no ground truth; a recording "
        "without frames is an error. When the recording yields no contact point, or points for fewer "
        "than half of the frames with a touch, the path is still written and process exits 1 with "
        "one line saying why (frames with a hand, with a touch, regions paired and decided). When the "
        "fingertip gives fewer than 2 points (the 3D sensor never saw it) but the heat shows a fresh "
        "trace, the contact path follows the trace alone and process warns so (exit 0).",
    )
    p.add_argument("recording", metavar="REC", help="recording folder")
    p.add_argument("--method", choices=METHODS, default="divergence", help="estimator (default: divergence)")
    p.add_argument(
        "--segmentation",
        choices=("classical", "truth", "network"),
        default="classical",
        help="hand/object segmentation: classical (temperature, colour, geometry), the recording's "
        "ground-truth labels (simulated recordings) or network (the shipped RandLA-Net)",
    )
    p.add_argument(
        "--points", type=int, default=None, metavar="N", help="keep N points evenly spread in time"
    )
    p.add_argument("--out", required=True, metavar="PATH", help="contact path JSON to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=run_process)

    e = subparsers.add_parser(
        "evaluate",
        help="compare a contact path with a recording's true stroke",
        description="Print the mean deviation from the true stroke, the standard deviation of the step "
        "length (paper Eq. 13) and the maximum deviation, in millimetres. The contact path must come "
        "from the --truth recording (its recording_id, else its recording folder, is checked).",
    )
    e.add_argument("path", metavar="PATH", help="contact path JSON")
    e.add_argument("--truth", required=True, metavar="REC", help="recording with the true stroke")
    e.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    e.set_defaults(func=run_evaluate)


def _open_recording(path: str, *, truth: bool = True) -> Any:
    from thermoteach_app.core.recording import Recording

    if not Path(path).exists():
        raise InputFileError(path, "no such recording folder")
    return Recording.open(path, truth=truth)


def _progress(enabled: bool):  # noqa: ANN202 - a small closure
    if not enabled:
        return None

    def show(done: int, total: int | None) -> None:
        text = f"\rframe {done}" + (f" / {total}" if total else "")
        print(text, end="", file=sys.stderr, flush=True)

    return show


def run_process(args: argparse.Namespace) -> int:
    """Estimate and write the contact path; returns the exit code."""
    from thermoteach_app.core.contact_path import save_contact_path
    from thermoteach_app.core.estimator.config import EstimatorConfig
    from thermoteach_app.core.estimator.source import (
        estimate_contact_path,
        shortfall_reason,
        thin_contact_path,
        trace_fallback_note,
    )

    out = output_file(args.out, overwrite=args.overwrite)
    # classical segmentation reads no truth: missing or unreadable label images do not matter
    rec = _open_recording(args.recording, truth=args.segmentation == "truth")
    if len(rec) == 0:
        raise EstimationError(f"{args.recording}: the recording has no frames")
    rec_id = rec.identity()
    if args.segmentation == "truth" and rec.frames_with_truth == 0:
        raise EstimationError(
            f"{args.recording}: --segmentation truth needs ground-truth labels; this recording has none"
        )
    if args.points is not None and args.points < 2:
        raise EstimationError(f"--points must be at least 2, got {args.points}")
    show = _progress(not args.quiet and sys.stderr.isatty())
    try:
        path = estimate_contact_path(
            rec,
            EstimatorConfig(method=args.method),
            segmentation=args.segmentation,
            recording=str(Path(args.recording).resolve()),
            progress=show,
        )
    except ValueError as exc:
        raise EstimationError(f"{args.recording}: {exc}") from None
    finally:
        if show is not None:
            print(file=sys.stderr)
    reason = shortfall_reason(path)  # before thinning: the points the recording gave
    if args.points is not None:
        path = thin_contact_path(path, args.points)
    path = dataclasses.replace(path, recording_id=rec_id)
    try:
        save_contact_path(out, path)
    except OSError as exc:  # checked before the work; a full disk can still fail here
        raise EstimationError(f"{out}: cannot write the contact path: {exc}") from None
    stats = path.parameters.get("estimator_stats", {})
    if not args.quiet:
        fallback = stats.get("anchor_fallbacks", 0)
        note = f", {fallback} from the fingertip alone (heat trace hidden)" if fallback else ""
        print(f"{len(path)} contact points ({len(path.gaps)} frames without contact{note}) -> {args.out}")
        if len(path) >= 2:
            from thermoteach_app.core.robot.outliers import flag_outliers

            # the same test the planner applies: say now which points it will leave out
            flags = flag_outliers(path.times_s, path.positions_sensor_m)
            if flags.count:
                print(
                    f"note: {flags.summary(path.frame_indices)} when planning (check, export, run); "
                    "the contact path keeps every point"
                )
    fallback_note = trace_fallback_note(path)
    if fallback_note is not None:
        print(f"thermoteach process: warning: {args.recording}: {fallback_note}", file=sys.stderr)
    if reason is not None:
        # the path is written for inspection, but a run that found (almost) nothing says why
        print(f"thermoteach process: {args.recording}: {reason}", file=sys.stderr)
        return EXIT_SHORTFALL
    return 0


def _check_same_recording(path: Any, path_file: str, rec: Any, truth: str) -> None:
    """The contact path must come from the ``--truth`` recording: by its identity, else by its folder."""
    if path.recording_id is not None:
        if path.recording_id != rec.identity():
            made = f" ({path.recording})" if path.recording else ""
            raise EstimationError(
                f"{path_file}: the contact path was made from another recording{made} than --truth "
                f"{truth} (their recording_id differs)"
            )
        return
    if path.recording is not None:
        if Path(path.recording).resolve() != Path(truth).resolve():
            raise EstimationError(
                f"{path_file}: the contact path was made from {path.recording}, not from --truth {truth}"
            )
        return
    print(f"note: {path_file} names no recording; cannot check that it came from {truth}", file=sys.stderr)


def run_evaluate(args: argparse.Namespace) -> int:
    """Print the figures of a contact path against the true stroke; returns the exit code."""
    from thermoteach_app.core.contact_path import load_contact_path
    from thermoteach_app.core.evaluation import evaluate_points

    path = load_contact_path(args.path)
    rec = _open_recording(args.truth)
    _check_same_recording(path, args.path, rec, args.truth)
    stroke = rec.stroke_truth()
    if stroke is None:
        raise EstimationError(f"{args.truth}: the recording has no true stroke (truth/stroke.json)")
    if len(path) == 0:
        raise EstimationError(f"{args.path}: the contact path has no points")
    if len(stroke.polyline_sensor) < 2:
        raise EstimationError(f"{args.truth}: the true stroke has fewer than 2 points")
    errors = evaluate_points(path.positions_sensor_m, stroke.polyline_sensor)
    undefined = [k for k, v in errors.to_dict().items() if v is None]  # NaN: too few points
    if undefined:
        raise EstimationError(
            f"{args.path}: {', '.join(undefined)} not defined for {len(path)} contact points "
            "(the step length figures need at least 3)"
        )
    result: dict[str, Any] = {
        **errors.to_dict(),
        "method": path.method,
        "path": str(args.path),
        "truth": str(args.truth),
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"contact path     {args.path} ({path.method}, {errors.n_points} points)")
    print(f"mean deviation   {errors.mean_deviation_mm:.3f} mm")
    print(
        f"step length std  {errors.step_length_std_mm:.3f} mm (mean step {errors.mean_step_length_mm:.3f} mm)"
    )
    print(f"max deviation    {errors.max_deviation_mm:.3f} mm")
    print(
        f"stroke covered   {errors.coverage_pct:.1f} % (start gap {errors.start_gap_mm:.1f} mm, "
        f"end gap {errors.end_gap_mm:.1f} mm)"
    )
    return 0
