"""The Calibrate step: what calibration the cell uses now, and the guided calibration wizard.

The "Current calibration" tab is a view over :class:`~thermoteach_app.core.cell_status.CellStatus`:
the calibration file, its date and age, the RMS of each camera, its other figures, or "none"
with what stands in. The "Guided calibration" tab holds the wizard
(:mod:`thermoteach_app.ui.calibration_wizard`): on the simulated cell, or on the real sensor
head when the device configuration names one (the live view then releases the cameras, and
the wizard connects them off the GUI thread); a saved result becomes the current calibration.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFormLayout, QFrame, QLabel, QPushButton, QTabWidget, QVBoxLayout, QWidget

from thermoteach_app.core.cell_status import CellStatus
from thermoteach_app.ui.binding import bind

WIZARD_NOTE = (
    "Calibrate step by step in the <b>Guided calibration</b> tab (on the simulated cell, or on the "
    "real sensor head of the device configuration), or with "
    "<code>thermoteach calibrate</code>, and start the app with <code>--calibration FILE</code> or a "
    "device configuration that names the file."
)
GUIDED_NOTE = (
    "The guided calibration with the copper-plastic chessboard: heating check, RGB and thermal "
    "intrinsics, extrinsics to the 3D sensor, robot registration and results. It runs on the "
    "simulated cell (move the board with the keys, the mouse or to the suggested pose), or on the "
    "real sensor head when the device configuration names one (the live view stops while the "
    "wizard uses the cameras: open the source again when done). With a real UR in "
    "Settings > Robot, the robot registration connects to it: freedrive, then Capture TCP. The "
    "session is saved as you go; starting again resumes it."
)
#: Folder of the guided calibration session under the sessions root.
CALIBRATION_SESSION = "calibration-session"


def pose_view_factory():  # noqa: ANN201 - a callable or None
    """The wizard's 3D view of the board poses, or None where it cannot run (no OpenGL: offscreen Qt)."""
    from thermoteach_app.ui.gl_views import opengl_view

    return opengl_view("thermoteach_app.ui.calibration_wizard.pose_view", "PoseView3D")


def touch_probe():  # noqa: ANN201 - (probe or None, tcp or None)
    """The robot registration's probe from Settings > Robot, and the tool's TCP there.

    A real UR (``ur-rtde`` with an address) becomes a
    :class:`~thermoteach_app.core.calibration.touch_probe.RobotTouchProbe`, not connected
    until the technician presses Connect; otherwise None: the simulated cell's UR.
    """
    from thermoteach_app.ui.settings import load_robot_settings

    robot = load_robot_settings()
    if robot.backend != "ur-rtde" or not robot.host:
        return None, robot.tcp
    from thermoteach_app.core.calibration.touch_probe import RobotTouchProbe
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot

    return RobotTouchProbe(URRtdeRobot(robot.host, robot.limits())), robot.tcp


class CalibratePage(QWidget):
    """The loaded calibration's file, date, age and errors, or "none"."""

    def __init__(
        self,
        status: CellStatus,
        parent: QWidget | None = None,
        wizard_folder: Path | None = None,
        release_sensor: Callable[[], None] | None = None,
        calibration_source_factory: Callable[[], Any] | None = None,
        restore_sensor: Callable[[], None] | None = None,
    ) -> None:
        """The page over ``status``.

        ``release_sensor()`` stops the live view's use of the cameras (the main window's) and
        ``restore_sensor()`` opens the live view again when the head cannot be used;
        ``calibration_source_factory()`` makes the real head's calibration source (not yet
        connected) or None for the simulated cell: default from :attr:`device_config`.
        """
        super().__init__(parent)
        self.status = status
        self.wizard_folder = wizard_folder
        self.wizard_widget = None
        #: the device configuration of the source shown (set by the main window), or None
        self.device_config: Any = None
        self.release_sensor = release_sensor
        self.restore_sensor = restore_sensor
        self.calibration_source_factory = calibration_source_factory
        self._connecting: Any = None
        title = QLabel("Calibration")
        title.setObjectName("pageTitle")
        self.warning_label = QLabel("")
        self.warning_label.setObjectName("pageWarning")
        self.warning_label.setWordWrap(True)
        self.file_label = QLabel()
        self.date_label = QLabel()
        self.rms_label = QLabel()
        self.content_label = QLabel()
        self.quality_label = QLabel()
        for label in (
            self.file_label,
            self.date_label,
            self.rms_label,
            self.content_label,
            self.quality_label,
        ):
            label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
            label.setWordWrap(True)
        form = QFormLayout()
        form.addRow("File", self.file_label)
        form.addRow("Date", self.date_label)
        form.addRow("RMS per camera", self.rms_label)
        form.addRow("Holds", self.content_label)
        form.addRow("Other figures", self.quality_label)
        box = QFrame()
        box.setObjectName("pageBox")
        box.setLayout(form)
        note = QLabel(WIZARD_NOTE)
        note.setObjectName("pageNote")
        note.setWordWrap(True)
        current = QWidget()
        layout = QVBoxLayout(current)
        layout.setContentsMargins(24, 16, 24, 16)
        layout.addWidget(title)
        layout.addWidget(self.warning_label)
        layout.addWidget(box)
        layout.addWidget(note)
        layout.addStretch(1)
        self.guided = QWidget()
        self.guided_layout = QVBoxLayout(self.guided)
        guided_note = QLabel(GUIDED_NOTE)
        guided_note.setObjectName("pageNote")
        guided_note.setWordWrap(True)
        self.start_button = QPushButton()
        self.start_button.clicked.connect(self.start_wizard)
        self.start_label = QLabel()
        self.start_label.setWordWrap(True)
        self.guided_layout.addWidget(guided_note)
        self.guided_layout.addWidget(self.start_button)
        self.guided_layout.addWidget(self.start_label)
        self.guided_layout.addStretch(1)
        self.tabs = QTabWidget()
        self.tabs.addTab(current, "Current calibration")
        self.tabs.addTab(self.guided, "Guided calibration")
        outer = QVBoxLayout(self)
        outer.setContentsMargins(0, 0, 0, 0)
        outer.addWidget(self.tabs)
        bind(self, status.changed, self.refresh)
        self.refresh()
        self.set_device_config(None)

    def set_device_config(self, config: Any) -> None:
        """The device configuration of the source now shown (None: not a configured source)."""
        self.device_config = config
        real = config is not None and config.sensor.backend == "realsense-thermal"
        self.start_button.setText(
            "Start or resume the guided calibration ("
            + ("real sensor head" if real or self.calibration_source_factory else "simulated cell")
            + ")"
        )

    def _calibration_source(self) -> Any:
        if self.calibration_source_factory is not None:
            return self.calibration_source_factory()
        if self.device_config is None:
            return None
        from thermoteach_app.core.devices import open_calibration_source

        return open_calibration_source(self.device_config)

    def refresh(self) -> None:
        cal = self.status.calibration
        warning = self.status.calibration_warning()
        self.warning_label.setText("\N{WARNING SIGN} " + warning if warning else "")
        self.warning_label.setVisible(warning is not None)
        if cal.file is None:
            self.file_label.setText("none" + (f": {cal.note}" if cal.note else ""))
        else:
            self.file_label.setText(str(cal.file))
        age = cal.age_days()
        self.date_label.setText(
            "–" if cal.date is None else cal.date + ("" if age is None else f"  ({age:.0f} days ago)")
        )
        self.rms_label.setText(
            ", ".join(f"{k} {v:.3f} px" for k, v in cal.rms_px.items()) if cal.rms_px else "–"
        )
        held = list(cal.cameras) + list(cal.transforms)
        self.content_label.setText(", ".join(held) if held else "–")
        self.quality_label.setText(
            ", ".join(f"{k} {v:.3g}" for k, v in cal.quality.items()) if cal.quality else "–"
        )

    def session_folder(self) -> Path:
        """Where the guided calibration's session is saved (and resumed from)."""
        if self.wizard_folder is not None:
            return self.wizard_folder
        from thermoteach_app.ui import settings as app_settings

        root = self.status.sessions_root or app_settings.default_sessions_root()
        return Path(root) / CALIBRATION_SESSION

    def start_wizard(self):
        """Open the wizard (resuming a saved session); returns the widget.

        None while the real head connects (the widget follows when it has) or when it failed.
        """
        if self.wizard_widget is not None or self._connecting is not None:
            return self.wizard_widget
        try:
            source = self._calibration_source()
        except (ValueError, OSError) as exc:
            self._failed(exc)
            return None
        if source is None:
            from thermoteach_app.ui.calibration_wizard import simulated_wizard

            wizard, cell = simulated_wizard(self.session_folder())
            return self._show_wizard(wizard, cell, None)
        if self.release_sensor is not None:
            self.release_sensor()  # the live view lets go of the cameras
        self.start_button.setEnabled(False)
        self.start_label.setText(f"connecting to the {source.description}\N{HORIZONTAL ELLIPSIS}")
        from thermoteach_app.ui.workers import TaskWorker

        job = TaskWorker(lambda progress, cancelled: source.connect())
        self._connecting = job
        job.succeeded.connect(lambda _r: self._connected(job, source))
        job.failed.connect(lambda exc: self._connect_failed(job, exc))
        job.start()
        return None

    def _connected(self, job: Any, source: Any) -> None:
        job.wait()
        self._connecting = None
        from thermoteach_app.ui.calibration_wizard import real_wizard

        try:
            wizard = real_wizard(self.session_folder(), source)
        except (ValueError, OSError) as exc:
            source.close()
            self._failed(exc, released=True)
            return
        self._show_wizard(wizard, None, source)

    def _connect_failed(self, job: Any, exc: BaseException) -> None:
        job.wait()
        self._connecting = None
        self._failed(exc, released=True)

    def _failed(self, exc: BaseException, released: bool = False) -> None:
        """The real head could not be used: a dialog and the button again.

        ``released``: the live view had let go of the cameras, and gets them back.
        """
        from PySide6.QtWidgets import QMessageBox

        self.start_button.setEnabled(True)
        self.start_label.setText(f"not started: {exc}")
        if released and self.restore_sensor is not None:
            self.restore_sensor()
        box = QMessageBox(QMessageBox.Icon.Warning, "Guided calibration not started", str(exc), parent=self)
        box.setObjectName("wizardSourceError")
        box.open()
        self._error_box = box

    def _show_wizard(self, wizard: Any, cell: Any, source: Any):
        from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget

        probe, tcp = touch_probe()
        self.wizard_widget = CalibrationWizardWidget(
            wizard,
            cell,
            self.status,
            pose_view_factory=pose_view_factory(),
            probe=probe,
            stated_tcp=tcp,
            source=source,
        )
        self.start_button.hide()
        self.start_label.hide()
        self.guided_layout.insertWidget(1, self.wizard_widget, 1)
        self.tabs.setCurrentWidget(self.guided)
        self.wizard_widget.setFocus()
        return self.wizard_widget
