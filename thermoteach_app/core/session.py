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
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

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
    """One frame read from a sensor, with its ground truth (None for real sensors and most recordings)."""

    frame: Frame
    truth: FrameTruth | None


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
        return FrameUpdate(frame, sensor.truth())

    def publish(self, update: FrameUpdate) -> None:
        """Make ``update`` the latest frame and emit ``frame_changed``."""
        self._frame, self._truth = update.frame, update.truth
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
        """Close the sensor; the session then has no source."""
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
