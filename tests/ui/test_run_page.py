"""The Run step: the simulated arm plays the path; a real arm needs a TCP and a confirmation; Stop; no retry."""

import threading

import numpy as np
import pytest

from tests.support.robot_paths import s_stroke_path, take_of
from thermoteach_app.core.cell_status import CellStatus
from thermoteach_app.core.path_edit import PathEditSession
from thermoteach_app.core.robot.base import RobotState
from thermoteach_app.core.robot.editing import Nudge
from thermoteach_app.core.robot.errors import ProtectiveStopError
from thermoteach_app.core.robot.simulated import SimulatedUR
from thermoteach_app.core.teach_processing import EditModel
from thermoteach_app.ui.settings import RobotSettings

TCP = (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)


class FakeArm:
    """A real-UR stand-in: records calls; ``execute`` blocks until stopped or raises ``error``."""

    def __init__(self, error=None, block=False):
        self.calls, self.error, self.block = [], error, block
        self._stop = threading.Event()
        self._status = "idle"

    def connect(self):
        self.calls.append("connect")

    def disconnect(self):
        self.calls.append("disconnect")

    def execute(self, path, speed_scale):
        self.calls.append(("execute", len(path), speed_scale))
        if self.error is not None:
            raise self.error
        if self.block:
            assert self._stop.wait(10)
            self._status = "stopped"
            return
        self._status = "done"

    def stop(self):
        self.calls.append("stop")
        self._stop.set()

    def state(self):
        return RobotState(0.0, np.zeros(6), np.zeros(6), self._status)


@pytest.fixture(scope="module")
def path():
    return s_stroke_path()


def make_page(qtbot, path, robot, factory):
    from thermoteach_app.ui.run_page import RunPage

    model = EditModel()
    page = RunPage(model, CellStatus(), robot_factory=factory)
    qtbot.addWidget(page)
    model.set(take_of(path))
    page.set_edit(PathEditSession(path))
    page.set_robot(robot)
    return page


def test_the_simulated_arm_runs_the_path_at_the_first_run_speed(qtbot, path):
    arms = []

    def factory(r, on_state):
        arm = SimulatedUR(r.model, r.limits(), time_scale=200.0, on_state=on_state, first_run_speed_scale=1.0)
        arms.append(arm)
        return arm

    page = make_page(qtbot, path, RobotSettings(), factory)
    try:
        assert page.run_button.text().endswith("Run on the simulated UR") and page.run_button.isEnabled()
        assert page.speed_box.value() == 25.0
        assert "TCP: the flange (TCP not set)" in page.robot_label.text()
        with qtbot.waitSignal(page.run_finished, timeout=30000) as done:
            assert page.start_run()
            assert not page.run_button.isEnabled() and page.stop_button.isEnabled()
        assert done.args == ["done"] and "done" in page.state_label.text()
        assert arms[0].last_speed_scale == pytest.approx(0.25)
        assert page.run_button.isEnabled()
    finally:
        page.disconnect_model()


def test_a_failing_path_is_never_sent(qtbot, path):
    arms = []
    page = make_page(qtbot, path, RobotSettings(), lambda r, cb: arms.append(FakeArm()) or arms[-1])
    try:
        page.edit.execute(Nudge((5,), "normal", 0.02))
        assert not page.run_button.isEnabled()
        assert "fails its checks and is not sent" in page.path_label.text()
        assert page.failure_list.count() >= 1
        assert not page.start_run() and arms == []
    finally:
        page.disconnect_model()


def test_a_real_arm_needs_a_tcp_and_a_confirmation_and_is_not_retried(qtbot, path, dialogs):
    arms = []

    def factory(r, on_state):
        arms.append(FakeArm(error=ProtectiveStopError("protective stop on the robot at 10.0.0.5 during the moveL")))
        return arms[-1]

    real = RobotSettings(backend="ur-rtde", host="10.0.0.5")
    page = make_page(qtbot, path, real, factory)
    try:
        assert page.run_button.text().endswith("Run on the UR at 10.0.0.5")
        assert not page.start_run() and "the TCP is not set" in page.message_label.text()
        assert arms == [] and dialogs == []
        page.set_robot(RobotSettings(backend="ur-rtde", host="10.0.0.5", tcp=TCP))
        with qtbot.waitSignal(page.run_finished, timeout=10000) as done:
            assert page.start_run()
        (title, text), = dialogs
        assert title == "Run on the real robot"
        for needle in ("Controller: 10.0.0.5", "Model: UR5E", "TCP: 0.0, 0.0, 100.0 mm", "Speed: 25 %"):
            assert needle in text
        assert done.args == ["protective_stop"] and "PROTECTIVE STOP" in page.state_label.text()
        assert "not retried" in page.message_label.text()
        assert arms[0].calls == ["connect", ("execute", len(path), 0.25), "disconnect"]
        qtbot.wait(200)
        assert len(arms) == 1  # nothing tried again by itself
    finally:
        page.disconnect_model()


def test_stop_calls_the_backend_stop_at_once(qtbot, path):
    arms = []
    robot = RobotSettings(backend="ur-rtde", host="10.0.0.5", tcp=TCP)
    page = make_page(qtbot, path, robot, lambda r, cb: arms.append(FakeArm(block=True)) or arms[-1])
    try:
        with qtbot.waitSignal(page.running_changed):
            assert page.start_run()
        qtbot.waitUntil(lambda: any(isinstance(c, tuple) for c in arms[0].calls), timeout=5000)
        with qtbot.waitSignal(page.run_finished, timeout=10000) as done:
            page.stop_button.click()
        assert "stop" in arms[0].calls and done.args == ["stopped"]
        assert "stopped by the operator" in page.state_label.text()
    finally:
        page.disconnect_model()


def test_the_window_has_an_always_visible_stop_and_esc_while_running(make_window, qtbot, path):
    from PySide6.QtWidgets import QToolButton

    from tests.support.fakes import FakeSensor
    from thermoteach_app.core.session import LiveSession

    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False)
    window.tabs.setCurrentWidget(window.edit_page)
    assert window.findChild(QToolButton, "stopRobotButton").isVisible()  # whatever the step
    assert window.stop_action.shortcut().isEmpty()
    window._on_run_running(True)
    assert window.stop_action.shortcut().toString() == "Esc"
    window._on_run_running(False)
    assert window.stop_action.shortcut().isEmpty()
