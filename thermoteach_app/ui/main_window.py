"""The operator's main window, organised by the teaching round: Calibrate, Teach, Edit, Run.

The window is a view over Qt-free models: the :class:`~thermoteach_app.core.session.LiveSession`
(the source, its frames, the recording being written), the
:class:`~thermoteach_app.core.cell_status.CellStatus` (the status strip), the
:class:`~thermoteach_app.core.thermal_display.ThermalDisplay` (the thermal range), the current
:class:`~thermoteach_app.core.teach_session.TeachSession` (the session folder) and the
:class:`~thermoteach_app.core.teach_processing.EditModel` (the take shown in Edit and Run).
Its actions call those models and the workers of :mod:`thermoteach_app.ui.workers`; every
long computation runs there, never in the GUI thread.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings, Qt, Signal
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence, QShowEvent
from PySide6.QtWidgets import (
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QStyle,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app import __version__
from thermoteach_app.core.cell_status import CellStatus, calibration_info
from thermoteach_app.core.estimator.reasons import trace_fallback_note
from thermoteach_app.core.frames import Frame, FrameTruth
from thermoteach_app.core.path_edit import PathEditSession, with_robot
from thermoteach_app.core.session import LiveSession, error_message
from thermoteach_app.core.teach_processing import (
    EditModel,
    ProcessingCancelled,
    ProcessingConfig,
    TakeResult,
    live_segmentation,
    process_take,
    restore_take,
)
from thermoteach_app.core.teach_session import TeachSession
from thermoteach_app.core.thermal_display import ThermalDisplay, ThermalRange
from thermoteach_app.errors import ThermoTeachError
from thermoteach_app.ui import settings as app_settings
from thermoteach_app.ui.autosave import AutosaveWorker
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.calibrate_page import CalibratePage
from thermoteach_app.ui.edit_page import EditPage
from thermoteach_app.ui.robot_dialogs import ExportDialog, RobotSettingsDialog
from thermoteach_app.ui.run_page import RunPage
from thermoteach_app.ui.sources import (
    DRAWN_STROKE,
    RECORDING,
    SIMULATED,
    SourceSpec,
    drawing_key,
    map_drawing,
    open_recording,
    open_simulated_take,
)
from thermoteach_app.ui.status_strip import StatusStripWidget
from thermoteach_app.ui.teach_page import DEFAULT_PRESSURE, DEFAULT_SPEED_MM_S, DRAW_HINT, TeachPage
from thermoteach_app.ui.workers import (
    FrameWorker,
    LiveEstimateWorker,
    SourceOpener,
    TaskWorker,
    wait_retired_threads,
)

WINDOW_TITLE = "ThermoTeach"
RECORD_KEY = "F5"
#: The steps of the round, in tab order.
STEPS = ("Calibrate", "Teach", "Edit", "Run")
#: What stands in for a calibration file, per kind of source.
NO_CALIBRATION_NOTE = {
    SIMULATED: "the simulated cell uses its exact rig",
    RECORDING: "the rig stored in the recording is used",
}


class MainWindow(QMainWindow):
    """The teaching round in one window.

    Parameters
    ----------
    session:
        The live model shown; the window does not close its sensor (its owner does).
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
    status:
        The cell's status (calibration, robot); a default one (no calibration, simulated UR5e).
    sessions_root:
        Where new teaching sessions are created; default: the settings' choice, else
        ``<AppDataLocation>/sessions``.
    processing:
        How a take is processed (estimator method, segmentation, robot model).
    view_factory:
        Builds the Edit step's 3D view (``factory(edit_model, parent)``); None: no 3D view.
    cloud_view_factory:
        Builds the Teach step's live 3D view (``factory(thermal_display)``, a
        :class:`~thermoteach_app.ui.cloud_view.LiveCloudView`); None: no live 3D view.

    Signals
    -------
    source_opened(bool)
        An :meth:`open_source` finished: True with the new source installed, False on error.
    take_processed(object)
        A take's processing ended: the :class:`TakeResult`, or None (failed or cancelled).
    """

    source_opened = Signal(bool)
    take_processed = Signal(object)

    def __init__(
        self,
        session: LiveSession,
        parent: QWidget | None = None,
        *,
        fps: float | None = None,
        recording_opener: Callable[[Path], SourceSpec] = open_recording,
        autostart: bool = True,
        show_dialogs: bool = True,
        status: CellStatus | None = None,
        sessions_root: Path | None = None,
        processing: ProcessingConfig | None = None,
        view_factory: Callable[..., QWidget] | None = None,
        cloud_view_factory: Callable[..., QWidget] | None = None,
    ) -> None:
        super().__init__(parent)
        self.session = session
        self.show_dialogs = show_dialogs
        self.last_error: str | None = None
        self.settings = QSettings()
        self._opener: SourceOpener | None = None
        self._recording_opener = recording_opener
        self._autostart = autostart
        self._started = False
        self._spec: SourceSpec | None = None
        #: the source the guided calibration released (reopened if the wizard cannot start)
        self._released: SourceSpec | None = None
        self._preview: tuple[Callable[[], SourceSpec], str] | None = None
        self._take_pending = False
        self._task: TaskWorker | None = None
        self._live_worker: LiveEstimateWorker | None = None
        #: The live 3D view's cloud (a core LiveCloud) and the worker that fuses its frames.
        self._cloud: Any = None
        self._cloud_worker: LiveEstimateWorker | None = None
        self._live_rig = None
        #: The accepted drawn stroke (a core DrawnStroke) and the drawing key of the cell it was drawn on.
        self._drawn = None
        self._drawn_key: Any = None
        self.processing = processing or ProcessingConfig()
        self.teach_session: TeachSession | None = None
        self.edit_model = EditModel()
        #: The take's robot path under edit (None before a take), and its autosave.
        self.path_edit: PathEditSession | None = None
        self.autosaver: AutosaveWorker | None = None
        self.status_model = status or CellStatus()
        if self.status_model.sessions_root is None or sessions_root is not None:
            self.status_model.sessions_root = sessions_root or app_settings.sessions_root(self.settings)
        self.status_model.max_calibration_age_days = app_settings.max_calibration_age_days(self.settings)
        self.thermal_display = ThermalDisplay(app_settings.load_thermal_range(self.settings))
        self.setWindowTitle(WINDOW_TITLE)
        self.resize(1500, 820)

        self.worker = FrameWorker(session, fps=fps, parent=self)
        self._make_actions()
        self.status_strip = StatusStripWidget(self.status_model)
        self.calibrate_page = CalibratePage(
            self.status_model, release_sensor=self.release_sensor, restore_sensor=self.restore_sensor
        )
        self.cloud_view = cloud_view_factory(self.thermal_display) if cloud_view_factory else None
        if self.cloud_view is not None:
            self.cloud_view.on_mode_changed = self._on_cloud_mode_changed
            self.cloud_view.on_stroke_drawn = self._on_stroke_drawn_3d
        self.teach_page = TeachPage(
            session, self.thermal_display, self.status_model, self.record_action, cloud_view=self.cloud_view
        )
        self.views = self.teach_page.views
        self.controls = self.teach_page.controls
        self.edit_page = EditPage(self.edit_model, view_factory=view_factory)
        self.run_page = RunPage(self.edit_model, self.status_model, view_factory=view_factory)
        self.run_page.show_dialogs = show_dialogs
        self.run_page.running_changed.connect(self._on_run_running)
        self.run_page.settings_button.clicked.connect(self.open_robot_settings)
        self.edit_page.export_requested.connect(self.open_export_dialog)
        self.export_dialog: ExportDialog | None = None
        self._apply_robot_settings(self._initial_robot_settings())
        self.tabs = QTabWidget()
        self.tabs.setObjectName("roundTabs")
        for i, (name, page) in enumerate(
            zip(STEPS, (self.calibrate_page, self.teach_page, self.edit_page, self.run_page), strict=True)
        ):
            self.tabs.addTab(page, f"{i + 1}  {name}")
        self.tabs.setCurrentWidget(self.teach_page)
        self.tabs.currentChanged.connect(self._sync_live_cloud_feed)
        central = QWidget()
        layout = QVBoxLayout(central)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        layout.addWidget(self.status_strip)
        layout.addWidget(self.tabs, 1)
        self.setCentralWidget(central)
        self._make_menus()
        self._make_status_bar()
        self._load_teach_settings()

        bind(self, session.frame_changed, self._on_frame_changed)
        bind(self, session.source_changed, self._on_source_changed)
        bind(self, session.error, self._on_session_error)
        bind(self, session.finished, self._on_finished)
        bind(self, session.recording_changed, self._on_recording_changed)
        bind(self, self.thermal_display.changed, self._on_thermal_range_changed)
        self.controls.cancel_requested.connect(self.cancel_processing)
        self.controls.stroke_box.currentIndexChanged.connect(self._save_teach_settings)
        self.controls.stroke_box.currentIndexChanged.connect(self._sync_drawing_overlay)
        self.controls.clear_drawing_button.clicked.connect(self.clear_drawing)
        self.views.rgb_view.image_view.stroke_drawn.connect(self._on_stroke_drawn)
        self.controls.speed_box.valueChanged.connect(self._save_teach_settings)
        self.controls.pressure_box.valueChanged.connect(self._save_teach_settings)
        self.worker.running_changed.connect(self._on_running_changed)
        self.session.analyse_object = self.thermal_display.mode == "object"
        self._on_source_changed(session.source)

    # -- construction --------------------------------------------------------------------
    def _make_actions(self) -> None:
        icon = self.style().standardIcon
        self._play_icon = icon(QStyle.StandardPixmap.SP_MediaPlay)
        self._pause_icon = icon(QStyle.StandardPixmap.SP_MediaPause)
        self.open_action = QAction(
            icon(QStyle.StandardPixmap.SP_DialogOpenButton), "Open &recording...", self
        )
        self.open_action.setShortcut(QKeySequence("Ctrl+Shift+O"))
        self.open_action.triggered.connect(self.open_recording_dialog)
        self.open_session_action = QAction(
            icon(QStyle.StandardPixmap.SP_DirOpenIcon), "&Open session...", self
        )
        self.open_session_action.setShortcut(QKeySequence.StandardKey.Open)
        self.open_session_action.triggered.connect(self.open_session_dialog)
        self.sessions_root_action = QAction("Sessions &folder...", self)
        self.sessions_root_action.triggered.connect(self.choose_sessions_root)
        self.reset_settings_action = QAction("Reset settings to defaults", self)
        self.reset_settings_action.triggered.connect(self.reset_settings)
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
        self.record_action = QAction("Record", self)
        self.record_action.setShortcut(QKeySequence(RECORD_KEY))
        self.record_action.setShortcutContext(Qt.ShortcutContext.ApplicationShortcut)
        self.record_action.setToolTip(f"Record a teaching stroke into a new session / stop ({RECORD_KEY})")
        self.record_action.triggered.connect(self.toggle_recording)
        self.addAction(self.record_action)
        self.robot_settings_action = QAction("&Robot…", self)
        self.robot_settings_action.setToolTip("Robot model, controller address, TCP and speeds")
        self.robot_settings_action.triggered.connect(self.open_robot_settings)
        self.export_action = QAction("&Export path…", self)
        self.export_action.setShortcut(QKeySequence("Ctrl+E"))
        self.export_action.triggered.connect(self.open_export_dialog)
        # always in the toolbar; Esc stops the arm while a run is active
        self.stop_action = QAction("■ STOP robot", self)
        self.stop_action.setObjectName("stopRobotAction")
        self.stop_action.setToolTip("Stop the robot now (Esc while it runs)")
        self.stop_action.setShortcutContext(Qt.ShortcutContext.ApplicationShortcut)
        self.stop_action.triggered.connect(self.stop_robot)

    def _make_menus(self) -> None:
        file_menu = self.menuBar().addMenu("&File")
        file_menu.addAction(self.open_session_action)
        self.recent_menu = file_menu.addMenu("Recent sessions")
        self.recent_menu.aboutToShow.connect(self._fill_recent_menu)
        file_menu.addAction(self.open_action)
        file_menu.addAction(self.export_action)
        file_menu.addSeparator()
        file_menu.addAction(self.sessions_root_action)
        file_menu.addAction(self.reset_settings_action)
        file_menu.addSeparator()
        file_menu.addAction(self.quit_action)
        teach_menu = self.menuBar().addMenu("&Teach")
        teach_menu.addAction(self.record_action)
        settings_menu = self.menuBar().addMenu("&Settings")
        settings_menu.addAction(self.robot_settings_action)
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
        toolbar.addAction(self.open_session_action)
        toolbar.addAction(self.open_action)
        toolbar.addSeparator()
        toolbar.addAction(self.stop_action)
        stop_button = toolbar.widgetForAction(self.stop_action)
        if stop_button is not None:
            stop_button.setObjectName("stopRobotButton")
            stop_button.setStyleSheet(
                "color: white; background: #c62828; font-weight: bold; padding: 2px 10px;"
            )

    def _make_status_bar(self) -> None:
        self.frame_label = QLabel("frame –")
        self.time_label = QLabel("t = – s")
        self.fps_label = QLabel("– fps")
        self.source_label = QLabel("no source")
        bar = self.statusBar()
        bar.addWidget(self.source_label, 1)
        for label in (self.frame_label, self.time_label, self.fps_label):
            bar.addPermanentWidget(label)

    def _load_teach_settings(self) -> None:
        c = self.controls
        stroke = str(self.settings.value(app_settings.TEACH_STROKE, "line"))
        index = c.stroke_box.findData(stroke)
        c.stroke_box.setCurrentIndex(max(index, 0))
        try:
            c.speed_box.setValue(float(self.settings.value(app_settings.TEACH_SPEED, c.speed_box.value())))
            c.pressure_box.setValue(
                float(self.settings.value(app_settings.TEACH_PRESSURE, c.pressure_box.value()))
            )
        except (TypeError, ValueError):
            pass

    def _save_teach_settings(self, *_: Any) -> None:
        if self.controls.stroke != DRAWN_STROKE:  # a drawing belongs to this run of the app
            self.settings.setValue(app_settings.TEACH_STROKE, self.controls.stroke)
        self.settings.setValue(app_settings.TEACH_SPEED, self.controls.speed_box.value())
        self.settings.setValue(app_settings.TEACH_PRESSURE, self.controls.pressure_box.value())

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
        self._update_record_action()

    def _on_session_error(self, message: str) -> None:
        self.show_error("Sensor error", message)
        if self.session.is_recording:
            # the source failed while recording: what was written is complete; process it
            self.stop_recording()
        elif self._take_pending and not self.is_opening:
            # writing a frame failed (disk full): the recording stopped itself with its complete frames
            self._stop_live_estimate()
            self._take_pending = False
            self._after_recording()

    def _on_finished(self) -> None:
        if self.session.is_recording:
            self.stop_recording()
            return
        self.statusBar().showMessage("end of source", 5000)
        self.play_action.setChecked(False)

    def _on_running_changed(self, running: bool) -> None:
        self._show_play_state(self.play_action.isChecked())

    def _on_recording_changed(self, recording: bool) -> None:
        if not recording:
            self._stop_live_estimate()
        self._update_record_action()

    def _on_thermal_range_changed(self, setting: ThermalRange) -> None:
        app_settings.save_thermal_range(setting, self.settings)
        self.session.analyse_object = setting.mode == "object"

    def _show_play_state(self, playing: bool) -> None:
        self.play_action.setText("&Pause" if playing else "&Play")
        self.play_action.setIcon(self._pause_icon if playing else self._play_icon)

    def _update_record_action(self) -> None:
        recording = self.session.is_recording or self._take_pending
        busy = self.is_processing or (self.is_opening and not self._take_pending)
        self.record_action.setText("Stop" if recording else "Record")
        self.record_action.setEnabled(recording or (self.session.sensor is not None and not busy))
        kind = self._spec.kind if self._spec is not None else ""
        self.controls.set_simulated(
            kind == SIMULATED and self._spec is not None and self._spec.simulation is not None
        )
        if self.session.is_recording:
            hint = f"Recording into {self.teach_session.folder if self.teach_session else '?'}"
        elif self._take_pending:
            hint = "Preparing the simulated finger's stroke\N{HORIZONTAL ELLIPSIS}"
        elif kind == SIMULATED:
            hint = (
                "Pick a stroke (or draw one: drag over the object in the RGB pane, or press Draw "
                "in the 3D cloud), a speed and a pressure, then press Record: the simulated finger "
                "performs it, the recording stops by itself at its end."
            )
        else:
            hint = "Press Record, stroke the work object with one finger, press Stop."
        self.controls.set_hint(hint)
        can_draw = self._can_draw()
        self.views.rgb_view.image_view.set_drawing_enabled(can_draw, DRAW_HINT if can_draw else "")
        if self.cloud_view is not None:
            self.cloud_view.set_drawing_enabled(can_draw)

    # -- a stroke drawn over the RGB image (simulated cell) -------------------------------
    def _can_draw(self) -> bool:
        spec = self._spec
        return (
            spec is not None
            and spec.kind == SIMULATED
            and spec.simulation is not None
            and self.session.sensor is not None
            and not (self.session.is_recording or self._take_pending or self.is_processing or self.is_opening)
        )

    def _on_stroke_drawn(self, pixels: Any) -> None:
        """Map a drawing finished on the RGB pane onto the object (a ray cast: milliseconds, GUI thread)."""
        image = self.views.rgb_view.image_view.image()
        if image is None:
            self._sync_drawing_overlay()
            return
        self._map_drawing(pixels, (image.width(), image.height()))

    def _map_drawing(self, pixels: Any, image_size: tuple[int, int]) -> None:
        """Map drawn RGB pixels (of an image of ``image_size``) onto the object; the "Drawn" stroke."""
        if not self._can_draw() or self._spec is None:
            self._sync_drawing_overlay()
            return
        simulation = self._spec.simulation
        try:
            drawn = map_drawing(simulation, pixels, image_size)
        except ThermoTeachError as exc:
            self._sync_drawing_overlay()  # the drawing is discarded; an earlier one stays
            self.show_error("Cannot use the drawing", str(exc))
            return
        self._drawn, self._drawn_key = drawn, drawing_key(simulation)
        self.controls.set_drawn_stroke(drawn.as_config_polyline(), drawn.length_m)
        self._sync_drawing_overlay()
        self.statusBar().showMessage(
            f"drawn stroke: {1e3 * drawn.length_m:.0f} mm on the object; press Record to perform it", 8000
        )

    def _on_stroke_drawn_3d(self, points_sensor_m: Any) -> None:
        """A stroke drawn in the 3D view (object points, 3D sensor frame) becomes a drawn stroke.

        Projected into the RGB camera, it is mapped as a drawing on the RGB pane is (the same
        checks, the same stroke).
        """
        import numpy as np

        from thermoteach_app.core.live_estimate import project_to_camera

        frame, rig = self.session.frame, getattr(self.session.sensor, "rig", None)
        if frame is None or rig is None:
            return
        pixels = project_to_camera(points_sensor_m, rig, "rgb")
        pixels = pixels[np.all(np.isfinite(pixels), axis=1)]
        h, w = frame.rgb.shape[:2]
        self._map_drawing(pixels, (w, h))

    def clear_drawing(self) -> None:
        """Forget the drawn stroke (its overlay and the "Drawn" entry)."""
        self._drawn, self._drawn_key = None, None
        self.controls.set_drawn_stroke(None)
        self._sync_drawing_overlay()

    def _sync_drawing_overlay(self, *_: Any) -> None:
        """Show the drawn stroke over the RGB image and in the 3D view while it is the stroke chosen."""
        shown = self._drawn is not None and self.controls.stroke == DRAWN_STROKE
        self.views.rgb_view.image_view.set_overlay(self._drawn.pixels_rgb if shown else None)
        if self.cloud_view is not None:
            rig = getattr(self.session.sensor, "rig", None)
            in_rgb = getattr(self._drawn, "points_rgb_m", None) if shown else None
            self.cloud_view.show_drawn(
                None if in_rgb is None or rig is None else rig.T_rgb_sensor.inverse().apply(in_rgb)
            )

    # -- sources -------------------------------------------------------------------------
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
        if self.session.is_recording:
            self.stop_recording()
        self.worker.stop()
        try:
            self.session.restart()
        except ThermoTeachError as exc:
            self.show_error("Cannot restart", str(exc))
        self._play()

    def _play(self) -> None:
        if not self.play_action.isChecked():
            self.play_action.setChecked(True)
        else:
            self.start()

    def release_sensor(self) -> None:
        """Stop the live view and close its sensor (the guided calibration takes the cameras)."""
        self._released = self._spec
        self.worker.stop()
        self._cancel_opener()
        self.session.set_sensor(None)
        self.source_label.setText("no source: the guided calibration uses the cameras")

    def restore_sensor(self) -> None:
        """Open again the source :meth:`release_sensor` closed.

        For a guided calibration that could not use the cameras; nothing when none was released.
        """
        spec, self._released = self._released, None
        if spec is not None:
            self.open_source(lambda: replace(spec, sensor=spec.reopen()), spec.description)

    def open_source(
        self,
        factory: Callable[[], SourceSpec],
        description: str,
        on_opened: Callable[[SourceSpec], None] | None = None,
    ) -> None:
        """Open a source off the GUI thread (the simulator takes seconds), then show it.

        ``factory`` runs on a worker thread and must not touch Qt; on success the session
        switches to the new source, ``on_opened(spec)`` runs (before the first frame is read)
        and the view plays; on error a dialog shows the message. Either way ``source_opened``
        is emitted.
        """
        self.worker.stop()
        self._cancel_opener()
        self.session.set_sensor(None)
        self.source_label.setText(f"opening {description}\N{HORIZONTAL ELLIPSIS}")
        opener = SourceOpener(factory, self)
        opener.opened.connect(lambda spec: self._on_source_opened(spec, on_opened))
        opener.failed.connect(self._on_open_failed)
        self._opener = opener
        if on_opened is None:
            self._preview = (factory, description)
        opener.start()
        self._update_record_action()

    @property
    def is_opening(self) -> bool:
        return self._opener is not None

    def _install(self, spec: SourceSpec) -> None:
        self._spec = spec
        if (
            self._drawn is not None
            and spec.kind == SIMULATED
            and spec.simulation is not None
            and drawing_key(spec.simulation) != self._drawn_key
        ):
            self.clear_drawing()  # drawn on another object or camera placement
        self.session.set_sensor(spec.sensor, source=spec.description, reopen=spec.reopen)
        self._start_live_cloud(spec)
        status = self.status_model
        changes: dict[str, Any] = {"source_kind": spec.kind, "source": spec.description}
        if spec.calibration is not None:
            changes["calibration"] = calibration_info(spec.calibration)
        elif status.calibration.file is None:
            changes["calibration"] = calibration_info(None, note=NO_CALIBRATION_NOTE.get(spec.kind, ""))
        self.calibrate_page.set_device_config(spec.device_config)
        if spec.device_config is not None:
            from thermoteach_app.core.cell_status import robot_info

            changes["robot"] = robot_info(spec.device_config)
        status.update(**changes)
        self._update_record_action()

    def _on_source_opened(self, spec: SourceSpec, on_opened: Callable[[SourceSpec], None] | None) -> None:
        self._opener = None
        self._install(spec)
        if on_opened is not None:
            on_opened(spec)
        self._play()
        self.source_opened.emit(True)

    def _on_open_failed(self, message: str) -> None:
        self._opener = None
        self.source_label.setText("no source")
        self.status_model.update(source_kind="", source="no source")
        if self._take_pending:
            self._take_pending = False
            self.show_error("Cannot start the simulated stroke", message)
            self._restore_preview()
        else:
            self.show_error("Cannot open the source", message)
        self._update_record_action()
        self.source_opened.emit(False)

    def _cancel_opener(self) -> None:
        opener, self._opener = self._opener, None
        if opener is not None:
            opener.cancel()

    def _restore_preview(self) -> None:
        """After a simulated take: back to the looping preview the take replaced."""
        if self._preview is not None:
            factory, description = self._preview
            self.open_source(factory, description)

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
        if self.session.is_recording:
            self.stop_recording()
        self.worker.stop()
        self._preview = None
        self._install(spec)
        self._play()
        return True

    # -- teaching ------------------------------------------------------------------------
    @property
    def is_processing(self) -> bool:
        return self._task is not None

    def toggle_recording(self) -> None:
        """Record (into a new session) or, while recording, stop and process the take."""
        if self.session.is_recording or self._take_pending:
            self.stop_recording()
        else:
            self.start_recording()

    def start_recording(self) -> bool:
        """Start a take: a new session folder and its recording.

        On the simulated cell the simulated finger performs the chosen stroke at the chosen
        speed (a fresh cell, opened off the GUI thread) and the recording stops at its end;
        on any other source the frames from now on are recorded until Stop.
        """
        if self.is_processing:
            self.show_error("Cannot record", "a take is still being processed: wait for it or cancel it")
            return False
        spec = self._spec
        if spec is None or self.session.sensor is None:
            self.show_error("Cannot record", "no source is open")
            return False
        if spec.kind == SIMULATED and spec.simulation is not None:
            stroke, speed, pressure = self.controls.stroke, self.controls.speed_m_s, self.controls.pressure
            polyline = self.controls.drawn_polyline_object_m if stroke == DRAWN_STROKE else None
            if stroke == DRAWN_STROKE and polyline is None:
                self.show_error(
                    "Cannot record", "no drawn stroke: drag over the object in the RGB pane first"
                )
                return False
            simulation = spec.simulation
            self._take_pending = True
            self.open_source(
                lambda: open_simulated_take(simulation, stroke, speed, polyline, pressure),
                f"simulated {'drawn' if stroke == DRAWN_STROKE else stroke} stroke",
                on_opened=self._begin_take,
            )
            return True
        self._begin_take(spec)
        return self.session.is_recording

    def _begin_take(self, spec: SourceSpec) -> None:
        try:
            session = TeachSession.create(self.status_model.sessions_root, source=spec.description)
            writer = session.begin_recording(spec.sensor)
        except (ThermoTeachError, OSError, ValueError) as exc:
            self._take_pending = False
            self.show_error("Cannot record", error_message(exc))
            self._update_record_action()
            return
        self._set_teach_session(session)
        self._start_live_estimate(spec)
        self.session.start_recording(writer)
        self._take_pending = True  # until the recording is stopped and handed to processing

    # -- the live estimate while recording ------------------------------------------------
    def _start_live_estimate(self, spec: SourceSpec) -> None:
        """Estimate contact points on a worker thread while the take records (core ``LiveEstimate``)."""
        from thermoteach_app.core.estimator.config import EstimatorConfig
        from thermoteach_app.core.live_estimate import LiveEstimate

        self._stop_live_estimate()
        rig = getattr(spec.sensor, "rig", None)
        if rig is None:
            return
        # the rule of the processing after Stop: the simulator's labels where it has them
        segmentation = live_segmentation(self.processing.segmentation)
        live = LiveEstimate(rig, EstimatorConfig(method=self.processing.method), segmentation)
        if self._cloud is not None:
            live.on_fused = self._cloud.submit_fused  # the 3D view shows the frames it fuses
        self._live_rig = rig
        bind(self, live.points_changed, self._on_live_points)
        self._live_worker = LiveEstimateWorker(live, self)
        self._live_worker.failed.connect(
            lambda message: self.statusBar().showMessage(f"live estimate stopped: {message}", 8000)
        )
        self.views.show_contact_points(None, None)
        self.views.show_cloud_contact_points(None)
        self.controls.show_live_points(live.snapshot())
        self.session.live_estimate = live
        self._live_worker.start()

    def _stop_live_estimate(self) -> None:
        """Stop handing frames to the live estimate and stop its thread (its marks stay shown)."""
        self.session.live_estimate = None
        worker = self._live_worker
        if worker is not None:
            worker.stop()
            unbind(worker.live.points_changed, self._on_live_points)
            self._live_worker = None

    def _on_live_points(self, snapshot) -> None:  # noqa: ANN001 - a core LivePoints
        self.views.show_contact_points(snapshot.positions_sensor_m, self._live_rig)
        self.views.show_cloud_contact_points(snapshot.positions_sensor_m)
        self.controls.show_live_points(snapshot)

    # -- the live 3D view ----------------------------------------------------------------
    def _start_live_cloud(self, spec: SourceSpec) -> None:
        """Fuse and segment the source's frames for the live 3D view on a worker (core ``LiveCloud``)."""
        from thermoteach_app.core.live_cloud import LiveCloud

        self._stop_live_cloud()
        view = self.cloud_view
        if view is None:
            return
        view.show_snapshot(None)
        view.show_contact_points(None)
        rig = getattr(spec.sensor, "rig", None)
        if rig is None:
            return
        segmentation = live_segmentation(self.processing.segmentation)
        cloud = LiveCloud(rig, segmentation)
        cloud.laplacian = view.mode == "laplacian"
        bind(self, cloud.cloud_changed, self._on_live_cloud)
        self._cloud = cloud
        self._cloud_worker = LiveEstimateWorker(cloud, self)
        self._cloud_worker.failed.connect(
            lambda message: self.statusBar().showMessage(f"live 3D view stopped: {message}", 8000)
        )
        self._sync_live_cloud_feed()
        self._cloud_worker.start()

    def _sync_live_cloud_feed(self, _index: int = -1) -> None:
        """Offer the source's frames to the live 3D view only while the Teach step is shown.

        Fusing and segmenting a frame for the view costs about 75 ms of a core at the app's
        resolution (``bench/bench_live_cloud.py``), which the other steps do not need.
        """
        teach = self.tabs.currentWidget() is self.teach_page
        self.session.live_cloud = self._cloud if teach else None

    def _stop_live_cloud(self) -> None:
        self.session.live_cloud = None
        worker, self._cloud_worker = self._cloud_worker, None
        if worker is not None:
            worker.stop()
            unbind(worker.live.cloud_changed, self._on_live_cloud)
        self._cloud = None

    def _on_live_cloud(self, snapshot) -> None:  # noqa: ANN001 - a core CloudSnapshot
        if self.cloud_view is not None:
            self.cloud_view.set_object_range(self.session.object_range_c)
            self.cloud_view.show_snapshot(snapshot)

    def _on_cloud_mode_changed(self, mode: str) -> None:
        if self._cloud is not None:
            self._cloud.laplacian = mode == "laplacian"

    def stop_recording(self) -> None:
        """Stop the take's recording and process it (contact path, robot path, checks) in a worker."""
        if not self.session.is_recording:
            if self._take_pending and self.is_opening:  # Stop before the simulated take began
                self._take_pending = False
                self._cancel_opener()
                self._restore_preview()
            return
        simulated_take = self._spec is not None and self._spec.kind == SIMULATED and self._preview is not None
        if simulated_take:
            self.worker.stop()  # the take's remaining frames are not wanted
        self.session.stop_recording()
        self._stop_live_estimate()
        self._take_pending = False
        self._after_recording()

    def _after_recording(self) -> None:
        session = self.teach_session
        if session is None:
            return
        try:
            frames = len(session.open_recording())
        except ThermoTeachError as exc:
            self.show_error("The recording cannot be read", str(exc))
            self._restore_preview_if_take()
            return
        session.log(f"recording stopped: {frames} frames")
        if frames == 0:
            self.show_error("Nothing recorded", f"{session.recording_dir}: the recording has no frames")
            self._restore_preview_if_take()
            return
        self.process(session)

    def _restore_preview_if_take(self) -> None:
        if self._spec is not None and self._spec.kind == SIMULATED and self._preview is not None:
            self._restore_preview()
        self._update_record_action()

    def process(self, session: TeachSession) -> None:
        """Compute the session's contact path, robot path and checks in a worker (progress, Cancel)."""
        config = self.processing
        task = TaskWorker(
            lambda progress, cancelled: process_take(session, config, progress=progress, cancelled=cancelled),
            self,
        )
        self._run_task(task, self._on_take_processed)
        self.controls.show_progress("contact path", 0, -1)

    def _run_task(self, task: TaskWorker, on_done: Callable[[TakeResult], None]) -> None:
        task.progressed.connect(self.controls.show_progress)
        task.succeeded.connect(lambda result: self._task_done(task, result, on_done))
        task.failed.connect(lambda exc: self._task_failed(task, exc))
        self._task = task
        self._update_record_action()
        task.start()

    def cancel_processing(self) -> None:
        if self._task is not None:
            self._task.cancel()

    def _task_done(self, task: TaskWorker, result: TakeResult, on_done: Callable[[TakeResult], None]) -> None:
        if task is not self._task:
            return
        self._task = None
        self.controls.hide_progress()
        on_done(result)
        self._restore_preview_if_take()

    def _task_failed(self, task: TaskWorker, exc: BaseException) -> None:
        if task is not self._task:
            return
        self._task = None
        self.controls.hide_progress()
        session = self.teach_session
        if isinstance(exc, ProcessingCancelled):
            self.statusBar().showMessage("processing cancelled: the recording is kept in the session", 10000)
            if session is not None:
                session.log("processing cancelled")
        else:
            message = error_message(exc)
            if session is not None:
                session.log(f"error: {message}")
            self.show_error("Processing failed", message)
        self.take_processed.emit(None)
        self._restore_preview_if_take()

    def _set_take(self, result: TakeResult) -> None:
        """Show a take in Edit and Run: its path becomes the path under edit (autosaved into the session)."""
        self.edit_model.set(result)
        edit = None
        if result.robot_path is not None:
            path, robot = result.robot_path, self.robot_settings
            if robot.tcp_configured or robot.model != path.model.name:
                # the taught tool poses, solved for the arm and tool of the robot settings
                path = with_robot(path, robot.model, robot.tcp if robot.tcp_configured else None)
            edit = PathEditSession(path, session=self.teach_session)
        if self.autosaver is not None:
            self.autosaver.flush()
            self.autosaver = None
        if edit is not None:
            self.autosaver = AutosaveWorker(edit, self)
            self.autosaver.saved.connect(self._on_autosaved)
        self.path_edit = edit
        self.edit_page.set_edit(edit)
        self.run_page.set_edit(edit)

    def _on_take_processed(self, result: TakeResult) -> None:
        self._set_take(result)
        self.tabs.setCurrentWidget(self.edit_page)
        if result.problem is not None:
            self.show_error("No robot path", result.problem)
        else:
            self.statusBar().showMessage(f"take processed: {result.report.summary()}", 10000)
            if result.contact_path is not None:
                note = trace_fallback_note(result.contact_path)
                if note is not None:
                    self.show_warning("Contact path from the heat trace alone", note)
        self._add_recent(self.teach_session)
        self.take_processed.emit(result)

    def _set_teach_session(self, session: TeachSession | None) -> None:
        self.teach_session = session
        self.setWindowTitle(WINDOW_TITLE if session is None else f"{WINDOW_TITLE} \N{EM DASH} {session.name}")
        self.status_model.update(session_folder=None if session is None else session.folder)

    # -- robot, export, run ---------------------------------------------------------------
    def _initial_robot_settings(self) -> app_settings.RobotSettings:
        """The saved robot settings; without any, the robot of the device configuration (``--config``)."""
        if self.settings.contains(app_settings.ROBOT_MODEL):
            return app_settings.load_robot_settings(self.settings)
        info = self.status_model.robot
        backend = "simulated" if info.simulated else "ur-rtde"
        return app_settings.RobotSettings(
            model=info.model, backend=backend, host=info.host or "", tcp=info.tcp
        )

    def _apply_robot_settings(self, robot: app_settings.RobotSettings) -> None:
        self.robot_settings = robot
        self.status_model.update(robot=robot.info())
        self.edit_page.limits = robot.limits()
        self.edit_page.playback.invalidate()
        self.run_page.set_robot(robot)

    def set_robot_settings(self, robot: app_settings.RobotSettings) -> None:
        """Use and save new robot settings."""
        app_settings.save_robot_settings(robot, self.settings)
        self._apply_robot_settings(robot)

    def open_robot_settings(self) -> RobotSettingsDialog | None:
        """Settings > Robot (a modal dialog; returns it, shown)."""
        if self.run_page.is_running:
            self.show_error("Robot settings", "stop the run first")
            return None
        dialog = RobotSettingsDialog(self.robot_settings, self)
        dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        dialog.accepted.connect(lambda: self.set_robot_settings(dialog.robot()))
        dialog.open()
        return dialog

    def open_export_dialog(self) -> ExportDialog | None:
        """The export dialog for the path under edit (window-modal; returns it, shown)."""
        if self.path_edit is None:
            self.show_error("Nothing to export", "no robot path yet: record a stroke first")
            return None
        session = self.teach_session
        folder = session.exports_dir if session is not None else Path.cwd()
        dialog = ExportDialog(self.path_edit.path, self.robot_settings, folder, self)
        dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        dialog.accepted.connect(lambda: self._on_exported(dialog))
        dialog.finished.connect(lambda _=0: setattr(self, "export_dialog", None))
        self.export_dialog = dialog
        dialog.open()
        return dialog

    def _on_autosaved(self, problem: str | None) -> None:
        self.edit_page.message_label.setText("" if problem is None else f"\N{WARNING SIGN} {problem}")

    def _on_exported(self, dialog: ExportDialog) -> None:
        files = ", ".join(str(f) for f in dialog.written)
        if self.teach_session is not None:
            self.teach_session.log(f"exported {dialog.fmt}: {files}")
        self.statusBar().showMessage(f"exported {files}", 10000)

    def stop_robot(self) -> None:
        """Stop the robot (the Stop button, Esc while running)."""
        self.run_page.stop()

    def _on_run_running(self, running: bool) -> None:
        self.stop_action.setShortcut(QKeySequence("Esc") if running else QKeySequence())
        self.robot_settings_action.setEnabled(not running)

    # -- sessions ------------------------------------------------------------------------
    def open_session_dialog(self) -> None:
        root = self.status_model.sessions_root
        folder = QFileDialog.getExistingDirectory(self, "Open teaching session", str(root or Path.cwd()))
        if folder:
            self.open_session(Path(folder))

    def open_session(self, folder: str | Path) -> bool:
        """Open a session folder: its recording becomes the source, its paths go to Edit (rebuilt in a worker)."""
        if self.session.is_recording or self.is_processing:
            self.show_error("Cannot open a session", "stop the recording and wait for its processing first")
            return False
        try:
            session = TeachSession.open(folder)
        except ThermoTeachError as exc:
            self.show_error("Cannot open session", str(exc))
            return False
        if not session.has_recording:
            self.show_error("Cannot open session", f"{session.recording_dir}: the session has no recording")
            return False
        self._set_teach_session(session)
        for note in session.notes:
            session.log(note)
        if session.notes:
            self.statusBar().showMessage(session.notes[-1], 10000)
        self.open_recording(session.recording_dir)
        self._add_recent(session)
        task = TaskWorker(lambda progress, cancelled: restore_take(session), self)
        self._run_task(task, self._on_session_restored)
        self.controls.show_progress("session's 3D scene", 0, -1)
        return True

    def _on_session_restored(self, result: TakeResult) -> None:
        self._set_take(result)
        if result.robot_path is not None:
            self.tabs.setCurrentWidget(self.edit_page)
        self.take_processed.emit(result)

    def _add_recent(self, session: TeachSession | None) -> None:
        if session is not None:
            app_settings.add_recent_session(session.folder, self.settings)

    def _fill_recent_menu(self) -> None:
        self.recent_menu.clear()
        recent = app_settings.recent_sessions(self.settings)
        if not recent:
            self.recent_menu.addAction("(none)").setEnabled(False)
        for folder in recent:
            action = self.recent_menu.addAction(str(folder))
            action.triggered.connect(lambda _=False, f=folder: self.open_session(f))

    def choose_sessions_root(self) -> None:
        folder = QFileDialog.getExistingDirectory(
            self, "Folder for new teaching sessions", str(self.status_model.sessions_root or Path.home())
        )
        if folder:
            self.set_sessions_root(Path(folder))

    def set_sessions_root(self, folder: Path) -> None:
        """New sessions go to ``folder`` from now on (saved in the settings)."""
        self.settings.setValue(app_settings.SESSIONS_ROOT, str(folder))
        self.status_model.update(sessions_root=folder)

    def reset_settings(self) -> None:
        """Forget every saved setting (thermal range, sessions folder, recent sessions, stroke, calibration)."""
        self.settings.clear()
        self.settings.sync()
        self.thermal_display.set(ThermalRange())
        self.controls.stroke_box.setCurrentIndex(0)
        self.controls.speed_box.setValue(DEFAULT_SPEED_MM_S)
        self.controls.pressure_box.setValue(DEFAULT_PRESSURE)
        self.settings.clear()  # the controls above wrote their defaults back
        self._apply_robot_settings(app_settings.RobotSettings())
        self.status_model.update(
            sessions_root=app_settings.sessions_root(self.settings),
            max_calibration_age_days=app_settings.max_calibration_age_days(self.settings),
        )
        self.statusBar().showMessage("settings reset to their defaults", 5000)

    # -- errors, about -------------------------------------------------------------------
    def show_error(self, title: str, message: str) -> None:
        """Show a one-line error to the operator (a modal dialog, unless ``show_dialogs`` is off).

        The error also goes to the status bar and, while a teaching session is open, to its
        ``events.log``.
        """
        self.last_error = message
        self.statusBar().showMessage(message, 10000)
        if self.teach_session is not None:
            self.teach_session.log(f"{title}: {message}")
        if self.show_dialogs:
            QMessageBox.critical(self, title, message)

    def show_warning(self, title: str, message: str) -> None:
        """Show a warning the operator must read before going on (as :meth:`show_error`)."""
        self.last_warning = message
        self.statusBar().showMessage(message, 10000)
        if self.teach_session is not None:
            self.teach_session.log(f"{title}: {message}")
        if self.show_dialogs:
            QMessageBox.warning(self, title, message)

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
        self.session.stop_recording()
        self._stop_live_estimate()
        self._stop_live_cloud()
        task, self._task = self._task, None
        if task is not None:
            task.wait()
        wait_retired_threads()  # a live estimate still finishing its frame (it ends by itself)
        if self.autosaver is not None:
            self.autosaver.flush()
        self._disconnect_session()
        super().closeEvent(event)

    def _disconnect_session(self) -> None:
        s = self.session
        for signal, slot in (
            (s.frame_changed, self._on_frame_changed),
            (s.source_changed, self._on_source_changed),
            (s.error, self._on_session_error),
            (s.finished, self._on_finished),
            (s.recording_changed, self._on_recording_changed),
            (self.thermal_display.changed, self._on_thermal_range_changed),
        ):
            unbind(signal, slot)
        self.teach_page.disconnect_session()
        self.edit_page.disconnect_model()
        self.run_page.disconnect_model()
