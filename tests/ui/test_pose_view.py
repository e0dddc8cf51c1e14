"""The calibration wizard's 3D view of board poses and camera pyramids (gui3d: under Xvfb)."""

import numpy as np
import pytest

pytestmark = pytest.mark.gui3d


def test_pose_view_draws_the_scene_in_place(qtbot):
    from thermoteach_app.core.calibration.poses3d import PoseScene
    from thermoteach_app.ui.calibration_wizard.pose_view import PoseView3D

    view = PoseView3D()
    qtbot.addWidget(view)
    view.resize(400, 400)
    view.show()
    qtbot.waitExposed(view)
    try:
        rng = np.random.default_rng(0)
        frustum = rng.uniform(-0.5, 0.5, (8, 2, 3))
        boards = {f"v{k}": rng.uniform(-0.3, 0.3, (4, 3)) + [0, 0, 1] for k in range(3)}
        actors = dict(view.plotter.renderer.actors)
        view.show_scene(PoseScene({"sensor": frustum}, boards), latest="v2")
        assert view.frustum_actors["sensor"].visibility and not view.frustum_actors["rgb"].visibility
        np.testing.assert_allclose(view.frustums["sensor"].points, frustum.reshape(-1, 3))
        assert view.frustums["sensor"].n_lines == 8
        assert view.boards.n_cells == 3 and view.board_lines.n_lines == 12
        np.testing.assert_allclose(view.latest.points.reshape(-1, 2, 3)[:, 0], boards["v2"])
        assert "3 board pose(s)" in view.caption.text() and "once computed" in view.caption.text()
        view.show_scene(PoseScene({"sensor": frustum, "rgb": frustum + 0.1}, {}), latest=None)
        assert view.frustum_actors["rgb"].visibility and not view.board_actor.visibility
        assert not view.latest_actor.visibility
        assert dict(view.plotter.renderer.actors) == actors  # no actor rebuilt
    finally:
        view.close_view()


def test_the_wizard_shows_the_views_taken_beside_its_steps(qtbot, tmp_path):
    from thermoteach_app.core.calibration.coverage import nominal_camera
    from thermoteach_app.core.calibration.simulate import simulated_session
    from thermoteach_app.core.calibration.wizard import CalibrationWizard
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget
    from thermoteach_app.ui.calibration_wizard.pose_view import PoseView3D

    session, rig = simulated_session(3, seed=2, rgb_scale=0.4, depth_scale=0.4)
    for vid in session.views:
        session.detections(vid)
    nominal = {
        "rgb": nominal_camera(512, 410, 60.0, "rgb"),
        "thermal": nominal_camera(320, 256, 45.0, "thermal"),
    }
    wizard = CalibrationWizard(tmp_path / "w", session.board, rig.depth_camera, nominal)
    wizard.session = session
    w = CalibrationWizardWidget(wizard, None, None, live=False, pose_view_factory=PoseView3D)
    qtbot.addWidget(w)
    w.resize(1300, 700)
    w.show()
    qtbot.waitExposed(w)
    try:
        w.refresh_poses()
        found = [v for v in session.views if session.detections(v).board3d.T_sensor_board is not None]
        assert w.pose_view.boards.n_cells == len(found) >= 2
        last = list(session.views)[-1]
        np.testing.assert_allclose(
            w.pose_view.latest.points.reshape(-1, 2, 3)[:, 0], wizard.pose_scene().boards[last]
        )
    finally:
        w.close_workers()


def test_the_simulated_board_is_moved_by_dragging_its_handle(qtbot, tmp_path):
    """Mouse events on the 3D view (VTK's interactor): pressing the x arrow of the live board's
    handle and dragging moves the simulated board along the 3D sensor's x, nothing else; the
    handle then sits at the board's new centre."""
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard
    from thermoteach_app.ui.calibration_wizard.pose_view import PoseView3D

    wizard, cell = simulated_wizard(tmp_path / "w", scale=0.3, seed=1)
    w = CalibrationWizardWidget(wizard, cell, live=False, pose_view_factory=PoseView3D)
    qtbot.addWidget(w)
    w.resize(1400, 800)
    w.show()
    qtbot.waitExposed(w)
    try:
        w.analyse_now()
        view = w.pose_view
        assert view.live_actor.visibility and view.handle is not None
        np.testing.assert_allclose(view.live_actor.user_matrix, cell.T_sensor_board.matrix)
        before = cell.T_sensor_board.matrix.copy()
        ren, iren = view.plotter.renderer, view.plotter.iren.interactor

        def display(p):
            ren.SetWorldPoint(*p, 1.0)
            ren.WorldToDisplay()
            return ren.GetDisplayPoint()[:2]

        def event(name, xy):
            iren.SetEventInformation(int(xy[0]), int(xy[1]), 0, 0, "\0", 0, None)
            iren.InvokeEvent(name)

        b = view.handle._arrows[0].GetBounds()  # the x arrow
        start = np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2])
        a, z = np.array(display(start)), np.array(display(start + [0.1, 0, 0]))
        event("MouseMoveEvent", a)
        event("LeftButtonPressEvent", a)
        for t in np.linspace(0, 1, 5):
            event("MouseMoveEvent", a + t * (z - a))
        event("LeftButtonReleaseEvent", z)
        moved = cell.T_sensor_board.matrix[:3, 3] - before[:3, 3]
        assert moved[0] > 0.005 and abs(moved[1]) < 1e-9 and abs(moved[2]) < 1e-9, moved
        np.testing.assert_allclose(cell.T_sensor_board.rotation, before[:3, :3], atol=1e-12)
        centre = cell.T_sensor_board.apply(wizard.board.outline_m().mean(axis=0)[None])[0]
        np.testing.assert_allclose(view.handle.origin, centre, atol=1e-9)
        # the next live frame is rendered where the board now is
        w.analyse_now()
        np.testing.assert_allclose(view.live_actor.user_matrix, cell.T_sensor_board.matrix)
    finally:
        w.close_workers()
