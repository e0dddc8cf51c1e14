"""The operator's main window: the three live sensor panes, playback actions and a status bar.

The window is a view over a :class:`~thermoteach_app.core.session.LiveSession`: it listens to
the session's events, and its actions (play/pause, restart, open a recording) call the session
and the :class:`~thermoteach_app.ui.workers.FrameWorker` that feeds it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence, QShowEvent
from PySide6.QtWidgets import QFileDialog, QLabel, QMainWindow, QMessageBox, QStyle, QWidget

from thermoteach_app import __version__
from thermoteach_app.core.frames import Frame, FrameTruth
from thermoteach_app.core.session import LiveSession
from thermoteach_app.errors import ThermoTeachError
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.sensor_view import SensorViewsWidget
from thermoteach_app.ui.sources import SourceSpec, open_recording
from thermoteach_app.ui.workers import FrameWorker, SourceOpener

WINDOW_TITLE = "ThermoTeach"


class MainWindow(QMainWindow):
    """The live view of the teaching cell.

    Parameters
    ----------
    session:
        The model shown; the window does not close its sensor (its owner does).
    parent:
        Qt parent.
    fps:
        Frame rate the worker pulls at; None = the sensor's own rate.
    recording_opener:
        Opens a recording folder for File > Open recording... (default
        :func:`thermoteach_app.ui.sources.open_recording`); raises ``ThermoTeachError``.
    autostart:
        Start reading frames when the window is first shown.
    show_dialogs:
        Show errors in modal dialogs (False for headless runs: errors go to the status bar and
        ``last_error`` only).

    Signals
    -------
    source_opened(bool)
        An :meth:`open_source` finished: True with the new source installed, False on error.
    """

    source_opened = Signal(bool)

    def __init__(
        self,
        session: LiveSession,
        parent: QWidget | None = None,
        *,
        fps: float | None = None,
        recording_opener: Callable[[Path], SourceSpec] = open_recording,
        autostart: bool = True,
        show_dialogs: bool = True,
    ) -> None:
        super().__init__(parent)
        self.session = session
        self.show_dialogs = show_dialogs
        self.last_error: str | None = None
        self._opener: SourceOpener | None = None
        self._recording_opener = recording_opener
        self._autostart = autostart
        self._started = False
        self.setWindowTitle(WINDOW_TITLE)
        self.resize(1500, 540)

        self.views = SensorViewsWidget(session, self)
        self.setCentralWidget(self.views)
        self.worker = FrameWorker(session, fps=fps, parent=self)

        self._make_actions()
        self._make_menus()
        self._make_status_bar()

        bind(self, session.frame_changed, self._on_frame_changed)
        bind(self, session.source_changed, self._on_source_changed)
        bind(self, session.error, self._on_session_error)
        bind(self, session.finished, self._on_finished)
        self.worker.running_changed.connect(self._on_running_changed)
        self._on_source_changed(session.source)

    # -- construction --------------------------------------------------------------------
    def _make_actions(self) -> None:
        icon = self.style().standardIcon
        self._play_icon = icon(QStyle.StandardPixmap.SP_MediaPlay)
        self._pause_icon = icon(QStyle.StandardPixmap.SP_MediaPause)
        self.open_action = QAction(
            icon(QStyle.StandardPixmap.SP_DialogOpenButton), "&Open recording...", self
        )
        self.open_action.setShortcut(QKeySequence.StandardKey.Open)
        self.open_action.triggered.connect(self.open_recording_dialog)
        self.quit_action = QAction("&Quit", self)
        self.quit_action.setShortcut(QKeySequence.StandardKey.Quit)
        self.quit_action.triggered.connect(self.close)
        self.play_action = QAction(self._pause_icon, "&Pause", self)
        self.play_action.setCheckable(True)
        self.play_action.setChecked(True)
        self.play_action.setShortcut(QKeySequence("Space"))
        self.play_action.setToolTip("Play / pause the live view (Space)")
        self.play_action.toggled.connect(self.set_playing)
        self.restart_action = QAction(icon(QStyle.StandardPixmap.SP_MediaSkipBackward), "&Restart", self)
        self.restart_action.setShortcut(QKeySequence("Ctrl+R"))
        self.restart_action.setToolTip("Restart the source from its beginning (Ctrl+R)")
        self.restart_action.triggered.connect(self.restart)

    def _make_menus(self) -> None:
        file_menu = self.menuBar().addMenu("&File")
        file_menu.addAction(self.open_action)
        file_menu.addSeparator()
        file_menu.addAction(self.quit_action)
        play_menu = self.menuBar().addMenu("&Playback")
        play_menu.addAction(self.play_action)
        play_menu.addAction(self.restart_action)
        help_menu = self.menuBar().addMenu("&Help")
        about = help_menu.addAction("&About ThermoTeach")
        about.triggered.connect(self._show_about)
        toolbar = self.addToolBar("Playback")
        toolbar.setObjectName("playbackToolBar")
        toolbar.setMovable(False)
        toolbar.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        toolbar.addAction(self.play_action)
        toolbar.addAction(self.restart_action)
        toolbar.addSeparator()
        toolbar.addAction(self.open_action)

    def _make_status_bar(self) -> None:
        self.frame_label = QLabel("frame –")
        self.time_label = QLabel("t = – s")
        self.fps_label = QLabel("– fps")
        self.source_label = QLabel("no source")
        bar = self.statusBar()
        bar.addWidget(self.source_label, 1)
        for label in (self.frame_label, self.time_label, self.fps_label):
            bar.addPermanentWidget(label)

    # -- session events ------------------------------------------------------------------
    def _on_frame_changed(self, frame: Frame, truth: FrameTruth | None) -> None:
        self.frame_label.setText(f"frame {frame.index}")
        self.time_label.setText(f"t = {frame.time_s:.3f} s")
        self.fps_label.setText(f"{self.session.rate.rate_hz:.1f} fps")

    def _on_source_changed(self, source: str) -> None:
        self.source_label.setText(source or "no source")
        self.frame_label.setText("frame –")
        self.time_label.setText("t = – s")
        self.fps_label.setText("– fps")
        has_sensor = self.session.sensor is not None
        self.play_action.setEnabled(has_sensor)
        self.restart_action.setEnabled(self.session.can_restart)

    def _on_session_error(self, message: str) -> None:
        self.show_error("Sensor error", message)

    def _on_finished(self) -> None:
        self.statusBar().showMessage("end of source", 5000)
        self.play_action.setChecked(False)

    def _on_running_changed(self, running: bool) -> None:
        self._show_play_state(self.play_action.isChecked())

    def _show_play_state(self, playing: bool) -> None:
        self.play_action.setText("&Pause" if playing else "&Play")
        self.play_action.setIcon(self._pause_icon if playing else self._play_icon)

    # -- actions -------------------------------------------------------------------------
    def start(self) -> None:
        """Start reading frames (the worker) unless paused."""
        self._started = True
        if self.play_action.isChecked():
            self.worker.start()

    def set_playing(self, playing: bool) -> None:
        """Play (True) or pause (False) the live view."""
        self._show_play_state(playing)
        if playing:
            self.worker.resume()
            if self._started:
                self.worker.start()
        else:
            self.worker.pause()

    def restart(self) -> None:
        """Restart the source from its beginning; an error is shown in a dialog."""
        self.worker.stop()
        try:
            self.session.restart()
        except ThermoTeachError as exc:
            self.show_error("Cannot restart", str(exc))
        if not self.play_action.isChecked():
            self.play_action.setChecked(True)
        else:
            self.start()

    def open_source(self, factory: Callable[[], SourceSpec], description: str) -> None:
        """Open a source off the GUI thread (the simulator takes seconds), then show it.

        ``factory`` runs on a worker thread and must not touch Qt; on success the session
        switches to the new source and plays, on error a dialog shows the message. Either way
        ``source_opened`` is emitted.
        """
        self.worker.stop()
        self._cancel_opener()
        self.session.set_sensor(None)
        self.source_label.setText(f"opening {description}\N{HORIZONTAL ELLIPSIS}")
        opener = SourceOpener(factory, self)
        opener.opened.connect(self._on_source_opened)
        opener.failed.connect(self._on_open_failed)
        self._opener = opener
        opener.start()

    @property
    def is_opening(self) -> bool:
        return self._opener is not None

    def _on_source_opened(self, spec: SourceSpec) -> None:
        self._opener = None
        self.session.set_sensor(spec.sensor, source=spec.description, reopen=spec.reopen)
        if not self.play_action.isChecked():
            self.play_action.setChecked(True)
        else:
            self.start()
        self.source_opened.emit(True)

    def _on_open_failed(self, message: str) -> None:
        self._opener = None
        self.source_label.setText("no source")
        self.show_error("Cannot open the source", message)
        self.source_opened.emit(False)

    def _cancel_opener(self) -> None:
        opener, self._opener = self._opener, None
        if opener is not None:
            opener.cancel()

    def open_recording_dialog(self) -> None:
        """Ask for a recording folder and open it."""
        folder = QFileDialog.getExistingDirectory(self, "Open recording", str(Path.cwd()))
        if folder:
            self.open_recording(Path(folder))

    def open_recording(self, path: str | Path) -> bool:
        """Replace the source by the recording at ``path``; on error show a dialog and keep the old one."""
        try:
            spec = self._recording_opener(Path(path))
        except ThermoTeachError as exc:
            self.show_error("Cannot open recording", str(exc))
            return False
        self.worker.stop()
        self.session.set_sensor(spec.sensor, source=spec.description, reopen=spec.reopen)
        if not self.play_action.isChecked():
            self.play_action.setChecked(True)
        else:
            self.start()
        return True

    def show_error(self, title: str, message: str) -> None:
        """Show a one-line error to the operator (a modal dialog, unless ``show_dialogs`` is off)."""
        self.last_error = message
        self.statusBar().showMessage(message, 10000)
        if self.show_dialogs:
            QMessageBox.critical(self, title, message)

    def _show_about(self) -> None:
        QMessageBox.about(
            self,
            "About ThermoTeach",
            f"ThermoTeach {__version__}\nTeach a robot a path by sliding a finger over a workpiece.",
        )

    # -- Qt events -----------------------------------------------------------------------
    def showEvent(self, event: QShowEvent) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        if self._autostart and not self._started:
            self.start()

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 - Qt override
        self._cancel_opener()
        self.worker.stop()
        self._disconnect_session()
        super().closeEvent(event)

    def _disconnect_session(self) -> None:
        s = self.session
        for signal, slot in (
            (s.frame_changed, self._on_frame_changed),
            (s.source_changed, self._on_source_changed),
            (s.error, self._on_session_error),
            (s.finished, self._on_finished),
        ):
            unbind(signal, slot)
        self.views.disconnect_session()
