"""The guided calibration wizard: a view over :class:`~thermoteach_app.core.calibration.wizard.CalibrationWizard`.

Steps on the left, the current step's page in the middle, Back / Next (with the reason Next is
disabled, and an expert override) at the bottom. On the simulated cell the board is moved by
keys (arrows, Page Up / Down, W A S D Q E) or to the suggested pose, and the UR is jogged onto
corners. Detection, rendering and calibration run on worker threads (:class:`TaskWorker`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QSize, Qt, QTimer
from PySide6.QtGui import QIcon, QKeyEvent, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QSpinBox,
    QStackedWidget,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app.core.calibration.extrinsics import rotation_angle_deg
from thermoteach_app.core.calibration.touch_probe import tcp_problem
from thermoteach_app.core.calibration.wizard import (
    BOARD,
    CAPTURE,
    EXTRINSICS,
    HAND_EYE,
    RESULTS,
    ROBOT,
    ROBOT_METHODS,
    STEPS,
    TITLES,
    TOUCH_POINTS,
    CalibrationWizard,
)
from thermoteach_app.core.frames import RGB
from thermoteach_app.ui.binding import bind
from thermoteach_app.ui.calibration_wizard.views import (
    CoverageBars,
    CoverageMapWidget,
    image_with_corners,
    thermal_rgb,
)
from thermoteach_app.ui.image_widgets import ImageView
from thermoteach_app.ui.workers import TaskWorker

#: Live frame pacing (ms between the end of one analysis and the start of the next).
LIVE_INTERVAL_MS = 60
#: Board moves per key: metres and degrees.
KEY_STEP_M, KEY_STEP_DEG = 0.02, 4.0
KEY_MOVES: dict[int, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    Qt.Key.Key_Left: ((-KEY_STEP_M, 0, 0), (0, 0, 0)),
    Qt.Key.Key_Right: ((KEY_STEP_M, 0, 0), (0, 0, 0)),
    Qt.Key.Key_Up: ((0, -KEY_STEP_M, 0), (0, 0, 0)),
    Qt.Key.Key_Down: ((0, KEY_STEP_M, 0), (0, 0, 0)),
    Qt.Key.Key_PageUp: ((0, 0, -2 * KEY_STEP_M), (0, 0, 0)),
    Qt.Key.Key_PageDown: ((0, 0, 2 * KEY_STEP_M), (0, 0, 0)),
    Qt.Key.Key_W: ((0, 0, 0), (KEY_STEP_DEG, 0, 0)),
    Qt.Key.Key_S: ((0, 0, 0), (-KEY_STEP_DEG, 0, 0)),
    Qt.Key.Key_A: ((0, 0, 0), (0, -KEY_STEP_DEG, 0)),
    Qt.Key.Key_D: ((0, 0, 0), (0, KEY_STEP_DEG, 0)),
    Qt.Key.Key_Q: ((0, 0, 0), (0, 0, -KEY_STEP_DEG)),
    Qt.Key.Key_E: ((0, 0, 0), (0, 0, KEY_STEP_DEG)),
}
#: The real arm's TCP position is read this often while the robot step is shown (ms).
TCP_POLL_MS = 200
KEY_HELP = (
    "Simulated board: arrows move, Page Up/Down nearer/farther, W/S A/D tilt, Q/E roll; "
    "or drag the live board's arrows and rings in the 3D view."
)


def _thumb(image, size: int = 72) -> QIcon:
    return QIcon(QPixmap.fromImage(image).scaled(QSize(size, size), Qt.AspectRatioMode.KeepAspectRatio))


class BoardPage(QWidget):
    """The board's description and the heating check (live copper-plastic contrast, go / no-go)."""

    def __init__(self, wizard: CalibrationWizard, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.wizard = wizard
        b = wizard.board
        self.size_label = QLabel(f"{b.cols} x {b.rows} inner corners ({b.cols + 1} x {b.rows + 1} squares)")
        self.square_label = QLabel(
            f"{1000 * b.square_m:.1f} mm squares, {1000 * b.border_m:.0f} mm plastic frame"
        )
        self.contrast_label = QLabel("waiting for the thermal camera")
        self.contrast_label.setObjectName("heatingCheck")
        self.thermal_view = ImageView()
        self.load_button = QPushButton("Load an earlier calibration\N{HORIZONTAL ELLIPSIS}")
        self.load_button.setToolTip(
            "Take the RGB and thermal intrinsics and the robot registration of an earlier calibration "
            "file: their steps can be skipped"
        )
        self.loaded_label = QLabel()
        self.loaded_label.setWordWrap(True)
        loaded = QHBoxLayout()
        loaded.addWidget(self.loaded_label, 1)
        loaded.addWidget(self.load_button)
        form = QFormLayout()
        form.addRow("Board", self.size_label)
        form.addRow("Squares", self.square_label)
        form.addRow("Heating check", self.contrast_label)
        form.addRow("Earlier calibration", loaded)
        lay = QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(self.thermal_view, 1)
        self.refresh_loaded()

    def refresh_loaded(self) -> None:
        w = self.wizard
        names = [f"{n} intrinsics" for n in sorted(w.loaded)]
        names += ["robot registration"] if w.loaded_robot is not None else []
        self.loaded_label.setText(
            f"{', '.join(names)} loaded from {w.loaded_from}" if names else "none: every step calibrates"
        )

    def refresh(self) -> None:
        self.refresh_loaded()
        a = self.wizard.live
        if a is None or a.frame.thermal_c is None:
            return
        corners = a.thermal.corners if a.thermal is not None else None
        self.thermal_view.set_image(
            image_with_corners(thermal_rgb(a.frame.thermal_c), corners, self.wizard.board.cols)
        )
        need = self.wizard.cfg.min_contrast_k
        go = a.contrast_k >= need
        where = "copper vs plastic squares" if corners is not None else "whole frame: board not found"
        self.contrast_label.setText(
            f"{'GO' if go else 'NO-GO'}: {a.contrast_k:.1f} K ({where}), need {need:.0f} K"
            + ("" if go else ": switch the heater on and wait")
        )
        self.contrast_label.setStyleSheet(f"color: {'#3c3' if go else '#e54'}; font-weight: bold")


class CapturePage(QWidget):
    """Live RGB and thermal images with corners, coverage map, bars, hint, capture and the view list."""

    def __init__(self, wizard: CalibrationWizard, step: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.wizard = wizard
        self.step = step
        self.errors: dict[str, float] = {}
        self.rgb_view, self.thermal_view = ImageView(), ImageView()
        self.hint_label = QLabel()
        self.hint_label.setObjectName("hint")
        self.hint_label.setWordWrap(True)
        self.loaded_label = QLabel()
        self.loaded_label.setObjectName("pageNote")
        self.loaded_label.setWordWrap(True)
        self.verdict_label = QLabel()
        self.verdict_label.setWordWrap(True)
        self.capture_button = QPushButton("Capture")
        self.auto_check = QCheckBox("Auto-capture when steady and new")
        self.suggest_button = QPushButton("Go to the suggested pose")
        self.map = CoverageMapWidget()
        self.bars = CoverageBars()
        self.view_list = QListWidget()
        self.view_list.setIconSize(QSize(72, 72))
        self.delete_button = QPushButton("Delete view")
        images = QHBoxLayout()
        images.addWidget(self.rgb_view, 1)
        images.addWidget(self.thermal_view, 1)
        left = QVBoxLayout()
        left.addLayout(images, 1)
        left.addWidget(self.hint_label)
        left.addWidget(self.loaded_label)
        left.addWidget(self.verdict_label)
        buttons = QHBoxLayout()
        for w in (self.capture_button, self.auto_check, self.suggest_button):
            buttons.addWidget(w)
        buttons.addStretch(1)
        left.addLayout(buttons)
        right = QVBoxLayout()
        right.addWidget(QLabel(f"Coverage of the {'RGB' if CAPTURE[step] == RGB else 'thermal'} image"))
        right.addWidget(self.map, 1)
        right.addWidget(self.bars)
        right.addWidget(QLabel("Views (reprojection error)"))
        right.addWidget(self.view_list, 2)
        right.addWidget(self.delete_button)
        lay = QHBoxLayout(self)
        lay.addLayout(left, 3)
        lay.addLayout(right, 1)

    def refresh_live(self) -> None:
        a = self.wizard.live
        if a is None:
            return
        cols = self.wizard.board.cols
        f = a.frame
        if f.rgb is not None:
            self.rgb_view.set_image(image_with_corners(f.rgb, a.rgb.corners if a.rgb else None, cols))
        if f.thermal_c is not None:
            corners = a.thermal.corners if a.thermal else None
            self.thermal_view.set_image(image_with_corners(thermal_rgb(f.thermal_c), corners, cols))
        v = a.verdict
        self.verdict_label.setText("ready to capture" if v.accepted else f"refused: {v.reason}")
        self.verdict_label.setStyleSheet(f"color: {'#3c3' if v.accepted else '#e90'}")
        self.capture_button.setEnabled(v.accepted)

    def refresh_views(self) -> None:
        st = self.wizard.coverage(self.step)
        cam = self.wizard.nominal[CAPTURE[self.step]]
        self.map.set_state(st, (cam.width, cam.height))
        self.bars.set_state(st)
        self.hint_label.setText(f"Next: {st.hint}" if not st.complete else "Coverage reached: Next is open")
        note = self.wizard.loaded_note(self.step)
        self.loaded_label.setText(note)
        self.loaded_label.setVisible(bool(note))
        current = (
            self.view_list.currentItem().data(Qt.ItemDataRole.UserRole)
            if self.view_list.currentItem()
            else None
        )
        self.view_list.clear()
        for vid in self.wizard.views_of(self.step):
            view = self.wizard.session.views[vid]
            err = self.errors.get(vid)
            text = f"{vid}   {err:.3f} px" if err is not None else f"{vid}   –"
            img = view.rgb if CAPTURE[self.step] == RGB else thermal_rgb(view.thermal_c)
            item = QListWidgetItem(_thumb(image_with_corners(img, None, 1)), text)
            item.setData(Qt.ItemDataRole.UserRole, vid)
            self.view_list.addItem(item)
            if vid == current:
                self.view_list.setCurrentItem(item)
        self.delete_button.setEnabled(self.view_list.count() > 0)


class RobotPage(QWidget):
    """The robot's registration, by one of two methods.

    Touch points: the tool tip onto a board corner of an extrinsics view, then "Capture TCP".
    Hand-eye: the board on the flange, the robot taken to poses turned about two axes, each
    captured with the 3D sensor's view of the board. The simulated UR is jogged by buttons (or
    straight onto the corner, or to a new random pose); a real UR is connected and guided by
    hand in freedrive. The TCP the controller uses is shown against the tool's.
    """

    def __init__(self, wizard: CalibrationWizard, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.wizard = wizard
        self.method_combo = QComboBox()
        self.method_combo.addItem("Touch points: the probe tip on board corners", TOUCH_POINTS)
        self.method_combo.addItem("Hand-eye: the board on the flange", HAND_EYE)
        self.method_combo.setCurrentIndex(ROBOT_METHODS.index(wizard.robot_method))
        self.loaded_label = QLabel()
        self.loaded_label.setObjectName("pageNote")
        self.loaded_label.setWordWrap(True)
        self.view_combo = QComboBox()
        self.corner_spin = QSpinBox()
        self.corner_spin.setRange(0, wizard.board.n_corners - 1)
        self.robot_label = QLabel("–")
        self.connect_button = QPushButton("Connect")
        self.freedrive_button = QPushButton("Freedrive")
        self.freedrive_button.setCheckable(True)
        self.freedrive_button.setToolTip(
            "Freedrive on: guide the arm by hand (the probe tip onto the corner, or the board to a new pose)"
        )
        self.tcp_label = QLabel("–")
        self.tool_label = QLabel("–")
        self.tool_label.setWordWrap(True)
        self.step_spin = QDoubleSpinBox()
        self.step_spin.setRange(0.1, 50.0)
        self.step_spin.setValue(1.0)
        self.step_spin.setSuffix(" mm")
        self.jog_buttons: dict[tuple[int, int], QPushButton] = {}
        jog = QGridLayout()
        for axis, name in enumerate("xyz"):
            for k, sign in enumerate((-1, 1)):
                b = QPushButton(f"{name}{'+' if sign > 0 else '-'}")
                self.jog_buttons[(axis, sign)] = b
                jog.addWidget(b, axis, k)
        self.status_label = QLabel()
        self.status_label.setWordWrap(True)
        form = QFormLayout()
        robot_row = QHBoxLayout()
        robot_row.addWidget(self.robot_label, 1)
        robot_row.addWidget(self.connect_button)
        robot_row.addWidget(self.freedrive_button)
        form.addRow("Robot", robot_row)
        form.addRow("TCP used", self.tool_label)
        form.addRow("TCP now (base frame)", self.tcp_label)
        form.addRow("Jog step", self.step_spin)
        self.form = form
        self.jog_layout = jog
        # touch points
        self.to_corner_button = QPushButton("Jog onto the corner (simulated)")
        self.capture_button = QPushButton("Capture TCP")
        self.table = QTableWidget(0, 3)
        self.table.setHorizontalHeaderLabels(["view", "corner", "TCP x, y, z (mm, base frame)"])
        self.table.horizontalHeader().setStretchLastSection(True)
        self.remove_button = QPushButton("Remove touch point")
        self.touch_box = QWidget()
        tl = QVBoxLayout(self.touch_box)
        tl.setContentsMargins(0, 0, 0, 0)
        tform = QFormLayout()
        tform.addRow("View (board where it was)", self.view_combo)
        tform.addRow("Board corner", self.corner_spin)
        tl.addLayout(tform)
        tl.addWidget(self.to_corner_button)
        tl.addWidget(self.capture_button)
        self.touch_list = QWidget()
        trl = QVBoxLayout(self.touch_list)
        trl.setContentsMargins(0, 0, 0, 0)
        trl.addWidget(self.table, 1)
        trl.addWidget(self.remove_button)
        # hand-eye
        self.sensor_view = ImageView()
        self.sensor_view.setMinimumHeight(180)
        self.pose_verdict_label = QLabel()
        self.pose_verdict_label.setWordWrap(True)
        self.spread_label = QLabel()
        self.spread_label.setWordWrap(True)
        self.next_pose_button = QPushButton("Next robot pose (simulated)")
        self.capture_pose_button = QPushButton("Capture pose")
        self.pose_table = QTableWidget(0, 3)
        self.pose_table.setHorizontalHeaderLabels(
            ["view", "flange x, y, z (mm, base frame)", "turned from the first (deg)"]
        )
        self.pose_table.horizontalHeader().setStretchLastSection(True)
        self.delete_pose_button = QPushButton("Delete pose")
        self._robot_ready = False
        self.hand_eye_box = QWidget()
        hl = QVBoxLayout(self.hand_eye_box)
        hl.setContentsMargins(0, 0, 0, 0)
        hl.addWidget(QLabel("3D sensor (intensity) with the board's corners"))
        hl.addWidget(self.sensor_view, 1)
        hl.addWidget(self.pose_verdict_label)
        row = QHBoxLayout()
        row.addWidget(self.next_pose_button)
        row.addWidget(self.capture_pose_button)
        hl.addLayout(row)
        self.pose_list = QWidget()
        hrl = QVBoxLayout(self.pose_list)
        hrl.setContentsMargins(0, 0, 0, 0)
        hrl.addWidget(self.pose_table, 1)
        hrl.addWidget(self.spread_label)
        hrl.addWidget(self.delete_pose_button)
        left = QVBoxLayout()
        left.addLayout(form)
        left.addLayout(jog)
        left.addWidget(self.touch_box)
        left.addWidget(self.hand_eye_box, 1)
        left.addWidget(self.status_label)
        left.addStretch(0)
        right = QVBoxLayout()
        right.addWidget(self.touch_list, 1)
        right.addWidget(self.pose_list, 1)
        cols = QHBoxLayout()
        cols.addLayout(left, 1)
        cols.addLayout(right, 1)
        top = QFormLayout()
        top.addRow("Method", self.method_combo)
        lay = QVBoxLayout(self)
        lay.addLayout(top)
        lay.addWidget(self.loaded_label)
        lay.addLayout(cols, 1)
        self.show_method(wizard.robot_method)

    def method(self) -> str:
        return str(self.method_combo.currentData())

    def show_method(self, method: str) -> None:
        """Show the controls of ``method`` (``"touch_points"`` or ``"hand_eye"``)."""
        touch = method == TOUCH_POINTS
        self.touch_box.setVisible(touch)
        self.touch_list.setVisible(touch)
        self.hand_eye_box.setVisible(not touch)
        self.pose_list.setVisible(not touch)

    def set_probe(self, description: str, can_jog: bool, can_freedrive: bool, simulated: bool) -> None:
        """Show the controls the probe has: jog buttons, or Connect and Freedrive."""
        self.robot_label.setText(description)
        for b in self.jog_buttons.values():
            b.setVisible(can_jog)
        self.form.setRowVisible(self.step_spin, can_jog)
        self.to_corner_button.setVisible(simulated)
        self.next_pose_button.setVisible(simulated)
        self.connect_button.setVisible(not simulated)
        self.freedrive_button.setVisible(can_freedrive)

    def set_tool(self, text: str, problem: str) -> None:
        """The TCP in use, or (as a warning) why it is wrong: then the capture is disabled."""
        self.tool_label.setText(problem or text)
        self.tool_label.setObjectName("pageWarning" if problem else "")
        self.tool_label.style().unpolish(self.tool_label)
        self.tool_label.style().polish(self.tool_label)

    def refresh_live(self) -> None:
        """The 3D sensor's view of the board (hand-eye) and whether it may be captured."""
        a = self.wizard.live
        if a is None or a.frame.intensity is None:
            return
        b3 = a.board3d
        corners = b3.detection.corners if b3 is not None and b3.detection is not None else None
        gray = np.repeat(np.asarray(a.frame.intensity)[..., None], 3, axis=2)
        self.sensor_view.set_image(image_with_corners(gray, corners, self.wizard.board.cols))
        v = a.verdict
        self.pose_verdict_label.setText("ready to capture" if v.accepted else f"refused: {v.reason}")
        self.pose_verdict_label.setStyleSheet(f"color: {'#3c3' if v.accepted else '#e90'}")
        self.capture_pose_button.setEnabled(v.accepted and self._robot_ready)

    def refresh(self, tcp: tuple[float, float, float] | None, tool_ok: bool = True) -> None:
        w = self.wizard
        note = w.loaded_note(ROBOT)
        self.loaded_label.setText(note)
        self.loaded_label.setVisible(bool(note))
        views = w.views_of(EXTRINSICS)
        if [self.view_combo.itemText(i) for i in range(self.view_combo.count())] != views:
            self.view_combo.clear()
            self.view_combo.addItems(views)
        self.tcp_label.setText("–" if tcp is None else ", ".join(f"{1000 * x:.2f}" for x in tcp) + " mm")
        tps = w.session.touch_points
        self.table.setRowCount(len(tps))
        for r, t in enumerate(tps):
            for c, text in enumerate(
                (t.view_id, str(t.corner), ", ".join(f"{1000 * x:.1f}" for x in t.p_base_m))
            ):
                self.table.setItem(r, c, QTableWidgetItem(text))
        self.table.resizeColumnsToContents()
        self.capture_button.setEnabled(bool(views) and tcp is not None and tool_ok)
        poses = w.flange_poses()
        first = next(iter(poses.values()), None)
        self.pose_table.setRowCount(len(poses))
        for r, (vid, pose) in enumerate(poses.items()):
            turned = rotation_angle_deg(first, pose) if first is not None else 0.0
            for c, text in enumerate(
                (vid, ", ".join(f"{1000 * x:.1f}" for x in pose.translation), f"{turned:.1f}")
            ):
                self.pose_table.setItem(r, c, QTableWidgetItem(text))
        self.pose_table.resizeColumnsToContents()
        a, b = w.hand_eye_spread_deg()
        self.spread_label.setText(
            f"{len(poses)} of {w.cfg.min_hand_eye_views} poses; turned {a:.0f} and {b:.0f} degrees about "
            f"the two main axes (need {w.cfg.hand_eye_spread_deg:g})"
        )
        #: the robot's pose can be read and its tool is right (refresh_live adds the frame's verdict)
        self._robot_ready = tcp is not None and tool_ok
        live_ok = w.live is not None and w.live.verdict.accepted
        self.capture_pose_button.setEnabled(live_ok and self._robot_ready)
        self.delete_pose_button.setEnabled(bool(poses))


class ResultsPage(QWidget):
    """Each figure against its threshold with advice; save as the core's YAML and make it current."""

    def __init__(self, wizard: CalibrationWizard, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.wizard = wizard
        self.compute_button = QPushButton("Compute")
        self.state_label = QLabel("not computed yet")
        self.state_label.setWordWrap(True)
        self.table = QTableWidget(0, 4)
        self.table.setHorizontalHeaderLabels(["figure", "value", "threshold", "advice"])
        self.table.horizontalHeader().setStretchLastSection(True)
        self.path_edit = QLineEdit(str(wizard.folder / "calibration.yaml"))
        self.current_check = QCheckBox("Make it the app's current calibration")
        self.current_check.setChecked(True)
        self.save_button = QPushButton("Save calibration")
        self.save_button.setEnabled(False)
        top = QHBoxLayout()
        top.addWidget(self.compute_button)
        top.addWidget(self.state_label, 1)
        save = QHBoxLayout()
        save.addWidget(self.path_edit, 1)
        save.addWidget(self.current_check)
        save.addWidget(self.save_button)
        lay = QVBoxLayout(self)
        lay.addLayout(top)
        lay.addWidget(self.table, 1)
        lay.addLayout(save)

    def refresh(self) -> None:
        checks = self.wizard.checks()
        self.table.setRowCount(len(checks))
        for r, c in enumerate(checks):
            mark = "\N{CHECK MARK}" if c.ok else "\N{BALLOT X}"
            cells = (
                f"{mark} {c.name}",
                f"{c.value:.3f} {c.unit}",
                f"{'≤' if c.unit != '%' else '≥'} {c.threshold:.3g} {c.unit}",
                c.advice,
            )
            for k, text in enumerate(cells):
                self.table.setItem(r, k, QTableWidgetItem(text))
        self.table.resizeColumnsToContents()
        w = self.wizard
        if w.result_error:
            self.state_label.setText(f"calibration failed: {w.result_error}")
        elif w.result is not None:
            n_bad = sum(not c.ok for c in checks)
            self.state_label.setText(
                "all figures within their thresholds"
                if not n_bad
                else f"{n_bad} figure(s) outside their thresholds: see the advice"
            )
        self.save_button.setEnabled(w.result is not None)


class CalibrationWizardWidget(QWidget):
    """The guided calibration.

    Parameters
    ----------
    wizard:
        The model.
    cell:
        A :class:`~thermoteach_app.core.calibration.simulated_cell.SimulatedCalibrationCell`
        (the simulated cell's board, sensors and UR), or None (no live source).
    live:
        Run the live loop (render and detect on a worker thread, continuously). False: frames
        only by :meth:`analyse_now` (scripts, screenshots).
    status:
        The app's :class:`~thermoteach_app.core.cell_status.CellStatus`: a saved calibration
        becomes its current one (and the settings' ``calibration/file``).
    pose_view_factory:
        Builds the 3D view of the board poses and camera pyramids beside the steps
        (:class:`~thermoteach_app.ui.calibration_wizard.pose_view.PoseView3D`), or None (no
        OpenGL: Qt's offscreen platform).
    probe:
        Where the touch points' TCP positions come from
        (:class:`~thermoteach_app.core.calibration.touch_probe.TouchProbe`): default the
        simulated cell's UR; a :class:`~thermoteach_app.core.calibration.touch_probe.RobotTouchProbe`
        for a real arm (Connect, Freedrive, its position polled while the step is shown).
    stated_tcp:
        (6,) the TCP of the tool on the flange (Settings > Robot), compared with the
        controller's active TCP before a capture; None: not set.
    source:
        Where the live frames come from: anything with ``render() -> LiveFrame``, such as the
        real head's :class:`~thermoteach_app.core.calibration.real_source.RealCalibrationSource`
        (connected; closed with the wizard). Default: ``cell``.
    """

    def __init__(
        self,
        wizard: CalibrationWizard,
        cell: Any = None,
        status: Any = None,
        parent: QWidget | None = None,
        live: bool = True,
        pose_view_factory: Any = None,
        probe: Any = None,
        stated_tcp: tuple[float, ...] | None = None,
        source: Any = None,
    ) -> None:
        super().__init__(parent)
        self.wizard = wizard
        self.cell = cell
        self.source = source if source is not None else cell
        self.probe = probe if probe is not None else cell
        self.stated_tcp = stated_tcp
        self._tool_problem = ""
        self.live = live
        self.status = status
        self._live_job: TaskWorker | None = None
        self._jobs: list[TaskWorker] = []
        self._sim_poses: dict[str, Any] = {}
        self._closed = False
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.step_list = QListWidget()
        for s in STEPS:
            self.step_list.addItem(TITLES[s])
        self.step_list.setMaximumWidth(170)
        self.step_list.setEnabled(False)
        self.board_page = BoardPage(wizard)
        self.capture_pages = {s: CapturePage(wizard, s) for s in CAPTURE}
        self.robot_page = RobotPage(wizard)
        self.results_page = ResultsPage(wizard)
        self.pages = QStackedWidget()
        self._page_of = {
            BOARD: self.board_page,
            **self.capture_pages,
            ROBOT: self.robot_page,
            RESULTS: self.results_page,
        }
        for s in STEPS:
            self.pages.addWidget(self._page_of[s])
        self.title = QLabel()
        self.title.setObjectName("pageTitle")
        self.blocker_label = QLabel()
        self.blocker_label.setWordWrap(True)
        self.blocker_label.setObjectName("blocker")
        self.override_check = QCheckBox("Expert: allow Next anyway")
        self.back_button, self.next_button = QPushButton("Back"), QPushButton("Next")
        self.key_label = QLabel(KEY_HELP if cell is not None else "")
        self.key_label.setObjectName("pageNote")
        nav = QHBoxLayout()
        nav.addWidget(self.blocker_label, 1)
        nav.addWidget(self.override_check)
        nav.addWidget(self.back_button)
        nav.addWidget(self.next_button)
        centre = QVBoxLayout()
        centre.addWidget(self.title)
        centre.addWidget(self.pages, 1)
        centre.addWidget(self.key_label)
        centre.addLayout(nav)
        lay = QHBoxLayout(self)
        lay.addWidget(self.step_list)
        lay.addLayout(centre, 1)
        self.pose_view = pose_view_factory() if pose_view_factory is not None else None
        if self.pose_view is not None:
            self.pose_view.setMinimumWidth(320)
            self.pose_view.setMaximumWidth(420)
            lay.addWidget(self.pose_view)
            if cell is not None:  # the simulated board, moved by the mouse in the 3D view
                self.pose_view.enable_board_handle(wizard.board.outline_m(), self.board_dragged)
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(LIVE_INTERVAL_MS)
        self._timer.timeout.connect(self._start_live)
        self.back_button.clicked.connect(self._back)
        self.next_button.clicked.connect(self._next)
        self.override_check.toggled.connect(lambda _: self._refresh_nav())
        for page in self.capture_pages.values():
            page.capture_button.clicked.connect(self.capture)
            page.suggest_button.clicked.connect(self.go_to_suggestion)
            page.suggest_button.setEnabled(cell is not None)
            page.delete_button.clicked.connect(lambda _=False, p=page: self._delete_selected(p))
        rp = self.robot_page
        pr = self.probe
        simulated = pr is not None and pr is cell
        rp.set_probe(
            pr.description if pr is not None else "none",
            bool(pr is not None and pr.can_jog),
            bool(pr is not None and pr.can_freedrive),
            simulated or pr is None,
        )
        for (axis, sign), b in rp.jog_buttons.items():
            b.clicked.connect(lambda _=False, a=axis, s=sign: self._jog(a, s))
            b.setEnabled(pr is not None and pr.can_jog)
        rp.to_corner_button.setEnabled(simulated)
        rp.to_corner_button.clicked.connect(self.jog_onto_corner)
        rp.connect_button.clicked.connect(self.connect_probe)
        rp.freedrive_button.toggled.connect(self.set_freedrive)
        self._tcp_timer = QTimer(self)
        self._tcp_timer.setInterval(TCP_POLL_MS)
        self._tcp_timer.timeout.connect(self._poll_tcp)
        rp.capture_button.clicked.connect(self.capture_tcp)
        rp.view_combo.currentTextChanged.connect(self._robot_view_changed)
        rp.remove_button.clicked.connect(self._remove_touch_point)
        rp.method_combo.currentIndexChanged.connect(lambda _i: self.set_robot_method(rp.method()))
        rp.next_pose_button.setEnabled(simulated)
        rp.next_pose_button.clicked.connect(self.next_robot_pose)
        rp.capture_pose_button.clicked.connect(self.capture_pose)
        rp.delete_pose_button.clicked.connect(self._delete_pose)
        if simulated and wizard.robot_method == HAND_EYE:
            cell.mount_on_flange()
        self.results_page.compute_button.clicked.connect(self.compute)
        self.board_page.load_button.clicked.connect(self.choose_calibration_file)
        self.results_page.save_button.clicked.connect(self.save_calibration)
        bind(self, wizard.live_changed, self._on_live)
        bind(self, wizard.views_changed, self._on_views)
        bind(self, wizard.step_changed, self._on_step)
        bind(self, wizard.result_changed, self.results_page.refresh)
        bind(self, wizard.result_changed, self.refresh_poses)
        self._on_step(wizard.step)
        for s in CAPTURE:
            self._update_errors(s)
        self.refresh_poses()

    # -- live frames (worker thread: render + detect) ----------------------------------------
    def start_live(self) -> None:
        if self._live_wanted() and not self._timer.isActive() and self._live_job is None:
            self._timer.start()

    def stop_live(self) -> None:
        self._timer.stop()
        if self._live_job is not None:
            self._live_job.wait()
            self._live_job = None

    def _live_wanted(self) -> bool:
        return (
            self.source is not None
            and self.live
            and not self._closed
            and (
                self.wizard.step == BOARD
                or self.wizard.step in CAPTURE
                or (self.wizard.step == ROBOT and self.wizard.robot_method == HAND_EYE)
            )
        )

    def analyse_now(self) -> None:
        """Render and analyse one frame in the GUI thread (scripts, screenshots: ``live=False``)."""
        if self.source is not None:
            self.wizard.apply_live(self.wizard.analyse(self.source.render(), self.wizard.step))

    def _start_live(self) -> None:
        if not self._live_wanted() or self._live_job is not None:
            return
        wizard, step, source = self.wizard, self.wizard.step, self.source
        if source is self.cell:  # the simulated board where it is now (it may move meanwhile)
            pose, cell = self.cell.T_sensor_board, self.cell
            job = TaskWorker(lambda progress, cancelled: wizard.analyse(cell.render(pose), step))
        else:
            job = TaskWorker(lambda progress, cancelled: wizard.analyse(source.render(), step))
        job.succeeded.connect(lambda a, j=job: self._live_done(j, a))
        job.failed.connect(lambda exc, j=job: self._live_done(j, None, exc))
        self._live_job = job
        job.start()

    def _live_done(self, job: TaskWorker, assessment: Any, exc: BaseException | None = None) -> None:
        if job is not self._live_job:
            return
        job.wait()
        self._live_job = None
        if self._closed:
            return
        if assessment is not None:
            self.wizard.apply_live(assessment)
            page = self.capture_pages.get(self.wizard.step)
            if page is not None and page.auto_check.isChecked() and self.wizard.auto_capture_ready():
                self.capture()
        elif exc is not None:
            self.blocker_label.setText(f"live frame failed: {exc}")
        if self._live_wanted():
            self._timer.start()

    def board_dragged(self, T_sensor_board: Any) -> None:  # noqa: N803
        """The board's handle in the 3D view was dragged: the simulated board goes there."""
        if self.cell is None:
            return
        self.cell.T_sensor_board = T_sensor_board
        self._refresh_robot()
        self.start_live()

    def _show_live_board(self) -> None:
        if self.pose_view is not None and self.cell is not None and not self._closed:
            self.pose_view.show_live_board(self.cell.T_sensor_board)

    def _on_live(self) -> None:
        self._show_live_board()
        if self.wizard.step == BOARD:
            self.board_page.refresh()
        elif self.wizard.step in CAPTURE:
            self.capture_pages[self.wizard.step].refresh_live()
        elif self.wizard.step == ROBOT:
            self.robot_page.refresh_live()
        self._refresh_nav()

    # -- actions ------------------------------------------------------------------------------
    def capture(self) -> None:
        pose = self.cell.T_sensor_board if self.cell is not None else None
        before = set(self.wizard.session.views)
        v = self.wizard.capture()
        page = self.capture_pages.get(self.wizard.step)
        if page is not None:
            page.verdict_label.setText(v.reason if v.accepted else f"refused: {v.reason}")
        for vid in set(self.wizard.session.views) - before:
            self._sim_poses[vid] = pose

    def go_to_suggestion(self) -> bool:
        st = self.wizard.coverage()
        if self.cell is None or self.wizard.step not in CAPTURE:
            return False
        sug = st.suggestion
        if sug is None:
            return False
        ok = self.cell.go_to(sug, CAPTURE[self.wizard.step], self.wizard.step == EXTRINSICS)
        if not ok:
            self.capture_pages[self.wizard.step].verdict_label.setText(
                "the suggested pose does not fit the images"
            )
        return ok

    def keyPressEvent(self, event: QKeyEvent) -> None:  # noqa: N802 - Qt override
        move = KEY_MOVES.get(event.key())
        hand_eye = self.wizard.step == ROBOT and self.wizard.robot_method == HAND_EYE
        if move is None or self.cell is None or (self.wizard.step not in (BOARD, *CAPTURE) and not hand_eye):
            super().keyPressEvent(event)
            return
        cam = CAPTURE.get(self.wizard.step, "thermal")
        self.cell.move(cam, *move)
        self._show_live_board()

    def _delete_selected(self, page: CapturePage) -> None:
        item = page.view_list.currentItem()
        if item is not None:
            self.wizard.delete_view(item.data(Qt.ItemDataRole.UserRole))

    def _jog(self, axis: int, sign: int) -> None:
        try:
            self.probe.jog(axis, sign * self.robot_page.step_spin.value() / 1000.0)
        except Exception as exc:  # noqa: BLE001 - the robot's refusal is shown, not raised
            self.robot_page.status_label.setText(str(exc))
        self._refresh_robot()

    # -- the touch probe (simulated UR or a real arm) ---------------------------------------------
    def _real_probe(self) -> bool:
        return self.probe is not None and self.probe is not self.cell

    def _read_tcp(self) -> tuple[float, float, float] | None:
        """The probe's TCP position now, or None (not connected, or its error shown)."""
        p = self.probe
        if p is None or not p.is_connected:
            return None
        try:
            return p.read_tcp()
        except Exception as exc:  # noqa: BLE001 - a protective stop, a lost connection: shown
            self.robot_page.status_label.setText(str(exc))
            return None

    def _refresh_robot(self) -> None:
        self.robot_page.refresh(self._read_tcp(), not self._tool_problem)

    def _poll_tcp(self) -> None:
        if self._closed or self.wizard.step != ROBOT or not self._real_probe() or not self.probe.is_connected:
            self._tcp_timer.stop()
            return
        self._refresh_robot()

    def update_tool(self) -> str:
        """Check the controller's active TCP against the tool's; returns the problem ("" if none)."""
        p, stated = self.probe, self.stated_tcp
        said = (
            "tool in Settings > Robot: " + ", ".join(f"{1000 * v:.1f}" for v in stated[:3]) + " mm"
            if stated is not None
            else "no tool set in Settings > Robot"
        )
        problem = ""
        if p is None:
            text = "no robot"
        elif not self._real_probe():
            text = "touch probe tip (simulated UR5e): the TCP set on the robot must be this tool's"
        elif not p.is_connected:
            text = f"not connected; {said}"
        else:
            try:
                active = p.active_tcp()
            except Exception as exc:  # noqa: BLE001 - shown; the capture stays possible
                active, text = None, f"the controller's TCP cannot be read ({exc}); {said}"
            else:
                text = (
                    "the controller does not report its TCP: check on the pendant that the probe "
                    f"tip's TCP is active; {said}"
                    if active is None
                    else "active TCP on the controller: "
                    + ", ".join(f"{1000 * v:.1f}" for v in active[:3])
                    + f" mm; {said}"
                )
            problem = tcp_problem(active, stated)
        if self.wizard.robot_method == HAND_EYE:
            # the board's mount is fitted relative to whatever TCP is active: any fixed one works
            problem = ""
            text = "hand-eye: the board's mount is fitted relative to the active TCP (keep it fixed over the poses)"
        self._tool_problem = problem
        self.robot_page.set_tool(text, problem)
        return problem

    def connect_probe(self) -> None:
        """Connect the real arm off the GUI thread (or disconnect it); the TCP is then polled."""
        p, rp = self.probe, self.robot_page
        if p is None or not self._real_probe():
            return
        if p.is_connected:
            self._tcp_timer.stop()
            self._end_freedrive()
            p.disconnect()
            rp.connect_button.setText("Connect")
            rp.status_label.setText(f"disconnected from {p.description}")
            self.update_tool()
            self._refresh_robot()
            return
        rp.connect_button.setEnabled(False)
        rp.status_label.setText(f"connecting to {p.description}\N{HORIZONTAL ELLIPSIS}")

        def ok(_: Any) -> None:
            rp.connect_button.setEnabled(True)
            rp.connect_button.setText("Disconnect")
            rp.status_label.setText(f"connected to {p.description}")
            self.update_tool()
            self._refresh_robot()
            if self.wizard.step == ROBOT:
                self._tcp_timer.start()

        def failed(exc: BaseException) -> None:
            rp.connect_button.setEnabled(True)
            rp.status_label.setText(f"cannot connect: {exc}")

        self._run(lambda progress, cancelled: p.connect(), ok, failed)

    def set_freedrive(self, on: bool) -> None:
        """Freedrive on or off (the button); a refusal is shown and the button set back."""
        p, rp = self.probe, self.robot_page
        try:
            p.set_freedrive(on)
            rp.status_label.setText(
                "freedrive on: guide the probe tip onto the corner, then Capture TCP"
                if on
                else "freedrive off"
            )
        except Exception as exc:  # noqa: BLE001 - the controller's refusal is shown
            rp.status_label.setText(str(exc))
            rp.freedrive_button.blockSignals(True)
            rp.freedrive_button.setChecked(not on)
            rp.freedrive_button.blockSignals(False)

    def _end_freedrive(self) -> None:
        if self.robot_page.freedrive_button.isChecked():
            self.robot_page.freedrive_button.setChecked(False)

    def _robot_view_changed(self, vid: str) -> None:
        if self.cell is not None and vid in self._sim_poses and self._sim_poses[vid] is not None:
            self.cell.T_sensor_board = self._sim_poses[vid]

    def jog_onto_corner(self) -> None:
        vid = self.robot_page.view_combo.currentText()
        self.cell.tcp_to_corner(self.robot_page.corner_spin.value(), self._sim_poses.get(vid))
        self.robot_page.refresh(self.cell.read_tcp())

    def capture_tcp(self) -> None:
        rp = self.robot_page
        if self._real_probe() and self.update_tool():
            rp.status_label.setText(f"not taken: {self._tool_problem}")
            self._refresh_robot()
            return
        tcp = self._read_tcp()
        if tcp is None:
            return
        try:
            self.wizard.add_touch_point(rp.view_combo.currentText(), rp.corner_spin.value(), tcp)
        except (KeyError, ValueError) as exc:
            rp.status_label.setText(str(exc))
            return
        rp.status_label.setText(f"touch point {len(self.wizard.session.touch_points)} taken")
        rp.corner_spin.setValue(
            (rp.corner_spin.value() + self.wizard.board.cols - 1) % self.wizard.board.n_corners
        )

    # -- hand-eye: the board on the flange ------------------------------------------------------
    def set_robot_method(self, method: str) -> None:
        """Register the robot by touch points or hand-eye.

        On the simulated cell the board is mounted on the flange for hand-eye and taken off
        again for touch points.
        """
        self.wizard.set_robot_method(method)
        rp = self.robot_page
        if rp.method() != method:
            rp.method_combo.blockSignals(True)
            rp.method_combo.setCurrentIndex(ROBOT_METHODS.index(method))
            rp.method_combo.blockSignals(False)
        rp.show_method(method)
        if self.probe is not None:
            rp.robot_label.setText(self.probe.description)
        self.update_tool()
        if self.cell is not None and self.probe is self.cell:
            self.cell.mount_on_flange(method == HAND_EYE)
            rp.robot_label.setText(self.cell.description)
            rp.status_label.setText(
                "simulated: the board is on the flange; the robot carries it (keys and jog move both)"
                if method == HAND_EYE
                else ""
            )
        self._refresh_robot()
        self._refresh_nav()
        self.start_live()

    def next_robot_pose(self) -> bool:
        """Simulated: take the robot (and the board on its flange) to a new random pose."""
        ok = self.cell is not None and self.cell.next_flange_pose()
        if not ok:
            self.robot_page.status_label.setText("no new pose keeps the board in the 3D sensor's view")
        self._refresh_robot()
        return ok

    def capture_pose(self) -> None:
        """Read the robot's pose and take the live 3D sensor view with it (hand-eye)."""
        rp = self.robot_page
        if self._real_probe() and self.update_tool():
            rp.status_label.setText(f"not taken: {self._tool_problem}")
            return
        p = self.probe
        if p is None or not p.is_connected:
            rp.status_label.setText("no robot connected")
            return
        try:
            pose = p.read_pose()
        except Exception as exc:  # noqa: BLE001 - a protective stop, a lost connection: shown
            rp.status_label.setText(str(exc))
            return
        v = self.wizard.capture_flange(pose)
        rp.status_label.setText(v.reason if v.accepted else f"refused: {v.reason}")

    def _delete_pose(self) -> None:
        r = self.robot_page.pose_table.currentRow()
        poses = list(self.wizard.flange_poses())
        if 0 <= r < len(poses):
            self.wizard.delete_view(poses[r])

    def _remove_touch_point(self) -> None:
        r = self.robot_page.table.currentRow()
        if 0 <= r < len(self.wizard.session.touch_points):
            self.wizard.remove_touch_point(r)

    def compute(self) -> None:
        """Calibrate on a copy of the session, off the GUI thread."""
        self.results_page.state_label.setText("computing ...")
        self.results_page.compute_button.setEnabled(False)
        job = self.wizard.computation()
        self._run(lambda p, c: job(), self._computed, self._compute_failed)

    def choose_calibration_file(self) -> None:
        """Ask for an earlier calibration file and load it (a dialog says why when it cannot)."""
        from PySide6.QtWidgets import QFileDialog

        path, _ = QFileDialog.getOpenFileName(
            self,
            "Load an earlier calibration",
            str(self.wizard.folder),
            "Calibration (*.yaml *.yml)",
        )
        if path:
            self.load_calibration(path)

    def load_calibration(self, path: str | Path) -> bool:
        """Load the intrinsics and robot registration of ``path``.

        An unreadable or mismatched file is a dialog, and nothing changes.
        """
        from thermoteach_app.errors import ThermoTeachError

        try:
            names = self.wizard.load_calibration(path)
        except (ThermoTeachError, OSError, ValueError) as exc:
            from PySide6.QtWidgets import QMessageBox

            box = QMessageBox(QMessageBox.Icon.Warning, "Calibration not loaded", str(exc), parent=self)
            box.setObjectName("loadCalibrationError")
            box.open()
            self._error_box = box
            return False
        self.board_page.refresh_loaded()
        what = [f"{n} intrinsics" for n in names if n != "robot"] + (
            ["robot registration"] if "robot" in names else []
        )
        self.blocker_label.setText(f"{', '.join(what)} loaded: their steps can be skipped")
        self._refresh_robot()
        self._refresh_nav()
        return True

    def _computed(self, result: Any) -> None:
        self.results_page.compute_button.setEnabled(True)
        self.wizard.set_result(result)

    def _compute_failed(self, exc: BaseException) -> None:
        self.results_page.compute_button.setEnabled(True)
        self.wizard.set_result(None, str(exc))

    def save_calibration(self) -> Path | None:
        path = Path(self.results_page.path_edit.text())
        try:
            out = self.wizard.save_calibration(path)
        except (OSError, ValueError) as exc:
            self.results_page.state_label.setText(f"not saved: {exc}")
            return None
        text = f"saved {out}"
        if self.results_page.current_check.isChecked() and self.status is not None:
            from PySide6.QtCore import QSettings

            from thermoteach_app.core.cell_status import calibration_info
            from thermoteach_app.ui.settings import CALIBRATION_FILE

            self.status.update(calibration=calibration_info(out))
            QSettings().setValue(CALIBRATION_FILE, str(out.resolve()))
            text += "; it is now the app's calibration"
        self.results_page.state_label.setText(text)
        return out

    def _run(self, fn, ok, failed) -> None:
        job = TaskWorker(fn)
        self._jobs.append(job)

        def done(cb, value, j=job):
            j.wait()
            if j in self._jobs:
                self._jobs.remove(j)
            if not self._closed:
                cb(value)

        job.succeeded.connect(lambda r: done(ok, r))
        job.failed.connect(lambda e: done(failed, e))
        job.start()

    def _update_errors(self, step: str) -> None:
        if len(self.wizard.views_of(step)) < 4:
            self.capture_pages[step].errors = {}
            self.capture_pages[step].refresh_views()
            return
        wizard = self.wizard

        def got(errors: dict[str, float], s=step) -> None:
            self.capture_pages[s].errors = errors
            self.capture_pages[s].refresh_views()

        self._run(lambda p, c: wizard.step_errors(step), got, lambda e: None)

    # -- model events ---------------------------------------------------------------------------
    def refresh_poses(self) -> None:
        """Redraw the 3D view of the board poses (the latest view in yellow)."""
        if self.pose_view is None or self._closed:
            return
        views = list(self.wizard.session.views)
        self.pose_view.show_scene(self.wizard.pose_scene(), views[-1] if views else None)

    def _on_views(self) -> None:
        self.refresh_poses()
        if self.wizard.step in CAPTURE:
            self.capture_pages[self.wizard.step].refresh_views()
            self._update_errors(self.wizard.step)
        self._refresh_robot()
        self._refresh_nav()

    def _on_step(self, step: str) -> None:
        i = STEPS.index(step)
        self.pages.setCurrentIndex(i)
        self.step_list.setCurrentRow(i)
        self.title.setText(f"Step {i + 1} of {len(STEPS)}: {TITLES[step]}")
        self.key_label.setVisible(self.cell is not None and (step == BOARD or step in CAPTURE))
        if step in CAPTURE:
            self.capture_pages[step].refresh_views()
        if step == ROBOT:
            self.update_tool()
            self._refresh_robot()
            self._robot_view_changed(self.robot_page.view_combo.currentText())
            if self._real_probe() and self.probe.is_connected:
                self._tcp_timer.start()
        else:
            self._tcp_timer.stop()
            self._end_freedrive()
        if step == RESULTS:
            self.results_page.refresh()
            if self.wizard.result is None:
                self.compute()
        self._refresh_nav()
        self.start_live()

    def _refresh_nav(self) -> None:
        why = self.wizard.blocker()
        last = self.wizard.step == RESULTS
        self.next_button.setEnabled(not last and (not why or self.override_check.isChecked()))
        self.back_button.setEnabled(self.wizard.step != BOARD)
        self.blocker_label.setText(f"Next is disabled: {why}" if why and not last else "")

    def _next(self) -> None:
        try:
            self.wizard.next(override=self.override_check.isChecked())
        except ValueError as exc:
            self.blocker_label.setText(str(exc))

    def _back(self) -> None:
        self.wizard.back()

    def close_workers(self) -> None:
        """Stop the live loop and wait for every job (window closing, test teardown)."""
        self._closed = True
        self.stop_live()
        self._tcp_timer.stop()
        if self._real_probe():
            self._end_freedrive()
        for job in list(self._jobs):
            job.wait()
        self._jobs.clear()
        if self._real_probe() and self.probe.is_connected:
            self.probe.disconnect()
        if self.source is not None and self.source is not self.cell and hasattr(self.source, "close"):
            self.source.close()
        if self.pose_view is not None:
            self.pose_view.close_view()

    def closeEvent(self, event) -> None:  # noqa: N802 - Qt override
        self.close_workers()
        super().closeEvent(event)

    def hideEvent(self, event) -> None:  # noqa: N802 - Qt override
        # also when the main window closes or another tab is shown: no live work while unseen
        self.stop_live()
        for job in list(self._jobs):
            job.wait()
        super().hideEvent(event)

    def showEvent(self, event) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        self.start_live()


def simulated_wizard(
    folder: str | Path, scale: float = 0.4, seed: int = 0, heated: bool = True, cfg: Any = None
) -> tuple[CalibrationWizard, Any]:
    """A wizard (resumed if ``folder`` holds one) over the simulated calibration cell, and that cell."""
    from thermoteach_app.core.calibration.board import ChessboardModel
    from thermoteach_app.core.calibration.coverage import nominal_camera
    from thermoteach_app.core.calibration.guided import NOMINAL_HFOV_DEG
    from thermoteach_app.core.calibration.simulated_cell import SimulatedCalibrationCell
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    rig = default_rig(depth_scale=scale, rgb_scale=scale)
    board = ChessboardModel()
    nominal = {
        name: nominal_camera(cam.width, cam.height, NOMINAL_HFOV_DEG[name], name)
        for name, cam in (("rgb", rig.rgb_camera), ("thermal", rig.thermal_camera))
    }
    wizard = CalibrationWizard.open(folder, board, rig.depth_camera, nominal, cfg)
    return wizard, SimulatedCalibrationCell(rig, board, seed, heated)


def real_wizard(folder: str | Path, source: Any, cfg: Any = None) -> CalibrationWizard:
    """A wizard (resumed if ``folder`` holds one) over a connected real sensor head.

    ``source`` is a connected
    :class:`~thermoteach_app.core.calibration.real_source.RealCalibrationSource`: the 3D
    sensor's factory model defines the sensor frame, and the nominal RGB and thermal cameras
    for the coverage come from its image sizes and the lenses' usual fields of view.
    """
    from thermoteach_app.core.calibration.board import ChessboardModel
    from thermoteach_app.core.calibration.coverage import nominal_camera
    from thermoteach_app.core.calibration.guided import NOMINAL_HFOV_DEG

    nominal = {
        name: nominal_camera(*source.image_size(name), NOMINAL_HFOV_DEG[name], name)
        for name in ("rgb", "thermal")
    }
    return CalibrationWizard.open(folder, ChessboardModel(), source.depth_camera, nominal, cfg)


__all__ = ["CalibrationWizardWidget", "real_wizard", "simulated_wizard"]
