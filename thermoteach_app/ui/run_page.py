"""The Run step: the path on the simulated arm in 3D, or on a real UR after a confirmation.

A view over the :class:`~thermoteach_app.core.teach_processing.EditModel`, the path under edit
(:class:`~thermoteach_app.core.path_edit.PathEditSession`), the
:class:`~thermoteach_app.core.cell_status.CellStatus` and the robot settings. The arm is a
core :class:`~thermoteach_app.core.robot.base.Robot` (``SimulatedUR``, or ``URRtdeRobot`` for
a real arm) run by a :class:`~thermoteach_app.ui.workers.TaskWorker`; :meth:`RunPage.stop`
calls the backend's ``stop`` from the GUI thread at once.

Safety, in this order: a path failing its checks is never sent (the button is off and the
backend refuses it too); a real run needs a TCP set in the robot settings and a confirmation
that shows the address, model, TCP and speed; the first run of a path goes at 25 % speed by
default (the backends cap it as well); Stop (and Esc while a run is active) is always on the
page; a protective stop, an emergency stop or a lost connection ends the run with what
happened, and nothing is retried.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QMessageBox,
    QPushButton,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app.core.cell_status import CellStatus
from thermoteach_app.core.path_edit import PathEditSession, with_robot
from thermoteach_app.core.robot.errors import PathCheckError, ProtectiveStopError, RobotConnectionError
from thermoteach_app.core.session import error_message
from thermoteach_app.core.teach_processing import EditModel
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.robot_dialogs import tcp_text
from thermoteach_app.ui.settings import RobotSettings
from thermoteach_app.ui.workers import TaskWorker

#: Least time between two redraws of the arm during a run (s): states come at 50 Hz, and a
#: slow (software) renderer must not let them pile up in the event queue.
POSE_PERIOD_S = 0.04

#: Run states shown on the page: state -> (text, style property).
STATES = {
    "idle": ("idle", "ok"),
    "connecting": ("connecting\N{HORIZONTAL ELLIPSIS}", "busy"),
    "moving": ("moving", "busy"),
    "done": ("done: the path ran to its end", "ok"),
    "stopped": ("stopped by the operator", "warn"),
    "protective_stop": ("PROTECTIVE STOP", "error"),
    "emergency_stop": ("EMERGENCY STOP", "error"),
    "disconnected": ("connection lost", "error"),
    "error": ("failed", "error"),
}


def default_robot_factory(robot: RobotSettings, on_state: Callable[[Any], None]) -> Any:
    """The core backend for the settings: a real-time ``SimulatedUR`` or a ``URRtdeRobot``.

    The app applies its own first-run speed (the page's speed field), so the backends' cap
    is lifted to it here; they still refuse a failing path.
    """
    scale = robot.first_run_percent / 100.0
    if robot.backend == "simulated":
        from thermoteach_app.core.robot.simulated import SimulatedUR

        return SimulatedUR(robot.model, robot.limits(), on_state=on_state, first_run_speed_scale=scale)
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot

    return URRtdeRobot(robot.host, robot.limits(), first_run_speed_scale=scale)


class RunPage(QWidget):
    """The robot, the path's state, Run and an always-visible Stop, and (with a view) the arm in 3D.

    Parameters
    ----------
    model, status:
        The take and the cell's status.
    view_factory:
        Builds a 3D view (``view_factory(model, parent)``) that shows the arm; None: no view.
    robot_factory:
        ``robot_factory(settings, on_state)`` builds the backend (tests give a fake).

    Signals
    -------
    run_finished(str)
        The run ended: its final state (``done``, ``stopped``, ``protective_stop``, ...).
    running_changed(bool)
        A run started (True) or ended.
    """

    run_finished = Signal(str)
    running_changed = Signal(bool)

    def __init__(
        self,
        model: EditModel,
        status: CellStatus,
        parent: QWidget | None = None,
        view_factory: Callable[..., QWidget] | None = None,
        robot_factory: Callable[[RobotSettings, Callable[[Any], None]], Any] = default_robot_factory,
    ) -> None:
        super().__init__(parent)
        self.model, self.status = model, status
        self.edit: PathEditSession | None = None
        self.robot_settings = RobotSettings()
        self.robot_factory = robot_factory
        self.robot: Any = None
        self.state = "idle"
        self._task: TaskWorker | None = None
        self._last_state: Any = None
        self._last_pose_s = 0.0
        self._runs_done: set[bytes] = set()
        self.show_dialogs = True
        title = QLabel("Run")
        title.setObjectName("pageTitle")
        self.robot_label = QLabel()
        self.robot_label.setWordWrap(True)
        self.path_label = QLabel()
        self.path_label.setWordWrap(True)
        self.failure_list = QListWidget()
        self.failure_list.setObjectName("runFailures")
        self.failure_list.setMaximumHeight(120)
        self.speed_box = QDoubleSpinBox()
        self.speed_box.setObjectName("runSpeed")
        self.speed_box.setRange(1.0, 100.0)
        self.speed_box.setSuffix(" % of the planned speed")
        self.speed_box.setValue(self.robot_settings.first_run_percent)
        self.run_button = QPushButton("\N{BLACK RIGHT-POINTING TRIANGLE}  Run")
        self.run_button.setObjectName("runButton")
        self.run_button.setMinimumHeight(44)
        self.run_button.clicked.connect(self.start_run)
        self.stop_button = QPushButton("\N{BLACK SQUARE}  STOP   (Esc)")
        self.stop_button.setObjectName("stopButton")
        self.stop_button.setMinimumHeight(44)
        self.stop_button.setStyleSheet(
            "QPushButton#stopButton { background: #c62828; color: white; font-weight: bold; font-size: 15px; }"
        )
        self.stop_button.clicked.connect(self.stop)
        self.state_label = QLabel()
        self.state_label.setObjectName("runState")
        self.state_label.setWordWrap(True)
        self.message_label = QLabel()
        self.message_label.setWordWrap(True)
        self.message_label.setObjectName("pageNote")
        self.settings_button = QPushButton("Robot settings\N{HORIZONTAL ELLIPSIS}")

        speed_row = QHBoxLayout()
        speed_row.addWidget(QLabel("Speed"))
        speed_row.addWidget(self.speed_box, 1)
        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button, 1)
        buttons.addWidget(self.stop_button, 1)
        side = QWidget()
        side_layout = QVBoxLayout(side)
        side_layout.setContentsMargins(12, 8, 12, 8)
        side_layout.addWidget(title)
        side_layout.addWidget(self.robot_label)
        side_layout.addWidget(self.settings_button)
        side_layout.addWidget(self.path_label)
        side_layout.addWidget(self.failure_list)
        side_layout.addLayout(speed_row)
        side_layout.addLayout(buttons)
        side_layout.addWidget(self.state_label)
        side_layout.addWidget(self.message_label)
        side_layout.addStretch(1)
        self.view: QWidget | None = None
        layout = QHBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        if view_factory is not None:
            self.view = view_factory(model, self)
            self.view.editable = False  # type: ignore[attr-defined]
            self.view.hint_label.setText("")  # type: ignore[attr-defined]
            self.view.set_layer("robot", True)  # type: ignore[attr-defined]
            splitter = QSplitter(Qt.Orientation.Horizontal)
            splitter.addWidget(self.view)
            splitter.addWidget(side)
            splitter.setStretchFactor(0, 3)
            splitter.setStretchFactor(1, 1)
            splitter.setSizes([1000, 420])
            layout.addWidget(splitter)
        else:
            layout.addWidget(side)
        bind(self, model.changed, self.refresh)
        bind(self, status.changed, self.refresh)
        self._set_state("idle")
        self.refresh()

    # -- models ----------------------------------------------------------------------------
    def set_edit(self, edit: PathEditSession | None) -> None:
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
        self.edit = edit
        if edit is not None:
            bind(self, edit.changed, self._on_path_changed)
        set_view_edit = getattr(self.view, "set_edit", None)
        if callable(set_view_edit):
            set_view_edit(edit)
        self.refresh()

    def set_robot(self, robot: RobotSettings) -> None:
        """The robot settings changed (model, backend, TCP, speeds)."""
        first = robot.first_run_percent != self.robot_settings.first_run_percent
        self.robot_settings = robot
        if first:
            self.speed_box.setValue(robot.first_run_percent)
        self.refresh()

    def _on_path_changed(self, path: Any, report: Any) -> None:
        self.refresh()

    def run_path(self) -> Any:
        """The path as it would run: the edited one, for the settings' arm and TCP."""
        if self.edit is None:
            return None
        r = self.robot_settings
        return with_robot(self.edit.path, r.model, r.tcp if r.tcp_configured else None)

    @property
    def is_running(self) -> bool:
        return self._task is not None

    def refresh(self) -> None:
        r = self.robot_settings
        where = "simulated UR (no hardware)" if r.backend == "simulated" else f"UR at {r.host or '(no address set)'}"
        self.robot_label.setText(
            f"Robot: {r.model.upper()}, {where}\nTCP: {tcp_text(r.tcp)}\n"
            f"Contact speed: {r.contact_speed_mm_s:g} mm/s; a path's first run at {r.first_run_percent:g} %"
        )
        self.run_button.setText(
            "\N{BLACK RIGHT-POINTING TRIANGLE}  Run on the simulated UR"
            if r.backend == "simulated"
            else f"\N{BLACK RIGHT-POINTING TRIANGLE}  Run on the UR at {r.host or '?'}"
        )
        self.failure_list.clear()
        path = self.run_path()
        ok = False
        if path is None:
            self.path_label.setText("No robot path yet.")
        else:
            report = path.check()
            ok = report.ok
            if ok:
                self.path_label.setText(f"The path passes its checks ({len(path)} waypoints): it can run.")
            else:
                self.path_label.setText(
                    f"The path fails its checks and is not sent: {len(report.failing_indices)} waypoint(s) fail. "
                    "Fix them on the Edit step."
                )
                for f in report.failures:
                    self.failure_list.addItem(str(f))
        self.failure_list.setVisible(self.failure_list.count() > 0)
        self.run_button.setEnabled(ok and not self.is_running)
        self.settings_button.setEnabled(not self.is_running)

    def _set_state(self, state: str, detail: str = "") -> None:
        self.state = state
        text, kind = STATES.get(state, (state, "ok"))
        colour = {"ok": "#2e7d32", "busy": "#1565c0", "warn": "#ef6c00", "error": "#c62828"}[kind]
        self.state_label.setText(f"State: <b style='color:{colour}'>{text}</b>" + (f" \N{EM DASH} {detail}" if detail else ""))

    # -- run ---------------------------------------------------------------------------------
    def confirm_real_run(self, path: Any, scale: float) -> bool:
        """Ask before a real arm moves: address, model, TCP and speed (True: go)."""
        r = self.robot_settings
        text = (
            f"The robot will move.\n\nController: {r.host}\nModel: {r.model.upper()}\nTCP: {tcp_text(path.tcp)}\n"
            f"Speed: {scale * 100:.0f} % of the planned speed (contact {r.contact_speed_mm_s * scale:.1f} mm/s)\n"
            f"Waypoints: {len(path)}\n\nKeep the cell clear and a hand on the emergency stop. Run?"
        )
        answer = QMessageBox.question(
            self,
            "Run on the real robot",
            text,
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.Cancel,
            QMessageBox.StandardButton.Cancel,
        )
        return answer in (QMessageBox.StandardButton.Yes, QMessageBox.StandardButton.Ok)

    def start_run(self) -> bool:
        """Run the path (after the checks and, on a real arm, the TCP and a confirmation)."""
        if self.is_running:
            return False
        path = self.run_path()
        r = self.robot_settings
        if path is None:
            return self._refuse("no robot path yet")
        report = path.check()
        if not report.ok:
            return self._refuse(f"the path fails its checks and is not sent: {report.summary()}")
        scale = self.speed_box.value() / 100.0
        real = r.backend != "simulated"
        if real:
            if not r.tcp_configured:
                return self._refuse(
                    "the TCP is not set: set the tool's TCP in Robot settings (a zero TCP would drive the flange "
                    "itself onto the part)"
                )
            if not r.host:
                return self._refuse("no controller address: set it in Robot settings")
            if not self.confirm_real_run(path, scale):
                self.message_label.setText("run cancelled")
                return False
        self._last_state = None
        self._last_pose_s = 0.0
        n = len(path)

        def on_state(state: Any) -> None:  # the worker thread
            self._last_state = state

        robot = self.robot_factory(r, on_state)
        self.robot = robot

        def job(progress: Callable[..., None], cancelled: Callable[[], bool]) -> str:
            if hasattr(robot, "on_state"):
                def relay(state: Any) -> None:
                    on_state(state)
                    progress("moving", max(int(state.waypoint), 0), n)

                robot.on_state = relay
            progress("connecting", 0, n)
            robot.connect()
            progress("moving", 0, n)
            try:
                robot.execute(path, scale)
                return str(robot.state().status)
            finally:
                robot.disconnect()

        task = TaskWorker(job, self)
        task.progressed.connect(self._on_progress)
        task.succeeded.connect(lambda status: self._on_done(task, status))
        task.failed.connect(lambda exc: self._on_failed(task, exc))
        self._task = task
        self.message_label.setText(f"running at {scale * 100:.0f} % speed")
        self._set_state("connecting" if real else "moving")
        self.refresh()
        task.start()
        self.running_changed.emit(True)
        return True

    def _refuse(self, why: str) -> bool:
        self.message_label.setText(f"\N{WARNING SIGN} Not run: {why}")
        return False

    def stop(self) -> None:
        """Stop the arm now (the backend's ``stop``); harmless when nothing runs."""
        robot = self.robot
        if robot is not None and self.is_running:
            robot.stop()
            self.message_label.setText("stop sent to the robot")

    def _on_progress(self, stage: str, done: int, total: int) -> None:
        if stage == "connecting":
            self._set_state("connecting", self.robot_settings.host)
            return
        self._set_state("moving", f"waypoint {done} of {total - 1}")
        st = self._last_state
        set_pose = getattr(self.view, "set_arm_pose", None)
        if time.monotonic() - self._last_pose_s < POSE_PERIOD_S:
            return  # states queued while the arm was drawn are dropped, however fast they come
        if st is not None and callable(set_pose):
            q = st.joints_rad
            if all(math.isfinite(float(v)) for v in q):
                set_pose(q)
        self._last_pose_s = time.monotonic()  # after the redraw: a slow renderer never falls behind

    def _on_done(self, task: TaskWorker, status: str) -> None:
        if task is not self._task:
            return
        self._task = None
        self._set_state(status if status in STATES else "done")
        self.message_label.setText("")
        self.refresh()
        self.running_changed.emit(False)
        self.run_finished.emit(self.state)

    def _on_failed(self, task: TaskWorker, exc: Any) -> None:
        if task is not self._task:
            return
        self._task = None
        message = error_message(exc) if isinstance(exc, BaseException) else str(exc)
        if isinstance(exc, ProtectiveStopError):
            self._set_state("emergency_stop" if "emergency" in message else "protective_stop")
        elif isinstance(exc, RobotConnectionError):
            self._set_state("disconnected")
        elif isinstance(exc, PathCheckError):
            self._set_state("error", "refused by the backend: the path fails its checks")
        else:
            self._set_state("error")
        self.message_label.setText(f"{message} (not retried)")
        self.refresh()
        self.running_changed.emit(False)
        self.run_finished.emit(self.state)

    def wait(self) -> None:
        """Stop a run and wait for its thread (the window closes)."""
        task = self._task
        if task is not None:
            self.stop()
            task.wait()
            self._task = None

    def disconnect_model(self) -> None:
        self.wait()
        unbind(self.model.changed, self.refresh)
        unbind(self.status.changed, self.refresh)
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
        close = getattr(self.view, "close_view", None)
        if callable(close):
            close()
