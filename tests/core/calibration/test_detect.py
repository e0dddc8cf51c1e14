import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from thermoteach_app.core.calibration import detect as D
from thermoteach_app.core.calibration.board3d import detect_board_3d, fit_plane, kabsch
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.sensors.simulated.chessboard import BoardAppearance, render_thermal


def _truth(cam, pose, board):
    return cam.project(pose.apply(board.object_points()))[0]


def test_rgb_and_thermal_corners_match_the_true_projection(small_rig, board, few_views):
    for v in few_views:
        rgb = D.detect_rgb(v.rgb, board)
        th = D.detect_thermal(v.thermal_c, board)
        assert rgb.found and th.found, (rgb.reason, th.reason)
        e_rgb = rgb.corners - _truth(small_rig.rgb_camera, small_rig.T_rgb_sensor @ v.T_sensor_board, board)
        e_th = th.corners - _truth(
            small_rig.thermal_camera, small_rig.T_thermal_sensor @ v.T_sensor_board, board
        )
        # board order is right (a half turn would give errors of hundreds of px) and sub-pixel
        # measured at most 0.038 px (RGB, squares 11 px wide) and 0.039 px (thermal) with the
        # saddle refinement; SB's corners alone reached 0.16 and 0.066 px on these views
        assert np.sqrt(np.mean(np.sum(e_rgb**2, 1))) < 0.06
        assert np.sqrt(np.mean(np.sum(e_th**2, 1))) < 0.06


def test_half_turned_image_keeps_the_board_order(few_views, board):
    img = few_views[0].thermal_c
    a = D.detect_thermal(img, board)
    b = D.detect_thermal(np.ascontiguousarray(img[::-1, ::-1]), board)
    h, w = img.shape
    np.testing.assert_allclose(b.corners, np.array([w - 1, h - 1]) - a.corners, atol=0.1)


def test_inverted_polarity_is_found(few_views, board):
    # a board colder than the room: copper looks warmer than plastic
    cold = 2 * 30.0 - few_views[1].thermal_c
    a = D.detect_thermal(few_views[1].thermal_c, board)
    b = D.detect_thermal(cold, board)
    assert a.polarity == "normal" and b.polarity == "inverted"
    np.testing.assert_allclose(b.corners, a.corners, atol=0.1)


def test_failure_reasons(small_rig, board, few_views):
    v = few_views[2]
    pose = small_rig.T_thermal_sensor @ v.T_sensor_board
    cam = small_rig.thermal_camera
    rng = np.random.default_rng(0)
    room = BoardAppearance(plastic_min_c=22.3, plastic_max_c=22.5)
    cold = D.detect_thermal(render_thermal(cam, pose, board, rng, room), board)
    assert cold.code == D.TOO_COLD and "heat the board" in cold.reason
    blurred = D.detect_thermal(gaussian_filter(v.thermal_c, 5.0), board)
    assert blurred.code == D.BLURRED and "blurred" in blurred.reason
    shift = Transform.from_rt(np.eye(3), [0.2, 0.0, 0.0], "thermal", "thermal")
    outside = D.detect_thermal(render_thermal(cam, shift @ pose, board, rng), board)
    assert outside.code == D.OUTSIDE and "outside" in outside.reason
    noise = D.detect_rgb(rng.integers(0, 255, (200, 300), dtype=np.uint8), board)
    assert noise.code == D.NOT_FOUND and not noise.found


def test_thermal_detection_rate_on_fully_visible_boards(computed_session):
    session, result, _ = computed_session
    found = sum(session.detections(v).thermal.found for v in session.views)
    assert found / len(session.views) >= 0.95  # every simulated view shows the whole board


def test_board_3d_corners(small_rig, board, few_views):
    for v in few_views[:2]:
        b3 = detect_board_3d(v.intensity, v.depth_m, small_rig.depth_camera, board)
        assert b3.found
        err = np.linalg.norm(b3.corners_sensor - v.T_sensor_board.apply(board.object_points()), axis=1)
        assert err.max() < 0.5e-3
        assert np.linalg.norm(b3.T_sensor_board.translation - v.T_sensor_board.translation) < 0.5e-3


def test_fit_plane_and_kabsch_closed_form():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (500, 2))
    pts = np.c_[xy, 0.3 * xy[:, 0] - 0.2 * xy[:, 1] + 2.0]
    n, d, rms = fit_plane(pts)
    n_true = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
    n_true = -n_true if n_true @ pts[0] < 0 else n_true
    np.testing.assert_allclose(n, n_true, atol=1e-9)
    assert rms < 1e-9
    t = Transform.from_rotvec([0.3, -0.5, 0.2], [0.1, 0.2, 0.3], "a", "b")
    r, tr = kabsch(pts, t.apply(pts))
    np.testing.assert_allclose(r, t.rotation, atol=1e-9)
    np.testing.assert_allclose(tr, t.translation, atol=1e-9)
    with pytest.raises(ValueError, match="collinear"):
        kabsch(np.c_[xy[:, 0], xy[:, 0], xy[:, 0]], np.c_[xy[:, 0], xy[:, 0], xy[:, 0]])
