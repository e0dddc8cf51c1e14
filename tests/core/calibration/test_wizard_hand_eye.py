"""The wizard's robot step by hand-eye: the board on the simulated UR's flange, poses captured
from the 3D sensor's view, T_base_sensor against the simulator's true rig."""

import numpy as np
import pytest

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.coverage import nominal_camera
from thermoteach_app.core.calibration.simulated_cell import SimulatedCalibrationCell
from thermoteach_app.core.calibration.wizard import HAND_EYE, ROBOT, CalibrationWizard
from thermoteach_app.core.sensors.simulated.rig import default_rig


@pytest.fixture
def cell_and_wizard(tmp_path):
    rig = default_rig(depth_scale=0.4, rgb_scale=0.4)
    board = ChessboardModel()
    nominal = {
        "rgb": nominal_camera(rig.rgb_camera.width, rig.rgb_camera.height, 42, "rgb"),
        "thermal": nominal_camera(rig.thermal_camera.width, rig.thermal_camera.height, 24, "thermal"),
    }
    w = CalibrationWizard(tmp_path / "s", board, rig.depth_camera, nominal)
    return SimulatedCalibrationCell(rig, board, seed=3), w, rig


def _angle_deg(a, b):
    r = a.rotation.T @ b.rotation
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))))


def test_the_mounted_board_moves_with_the_flange(cell_and_wizard):
    cell, _w, rig = cell_and_wizard
    cell.mount_on_flange()
    before = cell.T_sensor_board
    flange = cell.T_base_flange
    # the board is where the flange and the mount put it
    np.testing.assert_allclose(
        (rig.T_base_sensor @ before).matrix, (flange @ cell.T_flange_board).matrix, atol=1e-12
    )
    cell.jog(2, 0.01)  # 10 mm up in the base frame: the board goes with it, unturned
    moved = rig.T_base_sensor @ cell.T_sensor_board
    np.testing.assert_allclose(
        moved.translation - (rig.T_base_sensor @ before).translation, [0, 0, 0.01], atol=1e-12
    )
    np.testing.assert_allclose(cell.read_pose().translation, flange.translation + [0, 0, 0.01], atol=1e-12)
    assert cell.next_flange_pose()
    assert _angle_deg(cell.T_sensor_board, before) > 1.0


def test_hand_eye_in_the_robot_step_registers_the_robot(cell_and_wizard):
    cell, w, rig = cell_and_wizard
    w.step = ROBOT
    w.set_robot_method(HAND_EYE)
    assert w.blocker() == "0 of 8 flange poses"
    cell.mount_on_flange()
    # the board out of the 3D sensor's view: refused, with the reason
    cell.jog(0, 2.0)
    a = w.apply_live(w.analyse(cell.render()))
    assert not a.verdict.accepted and "3D sensor does not see" in a.verdict.reason
    assert w.capture_flange(cell.read_pose()).code == "not_in_3d"
    taken = 0
    while taken < 10:
        assert cell.next_flange_pose()
        w.apply_live(w.analyse(cell.render()))
        v = w.capture_flange(cell.read_pose())
        taken += v.accepted
        if taken == 1 and v.accepted:  # the same pose again is too similar
            again = w.capture_flange(cell.read_pose())
            assert again.code == "similar" and "too close to view robot_001" in again.reason
    assert len(w.flange_poses()) == 10
    first, second = w.hand_eye_spread_deg()
    assert second >= 20.0 and w.blocker() == ""
    res = w.computation()()
    assert res.robot is not None and res.robot.method == "hand_eye"
    t, truth = res.robot.T_base_sensor, rig.T_base_sensor
    err_mm = 1000 * np.linalg.norm(t.translation - truth.translation)
    assert err_mm < 0.5 and _angle_deg(t, truth) < 0.1, (err_mm, _angle_deg(t, truth))
    # the mount on the flange is found too
    np.testing.assert_allclose(
        res.robot.T_flange_board.translation, cell.T_flange_board.translation, atol=1e-3
    )
    # resumed: method and flange poses come back
    again = CalibrationWizard.open(w.folder, w.board, w.session.depth_camera, w.nominal)
    assert again.robot_method == HAND_EYE and len(again.flange_poses()) == 10


def test_hand_eye_poses_turned_about_one_axis_only_are_not_enough(cell_and_wizard):
    cell, w, rig = cell_and_wizard
    w.step = ROBOT
    w.set_robot_method(HAND_EYE)
    cell.mount_on_flange()
    for k in range(8):  # turned about the view axis only, 8 degrees apart
        cell.move("thermal", (0.002 * k, 0, 0), (0, 0, 8.0 if k else 0.0))
        w.apply_live(w.analyse(cell.render()))
        assert w.capture_flange(cell.read_pose()).accepted
    first, second = w.hand_eye_spread_deg()
    assert first > 20 and second < 5
    assert "turn the board about another axis" in w.blocker()
