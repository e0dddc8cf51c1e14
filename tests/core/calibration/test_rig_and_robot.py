import numpy as np
import pytest

from thermoteach_app.core.calibration.extrinsics import calibrate_extrinsics, rotation_angle_deg
from thermoteach_app.core.calibration.intrinsics import CalibrationError
from thermoteach_app.core.calibration.robot_registration import register_hand_eye, register_touch_points
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.sensors.simulated.chessboard import default_flange_board, sample_board_poses


@pytest.mark.parametrize("name", ["rgb", "thermal"])
def test_simulated_session_against_the_true_rig(computed_session, name):
    _, res, rig = computed_session
    true_cam = getattr(rig, f"{name}_camera")
    true_t = getattr(rig, f"T_sensor_{name}")
    cam = res.camera(name)
    assert abs(cam.fx / true_cam.fx - 1) < 0.005 and abs(cam.fy / true_cam.fy - 1) < 0.005
    est = res.refined[name].T_ref_cam
    assert rotation_angle_deg(est, true_t) < 0.1
    # Issue target 1 mm; measured 0.05 to 0.27 mm (seeds 0 to 2) since the saddle-point corner
    # refinement (docs/calibration.md); with SB's corners alone it was 1.0 to 1.6 mm.
    assert np.linalg.norm(est.translation - true_t.translation) < 1e-3
    assert res.refined[name].rms_cam_px < 0.3
    assert res.intrinsics[name].rejected == {}


def test_rgb_to_thermal_consistency(computed_session):
    _, res, _ = computed_session
    assert res.rgb_thermal_rms_px < 0.3


def test_touch_point_registration_of_the_session(computed_session):
    session, res, rig = computed_session
    assert res.robot is not None and res.robot.method == "touch_points"
    assert np.linalg.norm(res.robot.T_base_sensor.translation - rig.T_base_sensor.translation) < 0.5e-3
    assert rotation_angle_deg(res.robot.T_base_sensor, rig.T_base_sensor) < 0.1
    assert 0.05 < res.robot.rms_mm < 0.5  # 0.1 mm touch noise per axis plus corner error


def test_touch_points_closed_form_and_errors():
    rng = np.random.default_rng(0)
    t = Transform.from_rotvec([0.1, 2.0, -0.3], [0.4, -0.2, 0.9], "sensor", "base")
    ps = rng.uniform(-0.2, 0.2, (12, 3)) + [0, 0, 1.0]
    pb = t.apply(ps) + rng.normal(0, 1e-4, ps.shape)
    res = register_touch_points(ps, pb)
    assert np.linalg.norm(res.T_base_sensor.translation - t.translation) < 0.5e-3
    assert res.rms_mm == pytest.approx(
        np.sqrt(np.mean(np.sum((res.T_base_sensor.apply(ps) - pb) ** 2, 1))) * 1e3
    )
    with pytest.raises(CalibrationError, match="at least 3"):
        register_touch_points(ps[:2], pb[:2])
    with pytest.raises(CalibrationError, match="collinear"):
        line = np.outer(np.arange(5.0), [1, 1, 1])
        register_touch_points(line, line)


def test_hand_eye_recovers_base_and_mount(small_rig, board):
    t_fb = default_flange_board()
    poses = sample_board_poses(small_rig, board, 10, seed=2)
    rng = np.random.default_rng(1)
    measured, flanges = [], []
    for p in poses:
        flanges.append(small_rig.T_base_sensor @ p @ t_fb.inverse())
        noise = Transform.from_rotvec(rng.normal(0, 2e-4, 3), rng.normal(0, 1e-4, 3), "board", "board")
        measured.append(p @ noise)
    res = register_hand_eye(measured, flanges, board.object_points())
    assert np.linalg.norm(res.T_base_sensor.translation - small_rig.T_base_sensor.translation) < 0.5e-3
    assert rotation_angle_deg(res.T_base_sensor, small_rig.T_base_sensor) < 0.05
    assert np.linalg.norm(res.T_flange_board.translation - t_fb.translation) < 0.5e-3
    with pytest.raises(CalibrationError, match="robot poses"):
        register_hand_eye(measured[:2], flanges[:3], board.object_points())


def test_stereo_needs_an_unambiguous_board(small_rig):
    from thermoteach_app.core.calibration.board import ChessboardModel

    sym = ChessboardModel(cols=7, rows=7)
    c = {"a": np.zeros((49, 2))}
    with pytest.raises(CalibrationError, match="odd"):
        calibrate_extrinsics(c, c, sym, small_rig.depth_camera, small_rig.rgb_camera)
