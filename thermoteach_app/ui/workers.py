"""The one place where the UI runs work off the GUI thread.

:class:`SourceOpener` opens a source (the simulator's set-up takes seconds) on a QThread.
:class:`FrameWorker` reads frames from a :class:`~thermoteach_app.core.session.LiveSession`'s
sensor on a QThread, paced at the sensor's frame rate, and hands each frame to the GUI thread
through a queued signal; the GUI thread then publishes it on the session, so that the
session's events (and every widget update) happen in the GUI thread.

Flow control: the worker reads the next frame only after the GUI thread has published the
previous one, so a slow display lowers the frame rate instead of queueing frames without
bound (and a simulated source is never read ahead of what is shown).
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, QThread, Signal, Slot

from thermoteach_app.core.session import SOURCE_ERRORS, FrameUpdate, LiveSession, error_message
from thermoteach_app.ui.sources import SourceSpec

#: How often a waiting worker checks for stop (s): the longest a stop request waits on an idle worker.
POLL_S = 0.02
#: Longest wait for the worker thread to finish on stop (s); a sensor read normally takes a
#: frame time (tens of ms), a slow simulator step a few hundred.
STOP_TIMEOUT_S = 5.0
#: Longest wait for a source being opened when the window closes (s): the simulator's set-up
#: takes 3 to 10 s on a loaded machine and cannot be interrupted.
OPEN_TIMEOUT_S = 60.0

#: Threads asked to stop that had not finished within their stop timeout (a frame still being
#: estimated on a loaded machine). Qt aborts the process when a running QThread is destroyed, so
#: a thread given up by its worker is kept referenced here until it has finished
#: (:func:`retire_thread`, :func:`wait_retired_threads`).
_RETIRED: list[QThread] = []


def retire_thread(thread: QThread) -> None:
    """Keep ``thread`` (already told to stop) alive until it finishes; drops finished ones."""
    _RETIRED[:] = [t for t in _RETIRED if not t.isFinished()]
    if not thread.isFinished():
        _RETIRED.append(thread)


def wait_retired_threads(timeout_s: float | None = None) -> bool:
    """Wait for the retired threads to finish (each up to ``timeout_s``, None: without limit).

    Returns True when none is left running. The window calls it on close, so that no running
    thread is destroyed with the application.
    """
    for thread in list(_RETIRED):
        if timeout_s is None:
            thread.wait()
        else:
            thread.wait(int(timeout_s * 1000))
    _RETIRED[:] = [t for t in _RETIRED if not t.isFinished()]
    return not _RETIRED


class _FrameThread(QThread):
    """Reads frames in ``run()``; talks to the GUI thread only through its signals.

    Every signal carries the thread itself, so that the GUI side can ignore events still queued
    from a thread it has already stopped and replaced.
    """

    frame_ready = Signal(object, object)
    failed = Signal(object, object)
    exhausted = Signal(object)
    done = Signal(object)

    def __init__(self, session: LiveSession, period_s: float, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._session = session
        self._period_s = period_s
        self.cancel = threading.Event()
        self.playing = threading.Event()
        self.playing.set()
        self.consumed = threading.Event()
        self.consumed.set()

    def _wait(self, event: threading.Event) -> bool:
        """Wait for ``event``; False if cancelled first."""
        while not event.wait(POLL_S):
            if self.cancel.is_set():
                return False
        return not self.cancel.is_set()

    def run(self) -> None:  # runs in the worker thread
        try:
            self._loop()
        finally:
            self.done.emit(self)

    def _loop(self) -> None:
        next_due = time.monotonic()
        while not self.cancel.is_set():
            if not self._wait(self.playing) or not self._wait(self.consumed):
                return
            if not self.playing.is_set():  # paused while the last frame was on its way to the GUI
                continue
            delay = next_due - time.monotonic()
            if delay > 0 and self.cancel.wait(delay):
                return
            next_due = max(next_due + self._period_s, time.monotonic())
            try:
                update = self._session.read()
            except SOURCE_ERRORS as exc:
                self.failed.emit(self, exc)
                return
            except Exception as exc:  # a bug in a sensor: stop and say so instead of dying silently
                traceback.print_exc()
                self.failed.emit(self, RuntimeError(f"unexpected {type(exc).__name__}: {exc}"))
                return
            if self.cancel.is_set():
                return
            if update is None:
                self.exhausted.emit(self)
                return
            self.consumed.clear()
            self.frame_ready.emit(self, update)


class FrameWorker(QObject):
    """Drives a :class:`LiveSession` from a worker thread, with play/pause and clean stop.

    Parameters
    ----------
    session:
        The model; its ``read()`` runs on the worker thread, ``publish()``, ``report_error()``
        and ``report_finished()`` in the GUI thread.
    fps:
        Frame rate to pull at; None = the sensor's ``frame_rate_hz``.

    Signals
    -------
    running_changed(bool)
        The worker started (True) or stopped (False: stopped, failed or source exhausted).
    """

    running_changed = Signal(bool)

    def __init__(self, session: LiveSession, fps: float | None = None, parent: QObject | None = None) -> None:
        super().__init__(parent)
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.session = session
        self.fps = fps
        self._thread: _FrameThread | None = None
        self._paused = False

    @property
    def is_running(self) -> bool:
        return self._thread is not None and self._thread.isRunning()

    @property
    def is_paused(self) -> bool:
        return self._paused

    def period_s(self) -> float:
        """Seconds between frames: 1 / fps, or 1 / the sensor's rate (30 Hz if it reports none)."""
        rate = self.fps or self.session.frame_rate_hz or 30.0
        return 1.0 / rate

    def start(self) -> None:
        """Start reading (no-op if running or the session has no sensor)."""
        if self.is_running or self.session.sensor is None:
            return
        thread = _FrameThread(self.session, self.period_s())
        if self._paused:
            thread.playing.clear()
        thread.frame_ready.connect(self._on_frame_ready)
        thread.failed.connect(self._on_failed)
        thread.exhausted.connect(self._on_exhausted)
        thread.done.connect(self._on_thread_done)
        self._thread = thread
        thread.start()
        self.running_changed.emit(True)

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> bool:
        """Ask the thread to stop and wait for it; True if no thread is left running."""
        thread = self._thread
        if thread is None:
            return True
        thread.cancel.set()
        stopped = thread.wait(int(timeout_s * 1000))
        if stopped:
            self._thread = None
            self.running_changed.emit(False)
        else:
            retire_thread(thread)  # kept alive past this worker until its read returns
        return stopped

    def pause(self) -> None:
        self._paused = True
        if self._thread is not None:
            self._thread.playing.clear()

    def resume(self) -> None:
        self._paused = False
        self.session.rate.reset()
        if self._thread is not None:
            self._thread.playing.set()

    # -- GUI-thread slots (queued from the worker thread) ---------------------------------
    def _current(self, thread: _FrameThread) -> bool:
        """True if ``thread`` is the live thread (not one already stopped, whose events are stale)."""
        return thread is self._thread and not thread.cancel.is_set()

    @Slot(object, object)
    def _on_frame_ready(self, thread: _FrameThread, update: FrameUpdate) -> None:
        if not self._current(thread):
            return
        try:
            self.session.publish(update)
        finally:
            thread.consumed.set()

    @Slot(object, object)
    def _on_failed(self, thread: _FrameThread, exc: BaseException) -> None:
        if self._current(thread):
            self.session.report_error(exc)

    @Slot(object)
    def _on_exhausted(self, thread: _FrameThread) -> None:
        if self._current(thread):
            self.session.report_finished()

    @Slot(object)
    def _on_thread_done(self, thread: _FrameThread) -> None:
        if self._current(thread):
            # ended by itself (error or end of source). ``done`` is emitted as run() returns:
            # wait for it to return before dropping the last reference to the QThread.
            thread.wait()
            self._thread = None
            self.running_changed.emit(False)


class _CallThread(QThread):
    """Calls ``fn()`` once in ``run()`` and reports the result or the error, tagged with itself."""

    succeeded = Signal(object, object)
    raised = Signal(object, object)

    def __init__(self, fn: Callable[[], Any], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._fn = fn

    def run(self) -> None:  # runs in the worker thread
        try:
            result = self._fn()
        except SOURCE_ERRORS as exc:
            self.raised.emit(self, exc)
        except Exception as exc:  # a bug: report it rather than leave the window waiting
            traceback.print_exc()
            self.raised.emit(self, RuntimeError(f"unexpected {type(exc).__name__}: {exc}"))
        else:
            self.succeeded.emit(self, result)


class SourceOpener(QObject):
    """Opens a source (a slow simulator set-up, seconds) off the GUI thread.

    Parameters
    ----------
    factory:
        Returns a :class:`~thermoteach_app.ui.sources.SourceSpec`; may raise a
        ``ThermoTeachError`` (or another of :data:`SOURCE_ERRORS`).

    Signals
    -------
    opened(object)
        The ``SourceSpec``, in the GUI thread.
    failed(str)
        One-line message of the error.
    """

    opened = Signal(object)
    failed = Signal(str)

    def __init__(self, factory: Callable[[], SourceSpec], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._factory = factory
        self._thread: _CallThread | None = None
        self._cancelled = False

    @property
    def is_running(self) -> bool:
        return self._thread is not None and self._thread.isRunning()

    def start(self) -> None:
        if self._thread is not None:
            raise RuntimeError("SourceOpener.start() called twice")
        thread = _CallThread(self._factory)
        thread.succeeded.connect(self._on_succeeded)
        thread.raised.connect(self._on_raised)
        self._thread = thread
        thread.start()

    def cancel(self, timeout_s: float = OPEN_TIMEOUT_S) -> bool:
        """Drop the result (a sensor opened late is closed) and wait for the thread; True if it ended."""
        self._cancelled = True
        thread = self._thread
        if thread is None:
            return True
        if not thread.wait(int(timeout_s * 1000)):
            return False
        # a result already queued for the GUI thread is closed by _on_succeeded
        return True

    @Slot(object, object)
    def _on_succeeded(self, thread: _CallThread, spec: SourceSpec) -> None:
        thread.wait()
        if self._cancelled:
            spec.sensor.close()
            return
        self.opened.emit(spec)

    @Slot(object, object)
    def _on_raised(self, thread: _CallThread, exc: BaseException) -> None:
        thread.wait()
        if not self._cancelled:
            self.failed.emit(error_message(exc))


class _TaskThread(QThread):
    """Runs ``fn(progress, cancelled)`` once; every signal carries the thread itself."""

    progressed = Signal(object, str, int, int)
    succeeded = Signal(object, object)
    raised = Signal(object, object)

    def __init__(self, fn: Callable[..., Any], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._fn = fn
        self.cancel = threading.Event()

    def run(self) -> None:  # runs in the worker thread
        def progress(stage: str, done: int, total: int | None) -> None:
            self.progressed.emit(self, stage, int(done), -1 if total is None else int(total))

        try:
            result = self._fn(progress, self.cancel.is_set)
        except Exception as exc:  # every error goes to the GUI thread (a dialog), none is lost
            if not isinstance(exc, SOURCE_ERRORS):
                traceback.print_exc()
                exc = RuntimeError(f"unexpected {type(exc).__name__}: {exc}")
            self.raised.emit(self, exc)
        else:
            self.succeeded.emit(self, result)


class TaskWorker(QObject):
    """Runs one long computation (a take's processing) off the GUI thread, with progress and Cancel.

    Parameters
    ----------
    fn:
        ``fn(progress, cancelled)``: Qt-free; calls ``progress(stage, done, total)`` and polls
        ``cancelled()`` (a core function such as
        :func:`~thermoteach_app.core.teach_processing.process_take`).

    Signals
    -------
    progressed(str, int, int)
        Stage, done, total (-1: unknown), in the GUI thread.
    succeeded(object)
        The result.
    failed(object)
        The exception (a ``ProcessingCancelled`` after :meth:`cancel`).
    """

    progressed = Signal(str, int, int)
    succeeded = Signal(object)
    failed = Signal(object)

    def __init__(self, fn: Callable[..., Any], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._fn = fn
        self._thread: _TaskThread | None = None

    @property
    def is_running(self) -> bool:
        return self._thread is not None and self._thread.isRunning()

    def start(self) -> None:
        if self._thread is not None:
            raise RuntimeError("TaskWorker.start() called twice")
        thread = _TaskThread(self._fn)
        thread.progressed.connect(self._on_progressed)
        thread.succeeded.connect(self._on_succeeded)
        thread.raised.connect(self._on_raised)
        self._thread = thread
        thread.start()

    def cancel(self) -> None:
        """Ask the computation to stop at its next check (the result is then ``failed``)."""
        if self._thread is not None:
            self._thread.cancel.set()

    def wait(self, timeout_s: float = OPEN_TIMEOUT_S) -> bool:
        """Cancel and wait for the thread (window closing); True if it ended."""
        thread = self._thread
        if thread is None:
            return True
        thread.cancel.set()
        return thread.wait(int(timeout_s * 1000))

    @Slot(object, str, int, int)
    def _on_progressed(self, thread: _TaskThread, stage: str, done: int, total: int) -> None:
        if thread is self._thread:
            self.progressed.emit(stage, done, total)

    @Slot(object, object)
    def _on_succeeded(self, thread: _TaskThread, result: Any) -> None:
        thread.wait()
        if thread is self._thread:
            self.succeeded.emit(result)

    @Slot(object, object)
    def _on_raised(self, thread: _TaskThread, exc: BaseException) -> None:
        thread.wait()
        if thread is self._thread:
            self.failed.emit(exc)


class _LiveEstimateThread(QThread):
    """Runs :meth:`LiveEstimate.process_pending` whenever a frame waits; reports each snapshot."""

    estimated = Signal(object, object)
    raised = Signal(object, object)

    def __init__(self, live: Any, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._live = live
        self.cancel = threading.Event()

    def run(self) -> None:  # runs in the worker thread
        while not self.cancel.is_set():
            if not self._live.wakeup.wait(POLL_S):
                continue
            try:
                snapshot = self._live.process_pending()
            except Exception as exc:  # the live view is advisory: report and stop, the take goes on
                traceback.print_exc()
                self.raised.emit(self, exc)
                return
            if snapshot is not None and not self.cancel.is_set():
                self.estimated.emit(self, snapshot)


class LiveEstimateWorker(QObject):
    """The live contact estimate of a take on its own thread (:class:`~thermoteach_app.core.live_estimate.LiveEstimate`).

    Also runs the live 3D view's :class:`~thermoteach_app.core.live_cloud.LiveCloud`, which
    has the same protocol (``wakeup``, ``process_pending``, ``publish``).

    The frame reader only hands frames over (:meth:`LiveEstimate.submit`); this thread
    estimates the newest one whenever it is free, so a slow estimate skips frames instead of
    slowing the recording. Each snapshot is published on the ``LiveEstimate`` in the GUI
    thread (its ``points_changed`` event).

    Signals
    -------
    failed(str)
        The live estimate raised (one line); it stops, the recording goes on.
    """

    failed = Signal(str)

    def __init__(self, live: Any, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.live = live
        self._thread: _LiveEstimateThread | None = None

    @property
    def is_running(self) -> bool:
        return self._thread is not None and self._thread.isRunning()

    def start(self) -> None:
        if self.is_running:
            return
        thread = _LiveEstimateThread(self.live)
        thread.estimated.connect(self._on_estimated)
        thread.raised.connect(self._on_raised)
        self._thread = thread
        thread.start()

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> bool:
        """Stop the thread (a frame being estimated is finished first); True if none is left running."""
        thread = self._thread
        if thread is None:
            return True
        thread.cancel.set()
        stopped = thread.wait(int(timeout_s * 1000))
        if not stopped:
            # still finishing a frame's estimate: its events are ignored from now on (it is no
            # longer ``self._thread``), and it is kept alive until it ends
            retire_thread(thread)
        self._thread = None
        return stopped

    @Slot(object, object)
    def _on_estimated(self, thread: _LiveEstimateThread, snapshot: Any) -> None:
        if thread is self._thread and not thread.cancel.is_set():
            self.live.publish(snapshot)

    @Slot(object, object)
    def _on_raised(self, thread: _LiveEstimateThread, exc: BaseException) -> None:
        if thread is self._thread:
            self.failed.emit(error_message(exc))
