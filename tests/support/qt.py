"""Qt test helpers: QImage -> numpy, and a guard against QThreads / QTimers left running.

The guard follows napari's ``dangling_qthreads`` / ``dangling_qtimers`` fixtures: it wraps
``QThread.start`` and ``QTimer.start`` to remember every object started during a test, and
after the test lists those still running.
"""

from __future__ import annotations

import traceback
import weakref

import numpy as np
from PySide6.QtCore import QThread, QTimer
from PySide6.QtGui import QImage


def qimage_to_array(image: QImage) -> np.ndarray:
    """(H, W, 3) uint8 RGB copy of a QImage (any format)."""
    rgb = image.convertToFormat(QImage.Format.Format_RGB888)
    h, w, stride = rgb.height(), rgb.width(), rgb.bytesPerLine()
    buf = np.frombuffer(rgb.constBits(), dtype=np.uint8, count=h * stride).reshape(h, stride)
    return buf[:, : 3 * w].reshape(h, w, 3).copy()


def _where() -> str:
    frames = [f for f in traceback.extract_stack()[:-2] if "tests/support/qt.py" not in f.filename]
    last = frames[-3:] if frames else []
    return " <- ".join(f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno}" for f in reversed(last))


class QtLeakGuard:
    """Records QThreads and QTimers started while installed; :meth:`leaks` lists those still running."""

    def __init__(self) -> None:
        self._threads: weakref.WeakKeyDictionary[QThread, str] = weakref.WeakKeyDictionary()
        self._timers: weakref.WeakKeyDictionary[QTimer, str] = weakref.WeakKeyDictionary()

    def install(self, monkeypatch) -> QtLeakGuard:
        base_thread_start, base_timer_start = QThread.start, QTimer.start
        threads, timers = self._threads, self._timers

        def thread_start(thread, *args, **kwargs):
            threads[thread] = _where()
            return base_thread_start(thread, *args, **kwargs)

        def timer_start(timer, *args, **kwargs):
            timers[timer] = _where()
            return base_timer_start(timer, *args, **kwargs)

        monkeypatch.setattr(QThread, "start", thread_start)
        monkeypatch.setattr(QTimer, "start", timer_start)
        return self

    def leaks(self) -> list[str]:
        found = []
        for thread, where in list(self._threads.items()):
            try:
                if thread.isRunning():
                    found.append(f"QThread {type(thread).__name__} started at {where} is still running")
            except RuntimeError:  # C++ object already deleted: not running
                continue
        for timer, where in list(self._timers.items()):
            try:
                if timer.isActive():
                    found.append(f"QTimer started at {where} is still active")
            except RuntimeError:
                continue
        return found


class EventLoopProbe:
    """Measures how long the GUI thread goes without returning to its event loop.

    A 10 ms timer ticks in the GUI thread; between two ticks the probe records the wall-clock
    gap and the GUI thread's own CPU time (``time.thread_time``). Work done on the GUI thread
    shows in both; a loaded machine's scheduler, or worker threads holding the GIL, stretch the
    wall gap but not the GUI thread's CPU time. So :attr:`worst_cpu` is the behaviour to
    assert (the work must be off the GUI thread), :attr:`worst` the figure to report.
    ``mark(name)`` labels the phase that follows.
    """

    def __init__(self, interval_ms: int = 10) -> None:
        import time

        self._clock = time.monotonic
        self._cpu = time.thread_time
        self._timer = QTimer()
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self._tick)
        self._last: tuple[float, float] | None = None
        self._phase = "start"
        #: (wall gap s, GUI-thread CPU s, phase) between consecutive ticks
        self.gaps: list[tuple[float, float, str]] = []

    def _tick(self) -> None:
        now = (self._clock(), self._cpu())
        if self._last is not None:
            self.gaps.append((now[0] - self._last[0], now[1] - self._last[1], self._phase))
        self._last = now

    def mark(self, phase: str) -> None:
        self._phase = phase

    def start(self) -> EventLoopProbe:
        self._last = None
        self._timer.start()
        return self

    def stop(self) -> None:
        self._timer.stop()

    @property
    def worst(self) -> tuple[float, str]:
        """The longest wall-clock gap (s) and its phase."""
        g = max(self.gaps, default=(0.0, 0.0, self._phase))
        return g[0], g[2]

    @property
    def worst_cpu(self) -> tuple[float, str]:
        """The most GUI-thread CPU time (s) spent between two ticks, and its phase."""
        g = max(self.gaps, key=lambda x: x[1], default=(0.0, 0.0, self._phase))
        return g[1], g[2]
