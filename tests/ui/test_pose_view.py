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
    nominal = {"rgb": nominal_camera(512, 410, 60.0, "rgb"), "thermal": nominal_camera(320, 256, 45.0, "thermal")}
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
