"""The live-view model: the current sensor, the latest frame and the events the UI listens to.

:class:`LiveSession` is Qt-free and synchronous. ``step()`` reads one frame and publishes it.
A UI that reads frames on a worker thread calls ``read()`` there and ``publish()`` in its GUI
thread, so that every event of the session is emitted in the thread that owns the widgets.

Events (psygnal)
----------------
``frame_changed(frame, truth)``
    A new :class:`~thermoteach_app.core.frames.Frame` (and its :class:`FrameTruth` or None).
``source_changed(source)``
    The sensor was replaced or reopened; ``source`` is its one-line description ("" = none).
``error(message)``
    Reading or opening a source failed; ``message`` is one line for a dialog.
``finished()``
    A finite source (a recording played once) has no more frames.
``recording_changed(recording)``
    Recording into a :class:`~thermoteach_app.core.recording.RecordingWriter` started (True) or
    stopped (False). While recording, :meth:`read` writes every frame it reads (on the thread
    that reads, so a UI writes off its GUI thread) and offers it to ``live_estimate`` if set.

Object temperatures: with :attr:`LiveSession.analyse_object` set, :meth:`read` also fuses and
segments each frame and attaches the object's temperature range
(:func:`~thermoteach_app.core.thermal_display.object_range`) to the update, for the thermal
pane's ``object`` display range.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from psygnal import Signal

from thermoteach_app.core.frames import Frame, FrameTruth
from thermoteach_app.core.sensors.base import Sensor, SensorError
from thermoteach_app.errors import ThermoTeachError

#: Errors that a source raises for reasons the user can act on (bad file, lost device); the
#: session reports them through ``error`` instead of letting them end the program.
SOURCE_ERRORS: tuple[type[BaseException], ...] = (ThermoTeachError, SensorError, OSError, ValueError)


def error_message(exc: BaseException | str) -> str:
    """The first line of an error's message (its type name if it has none), for a dialog or status bar."""
    text = str(exc).strip()
    if text:
        return text.splitlines()[0]
    return type(exc).__name__ if isinstance(exc, BaseException) else "error"


@dataclass(frozen=True)
class FrameUpdate:
    """One frame read from a sensor, with its ground truth (None for real sensors and most recordings).

    ``object_range_c`` is the work object's temperature range (degrees C) when the session
    analyses objects, else None; ``recorded_index`` the frame's index in the recording being
    written, or None.
    """

    frame: Frame
    truth: FrameTruth | None
    object_range_c: tuple[float, float] | None = None
    recorded_index: int | None = None


class FrameSink(Protocol):
    """Where a recording session writes frames (a :class:`~thermoteach_app.core.recording.RecordingWriter`)."""

    @property
    def frame_count(self) -> int: ...

    def write(self, frame: Frame, truth: FrameTruth | None = None) -> int: ...

    def close(self) -> None: ...


class RateMeter:
    """Measured event rate over a sliding window of the last ``window`` events.

    Parameters
    ----------
    window:
        Number of intervals averaged. Default 30: about one second at the sensors' 30 Hz, long
        enough to steady the status-bar figure, short enough to follow a change of source.
    clock:
        Monotonic clock in seconds (injectable for tests).
    """

    def __init__(self, window: int = 30, clock: Callable[[], float] = time.monotonic) -> None:
        if window < 1:
            raise ValueError(f"RateMeter window must be >= 1, got {window}")
        self._times: deque[float] = deque(maxlen=window + 1)
        self._clock = clock

    def tick(self) -> None:
        """Record one event now."""
        self._times.append(self._clock())

    def reset(self) -> None:
        """Forget all events (after a change of source or a pause)."""
        self._times.clear()

    @property
    def rate_hz(self) -> float:
        """Events per second over the window; 0.0 until two events have been seen."""
        if len(self._times) < 2:
            return 0.0
        span = self._times[-1] - self._times[0]
        return (len(self._times) - 1) / span if span > 0 else 0.0


class LiveSession:
    """The sensor the operator is looking at and its latest frame.

    Parameters
    ----------
    sensor:
        Any :class:`~thermoteach_app.core.sensors.base.Sensor`, or None for "no source yet".
    source:
        One-line description for the status bar ("simulated cell", "recording /path").
    reopen:
        Makes a fresh sensor of the same source, for :meth:`restart`; None if the source cannot
        be restarted.
    """

    frame_changed = Signal(object, object)
    source_changed = Signal(str)
    error = Signal(str)
    finished = Signal()
    recording_changed = Signal(bool)

    def __init__(
        self,
        sensor: Sensor | None,
        *,
        source: str = "",
        reopen: Callable[[], Sensor] | None = None,
    ) -> None:
        self._sensor = sensor
        self._source = source if sensor is not None else ""
        self._reopen = reopen
        self._frame: Frame | None = None
        self._truth: FrameTruth | None = None
        self.frames_published = 0
        self.rate = RateMeter()
        #: Fuse and segment each frame read, for the object's temperature range (costs a
        #: fusion and a segmentation per frame, on the reading thread).
        self.analyse_object = False
        self._segmenter: Any = None
        self._object_range: tuple[float, float] | None = None
        self._lock = threading.Lock()
        self._writer: FrameSink | None = None
        self._recording_started: float | None = None
        #: While recording, every frame written is also offered to this live contact estimate
        #: (:class:`~thermoteach_app.core.live_estimate.LiveEstimate`; it keeps the newest).
        self.live_estimate: Any = None
        #: Every frame read is offered to this live 3D view's cloud
        #: (:class:`~thermoteach_app.core.live_cloud.LiveCloud`; it keeps the newest), except
        #: while a live estimate records, which hands its own fused frames over.
        self.live_cloud: Any = None

    # -- state ---------------------------------------------------------------------------
    @property
    def sensor(self) -> Sensor | None:
        return self._sensor

    @property
    def source(self) -> str:
        return self._source

    @property
    def frame(self) -> Frame | None:
        """The latest published frame, or None before the first one (and after a change of source)."""
        return self._frame

    @property
    def truth(self) -> FrameTruth | None:
        return self._truth

    @property
    def frame_rate_hz(self) -> float:
        """The sensor's nominal frame rate (0.0 without a sensor)."""
        return float(self._sensor.frame_rate_hz) if self._sensor is not None else 0.0

    @property
    def can_restart(self) -> bool:
        return self._reopen is not None

    @property
    def object_range_c(self) -> tuple[float, float] | None:
        """The object's temperature range of the latest frame (degrees C), or None."""
        return self._object_range

    # -- recording -----------------------------------------------------------------------
    @property
    def is_recording(self) -> bool:
        return self._writer is not None

    @property
    def recorded_frames(self) -> int:
        """Frames written into the current recording (0 when not recording)."""
        writer = self._writer
        return 0 if writer is None else int(writer.frame_count)

    @property
    def recording_elapsed_s(self) -> float:
        """Seconds since :meth:`start_recording` (0 when not recording)."""
        start = self._recording_started
        return 0.0 if start is None or self._writer is None else time.monotonic() - start

    def start_recording(self, writer: FrameSink) -> None:
        """Write every frame read from now on into ``writer``; emits ``recording_changed(True)``."""
        with self._lock:
            if self._writer is not None:
                raise ThermoTeachError("already recording: stop the current recording first")
            self._writer = writer
            self._recording_started = time.monotonic()
        self.recording_changed.emit(True)

    def stop_recording(self) -> FrameSink | None:
        """Stop writing, close the writer (its frames are complete) and return it; None if not recording.

        Waits for a frame being written on the reading thread; emits ``recording_changed(False)``.
        """
        with self._lock:
            writer, self._writer = self._writer, None
            self._recording_started = None
        if writer is None:
            return None
        writer.close()
        self.recording_changed.emit(False)
        return writer

    # -- reading -------------------------------------------------------------------------
    def read(self) -> FrameUpdate | None:
        """Read the next frame from the sensor without publishing it (safe on a worker thread).

        Returns None when there is no sensor or a finite source is exhausted. Errors of the
        source (:data:`SOURCE_ERRORS`) propagate; pass them to :meth:`report_error`.
        """
        sensor = self._sensor
        if sensor is None:
            return None
        frame = sensor.read()
        if frame is None:
            return None
        truth = sensor.truth()
        recorded = None
        live = None
        with self._lock:
            if self._writer is not None:
                recorded = self._write(frame, truth)
                live = self.live_estimate
                if live is not None:
                    live.submit(frame, truth)
        cloud = self.live_cloud
        if live is None and cloud is not None:
            cloud.submit(frame, truth)
        object_range = self._analyse(sensor, frame, truth) if self.analyse_object else None
        return FrameUpdate(frame, truth, object_range, recorded)

    def _write(self, frame: Frame, truth: FrameTruth | None) -> int:
        writer = self._writer
        assert writer is not None
        try:
            return writer.write(frame, truth)
        except (OSError, ValueError) as exc:
            # The frames written so far are complete: keep them, stop recording and say why.
            self._writer = None
            try:
                writer.close()
            except OSError:
                pass
            raise ThermoTeachError(
                f"recording stopped after {writer.frame_count} frames: {error_message(exc)}"
            ) from exc

    def _analyse(self, sensor: Sensor, frame: Frame, truth: FrameTruth | None) -> tuple[float, float] | None:
        from thermoteach_app.core.segmentation import ClassicalSegmenter
        from thermoteach_app.core.thermal_display import object_range, object_temperatures

        if self._segmenter is None:
            self._segmenter = ClassicalSegmenter()
        try:
            return object_range(object_temperatures(frame, sensor.rig, truth, self._segmenter))
        except ValueError:  # a frame the fusion cannot use: no object range, the view goes on
            return None

    def publish(self, update: FrameUpdate) -> None:
        """Make ``update`` the latest frame and emit ``frame_changed``."""
        self._frame, self._truth = update.frame, update.truth
        self._object_range = update.object_range_c
        self.frames_published += 1
        self.rate.tick()
        self.frame_changed.emit(update.frame, update.truth)

    def report_error(self, exc: BaseException | str) -> None:
        """Emit ``error`` with a one-line message."""
        self.error.emit(error_message(exc))

    def report_finished(self) -> None:
        """Emit ``finished``: the source has no more frames."""
        self.finished.emit()

    def step(self) -> Frame | None:
        """Read and publish one frame synchronously; None at the end of a finite source.

        A source error is reported through ``error`` and then re-raised.
        """
        try:
            update = self.read()
        except SOURCE_ERRORS as exc:
            self.report_error(exc)
            raise
        if update is None:
            if self._sensor is not None:
                self.report_finished()
            return None
        self.publish(update)
        return update.frame

    # -- sources -------------------------------------------------------------------------
    def set_sensor(
        self, sensor: Sensor | None, *, source: str = "", reopen: Callable[[], Sensor] | None = None
    ) -> None:
        """Replace the sensor (closing the old one), forget the latest frame, emit ``source_changed``.

        The caller must make sure no other thread is reading the old sensor.
        """
        old = self._sensor
        self._sensor, self._reopen = sensor, reopen
        self._source = source if sensor is not None else ""
        self._frame, self._truth = None, None
        self._object_range = None
        self._segmenter = None
        self.rate.reset()
        if old is not None and old is not sensor:
            old.close()
        self.source_changed.emit(self._source)

    def restart(self) -> None:
        """Reopen the source from its beginning.

        Raises
        ------
        ThermoTeachError
            If the source cannot be restarted (no ``reopen``), or reopening fails.
        """
        if self._reopen is None:
            raise ThermoTeachError(f"source {self._source or '(none)'!r} cannot be restarted")
        reopen, source = self._reopen, self._source
        if self._sensor is not None:
            self._sensor.close()
            self._sensor = None
        try:
            sensor = reopen()
        except BaseException:
            self.set_sensor(None)
            raise
        self.set_sensor(sensor, source=source, reopen=reopen)

    def close(self) -> None:
        """Stop recording (the frames written are kept) and close the sensor; the session then has no source."""
        self.stop_recording()
        if self._sensor is not None:
            self._sensor.close()
        self._sensor = None
        self._reopen = None

    # -- queries -------------------------------------------------------------------------
    def thermal_at(self, col: int, row: int) -> float | None:
        """Temperature (degrees C) of thermal pixel (col, row) of the latest frame; None outside or NaN."""
        return _pixel(None if self._frame is None else self._frame.thermal_c, col, row)

    def depth_at(self, col: int, row: int) -> float | None:
        """Z-depth (m, sensor frame) of depth pixel (col, row) of the latest frame; None outside or missing."""
        return _pixel(None if self._frame is None else self._frame.depth_m, col, row)


def _pixel(image: np.ndarray | None, col: int, row: int) -> float | None:
    if image is None or not (0 <= row < image.shape[0] and 0 <= col < image.shape[1]):
        return None
    value = float(image[row, col])
    return value if np.isfinite(value) else None
