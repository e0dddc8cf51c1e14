"""End to end on the real main window (Xvfb): a simulated take, pick, nudge, undo, redo, export URScript.

The exported program is compared with the core's export of the same edited path.
"""

import re

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from tests.support.sim import small_cell_spec
from thermoteach_app.core.path_edit import export_path, with_robot
from thermoteach_app.core.robot.editing import nudge_directions
from thermoteach_app.core.robot.path import CONTACT
from thermoteach_app.core.robot.pathjson import load_robot_path
from thermoteach_app.core.session import LiveSession
from thermoteach_app.ui.settings import RobotSettings

pytestmark = [pytest.mark.gui3d, pytest.mark.slow]

MOVE = re.compile(r"^\s*movel\(p\[([^\]]+)\]", re.MULTILINE)


def test_take_pick_nudge_undo_redo_export(qtbot, make_window, dialogs, tmp_path):
    from thermoteach_app.ui.path_view import PathView3D

    window = make_window(LiveSession(None), sessions_root=tmp_path / "sessions", view_factory=PathView3D)
    window.resize(1400, 850)
    spec = small_cell_spec()
    # the preview's factory makes a fresh cell, as the app's does: the window closes the
    # preview's sensor when the take replaces it, and reopens the preview after the take
    first = [spec]
    with qtbot.waitSignal(window.source_opened, timeout=60000):
        window.open_source(lambda: first.pop() if first else small_cell_spec(), spec.description)
    window.controls.stroke_box.setCurrentIndex(window.controls.stroke_box.findData("line"))
    window.controls.speed_box.setValue(50.0)
    qtbot.waitUntil(lambda: window.session.frames_published >= 1, timeout=30000)
    with qtbot.waitSignal(window.take_processed, timeout=300000) as blocker:
        assert window.start_recording()
    result = blocker.args[0]
    assert result is not None and result.robot_path is not None, dialogs
    assert window.tabs.currentWidget() is window.edit_page
    # the looping preview comes back after the take (as in test_teaching's end-to-end test)
    qtbot.waitUntil(lambda: window.session.sensor is not None and not window.is_opening, timeout=60000)
    page, edit = window.edit_page, window.path_edit
    view = page.view
    assert edit is not None and view.edit is edit
    planned = edit.path
    qtbot.waitUntil(lambda: view.plotter.interactor.isVisible(), timeout=5000)
    qtbot.wait(100)

    # pick a contact waypoint in the middle of the stroke by clicking on it in the 3D view
    contact = np.flatnonzero(planned.kinds == CONTACT)
    i = int(contact[len(contact) // 2])
    target = view.plotter.interactor
    x, y = view.screen_points()[i]
    qtbot.mouseClick(target, Qt.MouseButton.LeftButton, pos=QPoint(int(round(x)), int(round(y))))
    assert edit.selection == (i,) or (len(edit.selection) == 1 and abs(edit.selection[0] - i) <= 1)
    i = edit.selection[0]

    # nudge it across the path with the arrow key in the view: one undo step, autosaved
    qtbot.keyClick(target, Qt.Key.Key_Up)
    across = nudge_directions(planned)["tangent"][i]
    np.testing.assert_allclose(edit.path.positions_m[i] - planned.positions_m[i], 0.5e-3 * across, atol=1e-9)
    nudged = edit.path
    session = window.teach_session
    qtbot.waitUntil(lambda: not window.autosaver.busy, timeout=10000)  # saved on a worker thread
    np.testing.assert_allclose(load_robot_path(session.robot_path_file).positions_m, nudged.positions_m, atol=1e-9)
    assert page.undo_stack.count() == 1

    # undo and redo with the keyboard (the shortcuts of the Edit page: its focus, an active window)
    window.activateWindow()
    target.setFocus()
    qtbot.waitUntil(lambda: window.isActiveWindow() and target.hasFocus(), timeout=5000)
    qtbot.keyClick(target, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_array_equal(edit.path.positions_m, planned.positions_m)
    qtbot.waitUntil(lambda: not window.autosaver.busy, timeout=10000)
    np.testing.assert_allclose(load_robot_path(session.robot_path_file).positions_m, planned.positions_m, atol=1e-9)
    qtbot.keyClick(
        target, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier
    )
    np.testing.assert_array_equal(edit.path.positions_m, nudged.positions_m)

    # export URScript for a tool 120 mm along the flange axis at 30 mm/s
    robot = RobotSettings(tcp=(0.0, 0.0, 0.12, 0.0, 0.0, 0.0), contact_speed_mm_s=30.0)
    window.set_robot_settings(robot)
    dialog = window.open_export_dialog()
    assert dialog is not None
    dialog.name_edit.setText("first path")
    assert dialog.save_button.isEnabled(), dialog.check_label.text()
    dialog.save()
    (written,) = dialog.written
    assert written == session.exports_dir / "first_path.script" and not dialog.isVisible()
    text = written.read_text()
    core = export_path(
        with_robot(edit.path, "ur5e", robot.tcp), tmp_path / "core.script", "urscript", "first path", robot.limits()
    )
    assert text == core[0].read_text()
    exported = np.array([[float(v) for v in m.split(",")] for m in MOVE.findall(text)])
    np.testing.assert_allclose(exported, np.round(edit.path.pose_vectors[1:], 6), atol=1.5e-6)
    assert "exported urscript" in session.log_file.read_text()
    assert dialogs == []
