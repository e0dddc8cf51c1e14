"""Crash-safe recording writer: frame files written atomically, then an fsynced append-only index line.

Order of operations per frame (the crash-safety argument):

1. every image is encoded in memory, written to a hidden temporary name, flushed, fsynced and
   renamed to its final name (``os.replace`` is atomic), and the directories are fsynced;
2. only then is the frame's line appended to ``index.jsonl`` and the index flushed and fsynced.

A process killed at any moment therefore leaves an index whose complete lines all name complete,
durable files; at worst the last line is cut short (the frame in flight), which the reader drops.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from thermoteach_app import __version__
from thermoteach_app.core.frames import Frame, FrameTruth, Rig, StrokeTruth
from thermoteach_app.core.recording.format import (
    DEPTH_ENCODING,
    INDEX_FILE,
    LABELS,
    METADATA_FILE,
    RGB_ENCODING,
    STREAMS,
    STROKE_FILE,
    THERMAL_ENCODING,
    PngOptions,
    RecordingError,
    crc32_hex,
    dumps,
    encode_png,
    finite_float,
    to_counts,
)
from thermoteach_app.core.recording.schema import FileRef, build_metadata
from thermoteach_app.core.recording.truth import stroke_to_dict
from thermoteach_app.core.sensors.base import Sensor

ENCODINGS = {"depth": DEPTH_ENCODING, "rgb": RGB_ENCODING, "thermal": THERMAL_ENCODING}


def _utc_now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` through a hidden temporary file and an atomic rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        if fsync:
            os.fsync(f.fileno())
    os.replace(tmp, path)


def _prepare_folder(path: Path, overwrite: bool) -> None:
    if path.exists() and not path.is_dir():
        raise RecordingError(path, "exists and is not a folder")
    if path.is_dir() and any(path.iterdir()):
        if not overwrite:
            raise RecordingError(
                path, "folder exists and is not empty (pass overwrite=True to replace a recording)"
            )
        if not (path / METADATA_FILE).exists() and not (path / INDEX_FILE).exists():
            raise RecordingError(path, "refusing to overwrite a non-empty folder that is not a recording")
        shutil.rmtree(path)
    path.mkdir(parents=True, exist_ok=True)


class RecordingWriter:
    """Write frames (and optional simulator ground truth) into a new recording folder.

    Parameters
    ----------
    path:
        Folder to create. It must not exist or be empty, unless ``overwrite`` is True and it
        holds a recording (a folder that is not a recording is never deleted).
    rig:
        Calibration the frames are to be fused with; frame sizes must match its cameras.
    sensor_metadata:
        JSON-serializable description of the source (``Sensor.metadata()``).
    stroke_truth:
        Ground truth of the whole stroke, written at open when known in advance (simulator).
    frame_rate_hz:
        Nominal frame rate of the source, stored for information (None if unknown).
    png:
        PNG encoder settings.
    fsync:
        Flush files and directories to disk per frame (crash and power-loss safety). Only
        tests of throughput should turn it off.

    Use it as a context manager; :meth:`close` marks the recording as cleanly closed.
    """

    def __init__(
        self,
        path: str | Path,
        rig: Rig,
        sensor_metadata: dict[str, Any],
        *,
        stroke_truth: StrokeTruth | None = None,
        overwrite: bool = False,
        frame_rate_hz: float | None = None,
        png: PngOptions | None = None,
        fsync: bool = True,
    ) -> None:
        self.path = Path(path)
        self.rig = rig
        self._png = png or PngOptions()
        self._fsync = fsync
        self._count = 0
        self._with_truth = 0
        self._closed = False
        self._shapes = {
            "depth": (rig.depth_camera.height, rig.depth_camera.width),
            "rgb": (rig.rgb_camera.height, rig.rgb_camera.width),
            "thermal": (rig.thermal_camera.height, rig.thermal_camera.width),
        }
        rate = None if frame_rate_hz is None else finite_float(frame_rate_hz, "frame_rate_hz")
        stroke_d = None if stroke_truth is None else stroke_to_dict(stroke_truth)
        try:
            self._metadata = build_metadata(
                rig,
                sensor_metadata,
                software_version=__version__,
                created_utc=_utc_now(),
                frame_rate_hz=rate,
                has_stroke_truth=stroke_truth is not None,
                encodings=ENCODINGS,
            )
            metadata_bytes = dumps(self._metadata, indent=2).encode()
            stroke_bytes = None if stroke_d is None else dumps(stroke_d).encode()
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"sensor metadata / stroke truth must be JSON-serializable (finite numbers): {exc}"
            ) from exc
        _prepare_folder(self.path, overwrite)
        for d in (*STREAMS, LABELS):
            (self.path / d).mkdir()
        if stroke_bytes is not None:
            (self.path / STROKE_FILE).parent.mkdir(parents=True, exist_ok=True)
            write_atomic(self.path / STROKE_FILE, stroke_bytes, fsync=fsync)
        write_atomic(self.path / METADATA_FILE, metadata_bytes, fsync=fsync)
        self._index = open(self.path / INDEX_FILE, "xb")  # noqa: SIM115 - held open for appends
        if fsync:
            _fsync_dir(self.path)

    # ---------------------------------------------------------------------------- public API
    @property
    def frame_count(self) -> int:
        """Number of frames completely written (indexed) so far."""
        return self._count

    def write(self, frame: Frame, truth: FrameTruth | None = None) -> int:
        """Append one frame (and its ground truth); returns its index in the recording.

        Frames are numbered in write order (0, 1, 2, ...); ``frame.index`` is not stored.

        Raises
        ------
        ValueError
            The frame's image sizes differ from the rig's cameras, or a timestamp is not finite.
        """
        if self._closed:
            raise ValueError(f"{self.path}: recording writer is closed")
        i = self._count
        images = self._encode(frame, truth)
        timestamps = {
            s: finite_float(frame.timestamps[s], f"frame {frame.index} timestamp {s!r}") for s in STREAMS
        }
        refs: dict[str, FileRef] = {}
        for key, data in images.items():
            name = f"{key}/{i:06d}.png"
            write_atomic(self.path / name, data, fsync=self._fsync)
            refs[key] = FileRef(name, len(data), crc32_hex(data))
        if self._fsync:
            for key in images:
                _fsync_dir(self.path / key)
        line: dict[str, Any] = {
            "index": i,
            "timestamps": timestamps,
            "files": {s: refs[s].to_dict() for s in STREAMS},
        }
        if truth is not None:
            cp = truth.contact_point_sensor
            line["truth"] = {
                "contact_point_sensor": None
                if cp is None
                else [finite_float(x, "contact point") for x in cp],
                "pressure": finite_float(truth.pressure, "pressure"),
                "labels": refs[LABELS].to_dict() if LABELS in refs else None,
            }
        self._append_line(dumps(line).encode() + b"\n")
        self._count += 1
        self._with_truth += truth is not None
        return i

    def close(self) -> None:
        """Close the index and mark the recording as cleanly closed (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._index.close()
        # Ctrl-C can land between the index line's write and the counters' update: the index
        # is the record of what was written completely, so the counts are taken from it
        self._count, self._with_truth = _count_index(self.path / INDEX_FILE, self._count, self._with_truth)
        meta = dict(self._metadata)
        meta.update(
            closed=True, frame_count=self._count, frames_with_truth=self._with_truth, closed_utc=_utc_now()
        )
        write_atomic(self.path / METADATA_FILE, dumps(meta, indent=2).encode(), fsync=self._fsync)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        # Every indexed frame is complete even when the caller failed, so the recording is closed
        # (and marked as such) in any case.
        self.close()

    # ---------------------------------------------------------------------------- internals
    def _encode(self, frame: Frame, truth: FrameTruth | None) -> dict[str, bytes]:
        arrays = {"depth": frame.depth_m, "rgb": frame.rgb, "thermal": frame.thermal_c}
        for s, a in arrays.items():
            if a.shape[:2] != self._shapes[s]:
                raise ValueError(
                    f"frame {frame.index}: {s} image is {a.shape[1]}x{a.shape[0]}, the rig's {s} camera is "
                    f"{self._shapes[s][1]}x{self._shapes[s][0]}"
                )
        out = {
            "depth": encode_png(to_counts(frame.depth_m, DEPTH_ENCODING), self._png),
            "rgb": encode_png(np.asarray(frame.rgb, dtype=np.uint8), self._png),
            "thermal": encode_png(to_counts(frame.thermal_c, THERMAL_ENCODING), self._png),
        }
        if truth is not None and truth.labels is not None:
            labels = np.asarray(truth.labels)
            if labels.shape != self._shapes["depth"]:
                raise ValueError(
                    f"frame {frame.index}: labels are {labels.shape}, depth is {self._shapes['depth']}"
                )
            out[LABELS] = encode_png(labels.astype(np.int8).view(np.uint8), self._png)
        return out

    def _append_line(self, line: bytes) -> None:
        start = self._index.tell()
        try:
            self._index.write(line)
            self._index.flush()
        except BaseException:
            # Leave no partial line behind (disk full, interrupted): the next frame must not be
            # appended after a fragment, which would corrupt a line in the middle of the index.
            self._index.truncate(start)
            self._index.seek(start)
            raise
        if self._fsync:
            # the line is whole and its frame's files are on disk: a Ctrl-C during the sync
            # keeps it (close() counts the frames from the index), as a reader already saw it
            os.fsync(self._index.fileno())


def record(
    sensor: Sensor,
    path: str | Path,
    *,
    max_frames: int | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    overwrite: bool = False,
) -> Path:
    """Record frames of ``sensor`` (with its ground truth, when it has any) into a new folder.

    Reads until the sensor is exhausted (``read()`` returns None) or ``max_frames`` are written.
    The stroke ground truth is stored when the sensor offers ``stroke_truth()`` (the simulator).
    ``progress(done, total)`` is called after each frame (``total`` is ``max_frames``).
    Returns the recording's path.
    """
    if max_frames is not None and max_frames < 0:
        raise ValueError(f"max_frames must be >= 0, got {max_frames}")
    stroke_fn = getattr(sensor, "stroke_truth", None)
    stroke = stroke_fn() if callable(stroke_fn) else None
    with RecordingWriter(
        path,
        sensor.rig,
        sensor.metadata(),
        stroke_truth=stroke,
        overwrite=overwrite,
        frame_rate_hz=sensor.frame_rate_hz,
    ) as writer:
        while max_frames is None or writer.frame_count < max_frames:
            frame = sensor.read()
            if frame is None:
                break
            writer.write(frame, sensor.truth())
            if progress is not None:
                progress(writer.frame_count, max_frames)
    return Path(path)


def _count_index(index: Path, count: int, with_truth: int) -> tuple[int, int]:
    """Complete frame lines and those with truth in an index file (the given counts if it cannot be read)."""
    try:
        lines = [ln for ln in index.read_bytes().split(b"\n") if ln.strip()]
        return len(lines), sum(1 for ln in lines if json.loads(ln).get("truth") is not None)
    except (OSError, ValueError):
        return count, with_truth
