"""Autosave of the path under edit on a worker thread, coalesced: the window never waits for the disk.

Writing ``robot_path.json`` takes 50-100 ms (JSON of every waypoint, an fsync, a rename); an
arrow key held down edits 30 times a second. :class:`AutosaveWorker` saves the newest path
after each edit through a :class:`~thermoteach_app.ui.workers.TaskWorker`; edits made while a
save runs are saved together when it ends (only the latest path is written). Each save is the
core's atomic save (:meth:`PathEditSession.save`): a failed one keeps the previous file.
:meth:`flush` waits for the running save and writes what is still unsaved (the window closes).
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import QObject, Signal

from thermoteach_app.core.path_edit import PathEditSession
from thermoteach_app.ui.binding import unbind
from thermoteach_app.ui.workers import TaskWorker


class AutosaveWorker(QObject):
    """Saves ``edit``'s path after every change, one save at a time.

    Signals
    -------
    saved(object)
        A save ended: None, or why it failed (the previous file is kept).
    """

    saved = Signal(object)

    def __init__(self, edit: PathEditSession, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.edit = edit
        edit.autosave = False
        self._task: TaskWorker | None = None
        self._pending = False
        self._closed = False
        edit.changed.connect(self._on_changed)

    @property
    def busy(self) -> bool:
        """A save runs or waits to run."""
        return self._task is not None or self._pending

    def _on_changed(self, path: Any, report: Any) -> None:
        if self._closed:
            return
        if self._task is not None:
            self._pending = True
            return
        self._start()

    def _start(self) -> None:
        self._pending = False
        path = self.edit.path
        task = TaskWorker(lambda progress, cancelled: self.edit.save(path), self)
        task.succeeded.connect(lambda problem: self._done(task, problem))
        task.failed.connect(lambda exc: self._done(task, str(exc)))
        self._task = task
        task.start()

    def _done(self, task: TaskWorker, problem: Any) -> None:
        if task is not self._task:
            return
        self._task = None
        self.saved.emit(problem)
        if self._pending and not self._closed:
            self._start()

    def flush(self) -> None:
        """Wait for the running save, then save synchronously what is still unsaved; stop listening."""
        self._closed = True
        unbind(self.edit.changed, self._on_changed)
        task, self._task = self._task, None
        if task is not None:
            task.wait()
        if self._pending or self.edit.dirty:
            self._pending = False
            self.edit.save()
