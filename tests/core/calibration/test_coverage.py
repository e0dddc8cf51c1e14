"""The coverage model, the guided poses, the whole-image error map and the rig evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from thermoteach_app.core.calibration.coverage import (
    MOVING,
    TOO_SIMILAR,
    CoverageConfig,
    CoverageModel,
    PoseSuggestion,
    cell_counts,
    nominal_camera,
    tilt_deg,
)
from thermoteach_app.core.calibration.detect import NOT_FOUND, OK, Detection
from thermoteach_app.core.calibration.evaluate import field_error, rig_error
from thermoteach_app.core.calibration.guided import board_rotation, pose_for_suggestion
from thermoteach_app.core.calibration.resolution import scale_camera
from thermoteach_app.core.geometry import CameraModel, Transform


def _det(corners, size=(640, 512)) -> Detection:
    return Detection(np.asarray(corners, float), OK, "", size)


def test_cell_counts_by_hand():
    pts = np.array([[1.0, 1.0], [639.0, 1.0], [639.0, 511.0], [320.0, 256.0]])
    c = cell_counts([pts], (640, 512), (4, 2))
    expect = np.zeros((2, 4), int)
    expect[0, 0] = expect[0, 3] = expect[1, 3] = 1
    expect[1, 2] = 1
    np.testing.assert_array_equal(c, expect)


@pytest.mark.parametrize(("lr", "ud"), [(0.0, 0.0), (25.0, 0.0), (0.0, -20.0), (15.0, 30.0)])
def test_board_rotation_round_trips_the_tilt(lr, ud):
    r = board_rotation(lr, ud, roll_deg=0.0)
    assert np.allclose(r.T @ r, np.eye(3))
    got = tilt_deg(Transform.from_rt(r, [0, 0, 1.0], "board", "cam"))
    np.testing.assert_allclose(got, (lr, ud), atol=1e-9)


def test_tilt_sign_means_left_edge_nearer():
    r = board_rotation(20.0, 0.0)
    pose = Transform.from_rt(r, [0, 0, 1.0], "board", "cam")
    left, right = pose.apply(np.array([[-0.1, 0, 0], [0.1, 0, 0]]))
    assert left[2] < right[2]


def test_suggested_pose_lands_where_asked(small_rig, board):
    cam = small_rig.rgb_camera
    sug = PoseSuggestion((0.8 * cam.width, 0.7 * cam.height), 10.0, -10.0, 0.9, "")
    pose = pose_for_suggestion(sug, cam, small_rig.T_sensor_rgb, board, [(cam, small_rig.T_rgb_sensor)])
    assert pose is not None
    uv, _ = cam.project((small_rig.T_rgb_sensor @ pose).apply(board.center_m[None]))
    assert np.linalg.norm(uv[0] - sug.centre_px) < 0.02 * cam.width
    got = tilt_deg(small_rig.T_rgb_sensor @ pose)
    np.testing.assert_allclose(got, (10.0, -10.0), atol=1e-6)


def test_central_views_ask_for_a_corner_and_refuse_repeats(small_rig, board, few_views):
    from thermoteach_app.core.calibration.detect import detect_rgb

    cam = nominal_camera(small_rig.rgb_camera.width, small_rig.rgb_camera.height, 42.0, "rgb")
    model = CoverageModel(cam, board, CoverageConfig(min_views=4))
    dets = [detect_rgb(v.rgb, board) for v in few_views]
    for k, d in enumerate(dets):
        model.add(f"v{k}", d.corners)
    st = model.state()
    assert not st.complete and st.bars["cells"] < 1 and st.missing
    assert "corner" in st.hint or "edge" in st.hint
    # the same view again is too similar; not found keeps the detector's reason
    assert model.assess(dets[0], check_motion=False).code == TOO_SIMILAR
    assert "too similar" in model.assess(dets[0], check_motion=False).reason
    v = model.assess(Detection(None, NOT_FOUND, "board not found: x", (10, 10)))
    assert v.code == NOT_FOUND and v.reason.startswith("board not found")
    # moving: the previous frame's corners 2 px away
    moved = model.assess(dets[0], previous=dets[0].corners + 2.0)
    assert moved.code == MOVING and "hold it still" in moved.reason
    model.remove("v0")
    assert model.assess(dets[0], previous=dets[0].corners).accepted


def test_coverage_complete_when_every_bar_is_full():
    cam = nominal_camera(640, 512, 42.0, "rgb")
    cfg = CoverageConfig(grid=(2, 2), min_points_per_cell=1, min_views=4, distance_span_m=0.2)
    model = CoverageModel(
        cam, __import__("thermoteach_app.core.calibration.board", fromlist=["x"]).ChessboardModel(), cfg
    )
    from thermoteach_app.core.calibration.board import ChessboardModel

    board = ChessboardModel()
    k = 0
    for lr, ud, d in [(-30, 0, 0.8), (30, 0, 1.1), (0, -30, 0.9), (0, 30, 1.0)]:
        pose = Transform.from_rt(board_rotation(lr, ud), [0.0, 0.0, d], "board", "rgb")
        pose = Transform.from_rt(
            pose.rotation, pose.translation - pose.rotation @ board.center_m, "board", "rgb"
        )
        uv, _ = cam.project(pose.apply(board.object_points()))
        model.add(f"v{k}", uv)
        k += 1
    st = model.state()
    assert st.bars["tilt_lr"] == pytest.approx(1.0, abs=0.1) and st.bars["tilt_ud"] == pytest.approx(
        1.0, abs=0.1
    )
    assert st.bars["distance"] == 1.0 and st.bars["views"] == 1.0


def test_field_error_is_zero_for_the_truth_and_sees_a_wrong_k2(small_rig):
    cam, pose = small_rig.rgb_camera, small_rig.T_sensor_rgb
    assert field_error(cam, pose, cam, pose).max_px < 1e-6
    d = list(cam.dist)
    d[1] = -0.107  # the k2 the random-pose session fitted (issue 11)
    wrong = CameraModel(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, tuple(d), cam.name)
    e = field_error(cam, pose, wrong, pose)
    assert e.corner_px > 1.0 and e.corner_px == e.max_px
    # the same points through OpenCV's projection
    import cv2

    from thermoteach_app.core.calibration.evaluate import pixel_grid, points_at_distance

    uv = pixel_grid(cam, 3, 3)
    p = points_at_distance(cam, uv, 1.0)
    back, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), cam.K, cam.dist_array[:5])
    np.testing.assert_allclose(back.reshape(-1, 2), uv, atol=1e-4)
    assert rig_error(small_rig, small_rig).robot_mm < 1e-9


def test_scale_camera_matches_a_rendered_camera_at_the_other_size():
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    half, full = default_rig(rgb_scale=0.5, depth_scale=0.5), default_rig()
    s = scale_camera(half.rgb_camera, full.rgb_camera.width, full.rgb_camera.height)
    for a in ("fx", "fy", "cx", "cy"):
        assert getattr(s, a) == pytest.approx(getattr(full.rgb_camera, a), rel=1e-9)
    with pytest.raises(ValueError, match="aspect"):
        scale_camera(half.rgb_camera, 100, 100)


def test_model_error_map_on_the_webcam_photographs_grows_towards_the_corners(webcam):
    """Real photographs: the error over the whole image is reported, small where the views were."""
    import cv2

    from thermoteach_app.core.calibration.board import ChessboardModel
    from thermoteach_app.core.calibration.detect import detect_rgb
    from thermoteach_app.core.calibration.intrinsics import calibrate_intrinsics
    from thermoteach_app.core.calibration.uncertainty import model_error_map

    b = ChessboardModel(7, 7, 0.025)
    corners = {}
    for f in sorted(webcam.glob("left*.jpg")):
        d = detect_rgb(cv2.imread(str(f))[..., ::-1], b)
        if d.found:
            corners[f.name], size = d.corners, d.image_size
    res = calibrate_intrinsics(corners, b, size)
    m = model_error_map(res.corners, res.poses, b, res.camera)
    assert m.sigma_px.shape == (13, 17)
    assert m.centre_px < 0.5 < m.corner_px
    assert m.corner_px > 5 * m.centre_px
