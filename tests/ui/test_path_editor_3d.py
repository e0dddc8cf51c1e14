"""The 3D path editor under Xvfb: picking, keys in the view, in-place updates, the arm and its playback."""

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from tests.support.robot_paths import s_stroke_path, take_of
from thermoteach_app.core.path_edit import PathEditSession
from thermoteach_app.core.robot.editing import nudge_directions
from thermoteach_app.core.teach_processing import EditModel

pytestmark = pytest.mark.gui3d


@pytest.fixture(scope="module")
def path():
    return s_stroke_path()


@pytest.fixture
def editor(qtbot, path, tmp_path):
    import pyvista

    from thermoteach_app.core.teach_session import TeachSession
    from thermoteach_app.ui.edit_page import EditPage
    from thermoteach_app.ui.path_view import PathView3D

    model = EditModel()
    with pyvista.VtkErrorCatcher(raise_errors=True):
        page = EditPage(model, view_factory=PathView3D)
        qtbot.addWidget(page)
        page.resize(1100, 700)
        page.show()
        qtbot.waitExposed(page)
        model.set(take_of(path))
        edit = PathEditSession(path, session=TeachSession.create(tmp_path / "s"))
        page.set_edit(edit)
        qtbot.wait(50)
        yield page, edit
        page.disconnect_model()


def screen_pos(view, i):
    x, y = view.screen_points()[i]
    return QPoint(int(round(x)), int(round(y)))


def test_click_selects_shift_extends_and_ctrl_drag_boxes(qtbot, editor):
    page, edit = editor
    view = page.view
    target = view.plotter.interactor
    qtbot.mouseClick(target, Qt.MouseButton.LeftButton, pos=screen_pos(view, 8))
    assert edit.selection == (8,)
    qtbot.mouseClick(target, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier, screen_pos(view, 11))
    assert edit.selection == (8, 11)
    np.testing.assert_allclose(view.marker.points, edit.path.positions_m[[8, 11]])
    assert view.marker_actor.visibility
    # a box around waypoints 3 to 5 (Ctrl-drag), then Shift adds another box
    pts = view.screen_points()
    lo, hi = pts[3:6].min(axis=0) - 3, pts[3:6].max(axis=0) + 3
    inside = np.flatnonzero(np.all((pts >= lo) & (pts <= hi), axis=1))
    ctrl = Qt.KeyboardModifier.ControlModifier
    qtbot.mousePress(target, Qt.MouseButton.LeftButton, ctrl, QPoint(int(lo[0]), int(lo[1])))
    qtbot.mouseMove(target, QPoint(int(hi[0]), int(hi[1])))
    qtbot.mouseRelease(target, Qt.MouseButton.LeftButton, ctrl, QPoint(int(hi[0]), int(hi[1])))
    assert set(range(3, 6)) <= set(edit.selection) and edit.selection == tuple(inside)
    # a click on empty background clears the selection
    qtbot.mouseClick(target, Qt.MouseButton.LeftButton, pos=QPoint(5, target.height() - 5))
    assert edit.selection == ()


def test_keys_in_the_view_nudge_and_update_the_actors_in_place(qtbot, editor, path):
    from thermoteach_app.ui.path_view import FAIL_RGB, PASS_RGB

    page, edit = editor
    view = page.view
    actors = dict(view.plotter.renderer.actors)
    meshes = (view.cloud, view.waypoints, view.path_line, view.axes_mesh, view.marker)
    cloud_points = view.cloud.points.copy()
    assert view.axes_mesh.n_cells == len(path)  # one tool-axis segment per waypoint
    np.testing.assert_allclose(
        view.axes_mesh.points[1::2], path.positions_m - 0.012 * path.tool_axes, atol=1e-12
    )
    edit.select([7])
    target = view.plotter.interactor
    qtbot.keyClick(target, Qt.Key.Key_Right)
    step = 0.5e-3 * nudge_directions(path)["path"][7]
    np.testing.assert_allclose(view.waypoints.points[7], path.positions_m[7] + step, atol=1e-9)
    page.step_box.setValue(5.0)
    qtbot.keyClick(target, Qt.Key.Key_PageUp)  # 5 mm off the surface: fails
    assert tuple(view.waypoint_colours()[7]) == FAIL_RGB and view.failing_actor.visibility
    assert page.failure_list.count() == 1
    page.undo_action.trigger()
    assert tuple(view.waypoint_colours()[7]) == PASS_RGB and not view.failing_actor.visibility
    assert dict(view.plotter.renderer.actors) == actors  # no actor rebuilt
    assert (view.cloud, view.waypoints, view.path_line, view.axes_mesh, view.marker) == meshes
    np.testing.assert_array_equal(view.cloud.points, cloud_points)  # the cloud is left alone


def test_the_arm_follows_the_playback_slider(qtbot, editor, path):
    from thermoteach_app.core.robot.interpolate import tcp_matrix
    from thermoteach_app.core.robot.kinematics import forward_kinematics

    page, edit = editor
    view = page.view
    bar = page.playback
    assert bar.play_button.isEnabled()
    traj = path.trajectory(page.limits)
    assert bar.duration_s == pytest.approx(traj.duration_s)
    bar.seek(0.5 * traj.duration_s)
    q = traj.sample([bar.time_s])[0]
    np.testing.assert_allclose(view.arm_pose, q)
    assert view.arm_actor.visibility and view.layer_boxes["robot"].isChecked()
    flange = forward_kinematics(path.model, q) @ tcp_matrix(path.tcp)
    np.testing.assert_allclose(view.arm_line.points[-1], flange[:3, 3], atol=1e-9)
    # at the end of the trajectory the TCP is on the last waypoint
    bar.seek(traj.duration_s)
    end = forward_kinematics(path.model, view.arm_pose) @ tcp_matrix(path.tcp)
    np.testing.assert_allclose(end[:3, 3], path.positions_m[-1], atol=1e-6)
    with qtbot.waitSignal(bar.pose, timeout=3000):
        bar.seek(0.0)
        bar.play()
    assert bar.timer.isActive()
    bar.stop()
    assert not bar.timer.isActive()
    # an edit invalidates the trajectory
    edit.select([5])
    page.nudge("path", 1)
    assert bar.time_s == 0.0 and bar._trajectory is None
    image = view.plotter.screenshot(return_img=True)
    assert image.std() > 1.0


def test_a_drag_moves_the_waypoint_onto_the_surface_under_the_pointer_in_one_undo_step(qtbot, editor, path):
    from thermoteach_app.ui import picking

    page, edit = editor
    view = page.view
    target = view.plotter.interactor
    cloud = np.asarray(view.scene.object_points_m)
    w, h = target.width(), target.height()
    # the destination: an object point about 6 mm beside waypoint 8, where the pointer is released
    d = np.linalg.norm(cloud - path.positions_m[8], axis=1)
    dest_point = cloud[np.argmin(np.abs(d - 0.006))]
    dest_xy = picking.project(dest_point[None], view.world_to_ndc(), w, h)[0]
    dest = QPoint(int(round(dest_xy[0])), int(round(dest_xy[1])))
    start = screen_pos(view, 8)
    qtbot.mousePress(target, Qt.MouseButton.LeftButton, pos=start)
    qtbot.mouseMove(target, (start + dest) / 2)
    qtbot.mouseMove(target, dest)
    qtbot.mouseRelease(target, Qt.MouseButton.LeftButton, pos=dest)
    assert edit.selection == (8,)
    moved = edit.path.positions_m[8]
    # on the object: one of its points, drawn within 2 px of the release point (the cloud is
    # dense there), on the front surface (within the depth band of the nearest point drawn there)
    assert np.min(np.linalg.norm(cloud - moved, axis=1)) < 1e-9
    xy = picking.project(np.vstack([cloud, moved]), view.world_to_ndc(), w, h)
    assert np.hypot(xy[-1, 0] - dest.x(), xy[-1, 1] - dest.y()) <= 2.0
    under = np.hypot(xy[:-1, 0] - dest.x(), xy[:-1, 1] - dest.y()) <= 2.0
    cam = np.asarray(view.plotter.camera_position[0])
    band = picking.SURFACE_DEPTH_BAND_M
    assert np.linalg.norm(moved - cam) <= np.linalg.norm(cloud[under] - cam, axis=1).min() + band + 1e-3
    assert np.linalg.norm(moved - dest_point) < 2e-3
    np.testing.assert_array_equal(np.delete(edit.path.positions_m, 8, axis=0), np.delete(path.positions_m, 8, axis=0))
    np.testing.assert_allclose(view.waypoints.points[8], moved)
    # the whole drag is one step of the history
    assert page.undo_stack.count() == 1 and page.undo_stack.text(0) == "drag waypoint 8"
    page.undo_action.trigger()
    np.testing.assert_array_equal(edit.path.positions_m, path.positions_m)
    # a press and release on a waypoint without moving selects it (no edit)
    qtbot.mouseClick(target, Qt.MouseButton.LeftButton, pos=screen_pos(view, 11))
    assert edit.selection == (11,) and page.undo_stack.index() == 0
