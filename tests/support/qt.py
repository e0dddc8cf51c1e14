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
