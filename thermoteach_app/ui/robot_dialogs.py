"""Robot settings and the export dialog.

:class:`RobotSettingsDialog` edits the robot the app runs on (model, backend, address, TCP,
speeds; saved with QSettings). :class:`ExportDialog` writes the path under edit as URScript or
JSON for a chosen model, TCP, speed and program name (the sanitized name is shown before
saving); it refuses a path that fails its checks for that arm and tool and lists the failures.
The work is the core's (:func:`~thermoteach_app.core.path_edit.with_robot`,
:func:`~thermoteach_app.core.path_edit.export_path`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app.core.path_edit import EXPORT_FORMATS, export_path, with_robot
from thermoteach_app.core.robot.errors import PathCheckError
from thermoteach_app.core.robot.kinematics import UR_MODELS
from thermoteach_app.core.robot.path import RobotPath
from thermoteach_app.core.robot.urscript import DEFAULT_NAME, sanitize_program_name
from thermoteach_app.ui.settings import ROBOT_BACKENDS, RobotSettings


class TcpEditor(QWidget):
    """The TCP as x, y, z (mm) and the rotation vector rx, ry, rz (degrees); ``tcp()`` in m and rad."""

    changed = Signal()

    def __init__(self, tcp: Any = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.boxes: list[QDoubleSpinBox] = []
        for i, name in enumerate(("x", "y", "z", "rx", "ry", "rz")):
            box = QDoubleSpinBox()
            box.setObjectName(f"tcp_{name}")
            if i < 3:
                box.setRange(-1000.0, 1000.0)
                box.setDecimals(3)
                box.setSuffix(" mm")
            else:
                box.setRange(-360.0, 360.0)
                box.setDecimals(4)
                box.setSuffix("\N{DEGREE SIGN}")
            box.setPrefix(f"{name} ")
            box.valueChanged.connect(self.changed.emit)
            layout.addWidget(box)
            self.boxes.append(box)
        self.set_tcp(tcp)

    def set_tcp(self, tcp: Any) -> None:
        v = np.zeros(6) if tcp is None else np.asarray(tcp, dtype=np.float64).reshape(6)
        for i, box in enumerate(self.boxes):
            box.blockSignals(True)
            box.setValue(v[i] * 1e3 if i < 3 else math.degrees(v[i]))
            box.blockSignals(False)
        self.changed.emit()

    def tcp(self) -> tuple[float, ...]:
        v = [b.value() for b in self.boxes]
        return tuple([x * 1e-3 for x in v[:3]] + [math.radians(r) for r in v[3:]])


def tcp_text(tcp: Any) -> str:
    """The TCP for a person: ``x, y, z mm`` and the rotation in degrees; or a note that it is the flange."""
    if tcp is None or not np.any(np.asarray(tcp)):
        return "the flange (TCP not set)"
    v = np.asarray(tcp, dtype=np.float64)
    rot = math.degrees(float(np.linalg.norm(v[3:])))
    return f"{v[0] * 1e3:.1f}, {v[1] * 1e3:.1f}, {v[2] * 1e3:.1f} mm" + (f", {rot:.1f}\N{DEGREE SIGN}" if rot > 0.05 else "")


def _model_box(model: str) -> QComboBox:
    box = QComboBox()
    for name in UR_MODELS:
        box.addItem(name.upper(), name)
    box.setCurrentIndex(max(box.findData(model), 0))
    return box


class RobotSettingsDialog(QDialog):
    """Settings > Robot: model, backend, controller address, TCP, contact speed, first-run speed."""

    def __init__(self, robot: RobotSettings, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Robot settings")
        self.model_box = _model_box(robot.model)
        self.backend_box = QComboBox()
        for b, text in zip(ROBOT_BACKENDS, ("simulated UR (no hardware)", "real UR over ur_rtde"), strict=True):
            self.backend_box.addItem(text, b)
        self.backend_box.setCurrentIndex(max(self.backend_box.findData(robot.backend), 0))
        self.host_edit = QLineEdit(robot.host)
        self.host_edit.setPlaceholderText("controller IP, e.g. 192.168.1.10")
        self.tcp_edit = TcpEditor(robot.tcp)
        self.speed_box = QDoubleSpinBox()
        self.speed_box.setRange(1.0, 250.0)
        self.speed_box.setSuffix(" mm/s")
        self.speed_box.setValue(robot.contact_speed_mm_s)
        self.first_box = QDoubleSpinBox()
        self.first_box.setRange(1.0, 100.0)
        self.first_box.setSuffix(" %")
        self.first_box.setValue(robot.first_run_percent)
        note = QLabel(
            "The TCP is the tool's tip on the flange (as on the pendant's Installation \N{RIGHTWARDS ARROW} TCP). "
            "A path never runs on a real arm while the TCP is not set."
        )
        note.setWordWrap(True)
        note.setObjectName("pageNote")
        form = QFormLayout()
        form.addRow("Model", self.model_box)
        form.addRow("Robot", self.backend_box)
        form.addRow("Controller address", self.host_edit)
        form.addRow("TCP", self.tcp_edit)
        form.addRow("Contact speed", self.speed_box)
        form.addRow("First run at", self.first_box)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(note)
        layout.addWidget(buttons)

    def robot(self) -> RobotSettings:
        """The settings as entered (an all-zero TCP counts as not set)."""
        tcp = self.tcp_edit.tcp()
        return RobotSettings(
            model=str(self.model_box.currentData()),
            backend=str(self.backend_box.currentData()),
            host=self.host_edit.text().strip(),
            tcp=tcp if any(tcp) else None,
            contact_speed_mm_s=self.speed_box.value(),
            first_run_percent=self.first_box.value(),
        )


class ExportDialog(QDialog):
    """Export the path under edit as URScript or JSON.

    Parameters
    ----------
    path:
        The edited path.
    robot:
        The robot settings (model, TCP and speed the fields start with; an unset TCP starts
        as the path's own).
    folder:
        Where the file goes by default (the session's ``exports``).
    """

    def __init__(self, path: RobotPath, robot: RobotSettings, folder: Path, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Export the robot path")
        self.path = path
        self.folder = Path(folder)
        self.written: list[Path] = []
        self.candidate: RobotPath | None = None
        self.format_box = QComboBox()
        self.format_box.addItem("URScript program (.script)", "urscript")
        self.format_box.addItem("Robot path JSON (.json)", "json")
        self.model_box = _model_box(robot.model if robot.model in UR_MODELS else path.model.name)
        self.tcp_edit = TcpEditor(robot.tcp if robot.tcp is not None else path.tcp)
        self.speed_box = QDoubleSpinBox()
        self.speed_box.setRange(1.0, 250.0)
        self.speed_box.setSuffix(" mm/s")
        self.speed_box.setValue(robot.contact_speed_mm_s)
        self.name_edit = QLineEdit(DEFAULT_NAME)
        self.sanitized_label = QLabel()
        self.sanitized_label.setObjectName("sanitizedName")
        self.file_edit = QLineEdit()
        browse = QPushButton("Browse\N{HORIZONTAL ELLIPSIS}")
        browse.clicked.connect(self._browse)
        file_row = QHBoxLayout()
        file_row.addWidget(self.file_edit, 1)
        file_row.addWidget(browse)
        self.check_label = QLabel()
        self.check_label.setObjectName("exportCheck")
        self.check_label.setWordWrap(True)
        self.tcp_note = QLabel()
        self.tcp_note.setObjectName("pageNote")
        self.tcp_note.setWordWrap(True)
        self.failure_list = QListWidget()
        self.failure_list.setObjectName("exportFailures")
        self.failure_list.setWordWrap(True)
        form = QFormLayout()
        form.addRow("Format", self.format_box)
        form.addRow("Robot model", self.model_box)
        form.addRow("TCP", self.tcp_edit)
        form.addRow("", self.tcp_note)
        form.addRow("Contact speed", self.speed_box)
        form.addRow("Program name", self.name_edit)
        form.addRow("Saved as", self.sanitized_label)
        form.addRow("File", file_row)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Save | QDialogButtonBox.StandardButton.Cancel)
        self.save_button = self.buttons.button(QDialogButtonBox.StandardButton.Save)
        self.buttons.accepted.connect(self.save)
        self.buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(self.check_label)
        layout.addWidget(self.failure_list, 10)
        layout.addStretch(1)
        layout.addWidget(self.buttons)
        self.resize(760, 520)
        self._auto_file = True
        self.file_edit.textEdited.connect(self._on_file_edited)
        for signal in (
            self.format_box.currentIndexChanged,
            self.model_box.currentIndexChanged,
            self.tcp_edit.changed,
            self.name_edit.textChanged,
        ):
            signal.connect(self.update_state)
        self.update_state()

    # -- state -----------------------------------------------------------------------------
    @property
    def fmt(self) -> str:
        return str(self.format_box.currentData())

    @property
    def program_name(self) -> str:
        return sanitize_program_name(self.name_edit.text())

    def limits(self) -> Any:
        return RobotSettings(contact_speed_mm_s=self.speed_box.value()).limits()

    def _on_file_edited(self, _text: str) -> None:
        self._auto_file = False

    def _browse(self) -> None:
        suffix = EXPORT_FORMATS[self.fmt]
        name, _ = QFileDialog.getSaveFileName(
            self, "Export to", self.file_edit.text(), f"{self.format_box.currentText()} (*{suffix})"
        )
        if name:
            self._auto_file = False
            self.file_edit.setText(name)

    def update_state(self) -> None:
        """Re-solve the path for the chosen arm and TCP, check it, and show the result."""
        name = self.program_name
        self.sanitized_label.setText(
            name if name == self.name_edit.text() else f"{name}   (from \N{LEFT DOUBLE QUOTATION MARK}{self.name_edit.text()}\N{RIGHT DOUBLE QUOTATION MARK})"
        )
        if self._auto_file:
            self.file_edit.setText(str(self.folder / f"{name}{EXPORT_FORMATS[self.fmt]}"))
        tcp = self.tcp_edit.tcp()
        self.tcp_note.setText(
            "\N{WARNING SIGN} The TCP is zero: the program drives the flange itself onto the part and replaces "
            "the controller's tool setting. Set the tool's TCP." if not any(tcp) else ""
        )
        self.tcp_note.setVisible(bool(self.tcp_note.text()))
        self.candidate = with_robot(self.path, str(self.model_box.currentData()), tcp)
        report = self.candidate.check()
        self.failure_list.clear()
        if report.ok:
            self.check_label.setText(f"\N{CHECK MARK} The path passes its checks: {report.summary()}.")
        else:
            self.check_label.setText(
                f"\N{BALLOT X} Export refused: {len(report.failing_indices)} of {report.n_waypoints} waypoints fail "
                "their checks for this arm and tool. Fix them in the editor (or change the TCP)."
            )
            for f in report.failures:
                self.failure_list.addItem(str(f))
        self.failure_list.setVisible(not report.ok)
        self.save_button.setEnabled(report.ok)

    def save(self) -> None:
        """Write the export (nothing is written for a failing path); accept the dialog on success."""
        if self.candidate is None:
            return
        file = Path(self.file_edit.text()).expanduser()
        try:
            self.written = export_path(self.candidate, file, self.fmt, self.program_name, self.limits())
        except PathCheckError as exc:
            self.check_label.setText(f"\N{BALLOT X} {exc}")
            return
        except (OSError, ValueError) as exc:
            self.check_label.setText(f"\N{BALLOT X} Cannot write {file}: {exc}")
            return
        self.accept()
