"""The calibration session's 3D scene: frustums and board outlines against OpenCV's projection."""

import cv2
import numpy as np
import pytest

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.poses3d import board_outline, frustum_segments, pose_scene
from thermoteach_app.core.geometry import CameraModel, Transform


def camera():
    return CameraModel(
        name="rgb", width=640, height=480, fx=600.0, fy=610.0, cx=322.0, cy=238.0, dist=(-0.2, 0.08, 0.001, -0.002, 0.0)
    )


def pose(rvec, t, src, dst):
    m = np.eye(4)
    m[:3, :3] = cv2.Rodrigues(np.asarray(rvec, float))[0]
    m[:3, 3] = t
    return Transform(m, src, dst)


def test_frustum_base_corners_project_onto_the_image_corners():
    cam = camera()
    T_sensor_cam = pose([0.05, -0.2, 0.03], [0.1, -0.02, 0.01], "rgb", "sensor")
    seg = frustum_segments(cam, T_sensor_cam, 0.9)
    assert seg.shape == (8, 2, 3)
    apex, base = seg[0, 0], seg[:4, 1]
    np.testing.assert_allclose(apex, [0.1, -0.02, 0.01], atol=1e-12)
    # back into the camera frame: at depth 0.9, and OpenCV puts them on the image corners
    in_cam = T_sensor_cam.inverse().apply(base)
    np.testing.assert_allclose(in_cam[:, 2], 0.9, atol=1e-9)
    uv, _ = cv2.projectPoints(in_cam, np.zeros(3), np.zeros(3), cam.K, cam.dist_array)
    np.testing.assert_allclose(uv.reshape(-1, 2), [[-0.5, -0.5], [639.5, -0.5], [639.5, 479.5], [-0.5, 479.5]], atol=1e-4)
    # the base's edges close the ring
    np.testing.assert_allclose(seg[4:, 0], base)
    np.testing.assert_allclose(seg[4:, 1], np.roll(base, -1, axis=0))
    with pytest.raises(ValueError, match="positive"):
        frustum_segments(cam, T_sensor_cam, 0.0)


def test_board_outline_and_scene():
    board = ChessboardModel()
    T = pose([0.3, 0.1, 0.0], [-0.1, 0.05, 1.1], "board", "sensor")
    out = board_outline(board, T)
    # the outline is a rectangle of the frame's size, on the board's plane
    w = board.cols * board.square_m + board.square_m + 2 * board.border_m
    h = board.rows * board.square_m + board.square_m + 2 * board.border_m
    np.testing.assert_allclose(np.linalg.norm(out[1] - out[0]), w, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(out[3] - out[0]), h, atol=1e-12)
    normal = T.matrix[:3, 2]
    np.testing.assert_allclose((out - out[0]) @ normal, 0.0, atol=1e-12)
    cam = camera()
    scene = pose_scene(board, cam, {"v1": T, "v2": T}, {"rgb": (cam, pose([0, 0, 0], [0.05, 0, 0], "rgb", "sensor"))})
    assert set(scene.frustums) == {"sensor", "rgb"} and set(scene.boards) == {"v1", "v2"}
    # the frustums reach the boards' distance
    depth = np.linalg.norm(T.apply(board.center_m[None])[0])
    np.testing.assert_allclose(scene.frustums["sensor"][:4, 1, 2], depth, atol=1e-9)
    assert scene.points.shape == (2 * 8 * 2 + 2 * 4, 3)
    empty = pose_scene(board, cam, {})
    assert set(empty.frustums) == {"sensor"} and not empty.boards


def test_the_wizards_scene_puts_the_boards_and_cameras_where_the_simulator_had_them(
    few_views, small_rig, board, computed_session, tmp_path
):
    from thermoteach_app.core.calibration.coverage import nominal_camera
    from thermoteach_app.core.calibration.session import CalibrationView
    from thermoteach_app.core.calibration.wizard import CalibrationWizard

    nominal = {"rgb": nominal_camera(640, 512, 60.0, "rgb"), "thermal": nominal_camera(320, 256, 45.0, "thermal")}
    wizard = CalibrationWizard(tmp_path / "w", board, small_rig.depth_camera, nominal)
    for k, v in enumerate(few_views):
        wizard.session.add_view(CalibrationView(f"v{k}", v.rgb, v.thermal_c, v.intensity, v.depth_m))
    assert wizard.pose_scene().boards == {}  # nothing detected yet: nothing is computed for the view
    for k in range(len(few_views)):
        wizard.session.detections(f"v{k}")
    scene = wizard.pose_scene()
    assert set(scene.frustums) == {"sensor"} and len(scene.boards) == len(few_views)
    for k, v in enumerate(few_views):
        truth = board_outline(board, v.T_sensor_board)
        np.testing.assert_allclose(scene.boards[f"v{k}"], truth, atol=0.003)
    # computed: the RGB and thermal frustums start at the cameras' true optical centres
    session, result, rig = computed_session
    wizard.session, wizard.result = session, result
    scene = wizard.pose_scene()
    assert set(scene.frustums) == {"sensor", "rgb", "thermal"} and len(scene.boards) == len(session.views)
    for name, T in (("rgb", rig.T_rgb_sensor), ("thermal", rig.T_thermal_sensor)):
        centre = T.inverse().apply(np.zeros((1, 3)))[0]
        np.testing.assert_allclose(scene.frustums[name][0, 0], centre, atol=0.003)
