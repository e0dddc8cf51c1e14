"""``thermoteach info DIR``: summary of a recording (frames, duration, streams, sensors, ground truth)."""

from __future__ import annotations

import argparse
import json
from typing import Any


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``info`` subcommand."""
    p = subparsers.add_parser(
        "info",
        help="summarize a recording",
        description="Print a summary of a recording folder: frames, duration, frame rate, streams, "
        "sensors, ground truth, and whether it was closed cleanly or recovered after a crash. "
        "The folder is validated; a bad file gives one error line and exit code 2.",
    )
    p.add_argument("dir", metavar="DIR", help="recording folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--verify", action="store_true", help="also decode every frame and check every checksum (slower)"
    )
    p.set_defaults(func=run)


def summarize(rec: Any) -> dict[str, Any]:
    """The summary of an open :class:`~thermoteach_app.core.recording.Recording` as a JSON-ready dict."""
    meta = rec.metadata
    stroke = rec.stroke_truth()
    cams = {"depth": rec.rig.depth_camera, "rgb": rec.rig.rgb_camera, "thermal": rec.rig.thermal_camera}
    return {
        "path": str(rec.path),
        "format": meta["format"],
        "format_version": meta["format_version"],
        "software_version": meta["software"]["version"],
        "created_utc": meta["created_utc"],
        "status": "closed" if rec.closed else "recovered",
        "frames": len(rec),
        "duration_s": rec.duration_s,
        "frame_rate_hz": rec.measured_frame_rate_hz,
        "nominal_frame_rate_hz": rec.frame_rate_hz,
        "streams": rec.streams,
        "cameras": {k: c.to_dict() for k, c in cams.items()},
        "sensor": meta["sensor"],
        "ground_truth": {
            "present": rec.has_truth,
            "frames_with_truth": rec.frames_with_truth,
            "stroke_points": None if stroke is None else int(stroke.polyline_sensor.shape[0]),
        },
        "notes": list(rec.notes),
    }


def _stream_line(name: str, s: dict[str, Any]) -> str:
    size = f"{s['width']} x {s['height']}"
    kind = f"{8 if s['dtype'] == 'uint8' else 16}-bit {'RGB' if s['channels'] == 3 else 'grey'} PNG"
    text = f"    {name:<8} {size:>12}  {kind}"
    if s["unit"]:
        text += f", {s['unit']} = count * {s['scale']:g}"
        if s["offset"]:
            text += f" {'+' if s['offset'] > 0 else '-'} {abs(s['offset']):g}"
    if s["invalid"] is not None:
        text += f", {s['invalid']} = no value"
    return text


def _scalar_items(d: dict[str, Any], limit: int = 12) -> list[str]:
    items = [f"{k}={v}" for k, v in d.items() if isinstance(v, (str, int, float, bool)) or v is None]
    return items[:limit] + (["..."] if len(items) > limit else [])


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable text of :func:`summarize`'s dict."""
    if s["status"] == "closed":
        status = "closed cleanly"
    else:
        status = (
            "not closed: recovered after the writer stopped (crash or kill); all indexed frames are complete"
        )
    rate = "n/a" if s["frame_rate_hz"] is None else f"{s['frame_rate_hz']:.3f} Hz"
    if s["nominal_frame_rate_hz"] is not None:
        rate += f" (nominal {s['nominal_frame_rate_hz']:g} Hz)"
    lines = [
        f"Recording {s['path']}",
        f"  format        {s['format']} v{s['format_version']}, thermoteach {s['software_version']}, "
        f"created {s['created_utc']}",
        f"  status        {status}",
        f"  frames        {s['frames']}",
        f"  duration      {s['duration_s']:.3f} s",
        f"  frame rate    {rate}",
        "  streams",
        *(_stream_line(k, v) for k, v in s["streams"].items()),
        "  cameras",
    ]
    for k, c in s["cameras"].items():
        dist = (
            "no distortion" if not any(c["dist"]) else "distortion " + ", ".join(f"{x:g}" for x in c["dist"])
        )
        lines.append(
            f"    {k:<8} {c['width']} x {c['height']}  fx {c['fx']:.1f} fy {c['fy']:.1f} "
            f"cx {c['cx']:.1f} cy {c['cy']:.1f}, {dist}"
        )
    sensor = _scalar_items(s["sensor"])
    lines.append(f"  sensor        {', '.join(sensor) if sensor else '(no description)'}")
    gt = s["ground_truth"]
    if gt["present"]:
        parts = [f"per-frame truth for {gt['frames_with_truth']} of {s['frames']} frames"]
        if gt["stroke_points"] is not None:
            parts.append(f"stroke polyline of {gt['stroke_points']} points")
        lines.append(f"  ground truth  yes: {'; '.join(parts)}")
    else:
        lines.append("  ground truth  none")
    lines += [f"  note          {n}" for n in s["notes"]]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Open (and optionally verify) the recording and print its summary."""
    from thermoteach_app.core.recording import Recording

    rec = Recording.open(args.dir)
    if args.verify:
        rec.verify()
    s = summarize(rec)
    if args.verify:
        s["verified"] = True
    print(json.dumps(s, indent=2) if args.json else format_summary(s))
    return 0
