"""The Edit step's tools without a 3D view: keys, undo stack, tools, checks, export, robot settings."""

import numpy as np
import pytest
from PySide6.QtCore import QEvent, Qt
from PySide6.QtGui import QKeyEvent
from PySide6.QtWidgets import QApplication

from tests.support.robot_paths import s_stroke_path, take_of
from thermoteach_app.core.path_edit import PathEditSession, with_robot
from thermoteach_app.core.robot.editing import Nudge, nudge_directions
from thermoteach_app.core.robot.pathjson import load_robot_path
from thermoteach_app.core.robot.urscript import urscript_program
from thermoteach_app.core.teach_processing import EditModel
from thermoteach_app.core.teach_session import TeachSession


@pytest.fixture(scope="module")
def path():
    return s_stroke_path()


@pytest.fixture
def page(qtbot, path, tmp_path):
    from thermoteach_app.ui.edit_page import EditPage

    model = EditModel()
    page = EditPage(model)
    qtbot.addWidget(page)
    page.resize(1000, 600)
    page.show()
    qtbot.waitExposed(page)
    model.set(take_of(path))
    session = TeachSession.create(tmp_path / "sessions")
    edit = PathEditSession(path, session=session)
    page.set_edit(edit)
    yield page, edit
    page.disconnect_model()


def key(widget, k, auto_repeat=False, modifiers=Qt.KeyboardModifier.NoModifier):
    QApplication.sendEvent(widget, QKeyEvent(QEvent.Type.KeyPress, k, modifiers, "", auto_repeat))


def test_arrow_keys_nudge_the_selection_and_a_held_key_is_one_undo_step(page, path):
    page, edit = page
    assert page.step_box.value() == pytest.approx(0.5) and edit.step_m == pytest.approx(0.5e-3)
    edit.select([6])
    assert page.selection_label.text() == "Selection: waypoint 6"
    d = nudge_directions(path)
    key(page, Qt.Key.Key_Right)
    np.testing.assert_allclose(edit.path.positions_m[6] - path.positions_m[6], 0.5e-3 * d["path"][6], atol=1e-9)
    after_one = edit.path.positions_m.copy()
    # a held key: a press and its auto-repeats merge into one undo step
    key(page, Qt.Key.Key_PageUp)
    for _ in range(3):
        key(page, Qt.Key.Key_PageUp, auto_repeat=True)
    assert page.undo_stack.count() == 2 and edit.editor.undo_count == 2
    assert page.undo_stack.text(1).endswith("\N{MULTIPLICATION SIGN}4")
    normal = nudge_directions(edit.path)["normal"][6]
    np.testing.assert_allclose(edit.path.positions_m[6] - after_one[6], 2e-3 * normal, atol=2e-6)
    # a second press (not a repeat) is a step of its own
    key(page, Qt.Key.Key_Up)
    assert page.undo_stack.count() == 3
    assert page.undo_view.model().rowCount() == 4  # "planned path" and the three steps
    page.undo_action.trigger()
    page.undo_action.trigger()
    np.testing.assert_allclose(edit.path.positions_m, after_one, atol=1e-12)
    saved = load_robot_path(edit.session.robot_path_file)  # autosaved after undo too
    np.testing.assert_allclose(saved.positions_m, after_one, atol=1e-9)
    page.redo_action.trigger()
    assert page.undo_stack.index() == 2
    assert [s.toString() for s in page.redo_action.shortcuts()] == ["Ctrl+Shift+Z", "Ctrl+Y"]
    assert page.undo_action.shortcut().toString() == "Ctrl+Z"
    # the step in the toolbar
    page.step_box.setValue(2.0)
    before = edit.path.positions_m[6].copy()
    key(page, Qt.Key.Key_Left)
    assert np.linalg.norm(edit.path.positions_m[6] - before) == pytest.approx(2e-3, rel=1e-3)
    key(page, Qt.Key.Key_Escape)
    assert edit.selection == ()


def test_checks_run_after_each_edit_and_the_list_follows(page):
    page, edit = page
    assert page.failure_list.count() == 0 and page.failures_title.text() == "Failing waypoints: none"
    page.step_box.setValue(5.0)  # 5 mm off the surface: more than the 3 mm the check allows
    edit.select([7])
    key(page, Qt.Key.Key_PageUp)
    assert page.failure_list.count() == 1
    assert page.failure_list.item(0).text().startswith("waypoint 7: off_surface")
    assert page.message_label.text().startswith("waypoint 7 now fails: off_surface")
    assert "1 waypoint(s) fail" in page.summary_label.text()
    page.undo_action.trigger()
    assert page.failure_list.count() == 0
    # clicking a failing waypoint in the list selects it
    key(page, Qt.Key.Key_PageUp)  # redo by hand
    edit.clear_selection()
    page.failure_list.setCurrentRow(0)
    assert edit.selection == (7,)


def test_tools_are_core_commands_one_undo_step_each(page, path):
    page, edit = page
    n = len(path)
    assert not page.run_tool("delete")
    assert "select one or more waypoints" in page.message_label.text()
    edit.select([3, 9])
    assert page.run_tool("trim") and len(edit.path) == 7
    edit.select([2])
    assert page.run_tool("insert") and len(edit.path) == 8 and edit.selection == (3,)
    key(page, Qt.Key.Key_Delete)
    assert len(edit.path) == 7
    assert page.run_tool("smooth") and page.run_tool("resample")
    assert page.undo_stack.count() == 5
    assert [page.undo_stack.text(i) for i in range(3)] == [
        "trim to waypoints 3-9",
        "insert waypoint 3",
        "delete 1 waypoint",
    ]
    while page.undo_stack.canUndo():
        page.undo_stack.undo()
    assert len(edit.path) == n and edit.path is edit.editor.path
    np.testing.assert_array_equal(edit.path.positions_m, path.positions_m)


def test_export_dialog_shows_the_sanitized_name_and_refuses_a_failing_path(qtbot, path, tmp_path):
    from thermoteach_app.ui.robot_dialogs import ExportDialog
    from thermoteach_app.ui.settings import RobotSettings

    bad = Nudge((5,), "normal", 0.02).apply(path)
    dialog = ExportDialog(bad, RobotSettings(), tmp_path)
    qtbot.addWidget(dialog)
    assert not dialog.save_button.isEnabled()
    assert dialog.check_label.text().startswith("\N{BALLOT X} Export refused: 1 of")
    assert dialog.failure_list.count() >= 1 and "off_surface" in dialog.failure_list.item(0).text()
    dialog.save()
    assert dialog.written == [] and not list(tmp_path.iterdir())

    robot = RobotSettings(model="ur5e", tcp=(0.0, 0.0, 0.12, 0.0, 0.0, 0.0), contact_speed_mm_s=30.0)
    dialog = ExportDialog(path, robot, tmp_path)
    qtbot.addWidget(dialog)
    dialog.name_edit.setText("glue pass #2")
    assert dialog.sanitized_label.text().startswith("glue_pass__2")
    assert dialog.file_edit.text() == str(tmp_path / "glue_pass__2.script")
    assert dialog.tcp_edit.tcp()[2] == pytest.approx(0.12) and dialog.save_button.isEnabled()
    dialog.save()
    assert dialog.written == [tmp_path / "glue_pass__2.script"]
    expected = urscript_program(with_robot(path, "ur5e", robot.tcp), "glue pass #2", limits=robot.limits())
    assert dialog.written[0].read_text() == expected
    assert "set_tcp(p[0.000000, 0.000000, 0.120000," in expected and "v=0.03000" in expected
    # JSON, and a zero TCP is said
    dialog = ExportDialog(path, RobotSettings(), tmp_path)
    qtbot.addWidget(dialog)
    assert "TCP is zero" in dialog.tcp_note.text()
    dialog.format_box.setCurrentIndex(dialog.format_box.findData("json"))
    assert dialog.file_edit.text().endswith("thermoteach_path.json")
    dialog.save()
    np.testing.assert_allclose(load_robot_path(dialog.written[0]).positions_m, path.positions_m, atol=1e-9)


def test_robot_settings_are_saved_and_never_default_to_a_tcp(qtbot):
    from PySide6.QtCore import QSettings

    from thermoteach_app.ui.robot_dialogs import RobotSettingsDialog
    from thermoteach_app.ui.settings import ROBOT_TCP, RobotSettings, load_robot_settings, save_robot_settings

    d = load_robot_settings()
    assert d == RobotSettings() and d.tcp is None and not d.tcp_configured
    assert d.first_run_percent == 25.0 and d.limits().contact_speed_m_s == pytest.approx(0.05)
    r = RobotSettings("ur10e", "ur-rtde", "10.1.2.3", (0.0, 0.01, 0.2, 0.0, 0.0, 1.0), 40.0, 20.0)
    save_robot_settings(r)
    assert load_robot_settings() == r
    QSettings().setValue(ROBOT_TCP, "1,2,nan")
    assert load_robot_settings().tcp is None
    dialog = RobotSettingsDialog(r)
    qtbot.addWidget(dialog)
    got = dialog.robot()
    assert got.model == "ur10e" and got.host == "10.1.2.3"
    np.testing.assert_allclose(got.tcp, r.tcp, atol=1e-5)
    dialog.tcp_edit.set_tcp(None)
    assert dialog.robot().tcp is None  # all zero is "not set"


def test_autosave_runs_off_the_gui_thread_coalesced_and_flushes(qtbot, path, tmp_path):
    from thermoteach_app.ui.autosave import AutosaveWorker

    session = TeachSession.create(tmp_path)
    edit = PathEditSession(path, session=session)
    saver = AutosaveWorker(edit)
    assert not edit.autosave
    edit.select([4])
    for _ in range(5):  # a burst of edits: one save runs, the rest are saved together after it
        edit.execute(edit.nudge_command("path", 1))
    assert saver.busy
    qtbot.waitUntil(lambda: not saver.busy, timeout=10000)
    assert 1 <= edit.saves <= 2 and not edit.dirty
    np.testing.assert_allclose(load_robot_path(session.robot_path_file).positions_m, edit.path.positions_m, atol=1e-9)
    edit.execute(edit.nudge_command("path", 1))
    saver.flush()  # the window closes: nothing left unsaved, no thread left running
    assert not saver.busy and not edit.dirty
    np.testing.assert_allclose(load_robot_path(session.robot_path_file).positions_m, edit.path.positions_m, atol=1e-9)
