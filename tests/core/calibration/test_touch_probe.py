"""The touch-point registration's probe: a real UR over RTDE (faked at the ur_rtde boundary)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.support.rtde_fake import FakeRtde
from thermoteach_app.core.calibration.touch_probe import (
    RobotTouchProbe,
    TouchProbe,
    TouchProbeError,
    tcp_problem,
)
from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot


def ur_probe(log, **kw):
    fake = FakeRtde(log, **kw)
    robot = URRtdeRobot(
        "10.0.0.7", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None
    )
    return RobotTouchProbe(robot), fake


def test_a_real_ur_probe_reads_the_tcp_pose_the_controller_reports():
    log = []
    probe, fake = ur_probe(log)
    assert isinstance(probe, TouchProbe)
    assert probe.description == "UR at 10.0.0.7" and probe.can_freedrive and not probe.can_jog
    with pytest.raises(TouchProbeError, match="not connected"):
        probe.read_tcp()
    probe.connect()
    fake.tcp_pose = [0.41, -0.12, 0.035, 3.1, 0.0, 0.0]
    assert probe.read_tcp() == (0.41, -0.12, 0.035)
    # the whole pose (hand-eye): the rotation vector is the controller's axis-angle
    pose = probe.read_pose()
    np.testing.assert_allclose(pose.translation, [0.41, -0.12, 0.035])
    np.testing.assert_allclose(pose.rotation, Rotation.from_rotvec([3.1, 0, 0]).as_matrix(), atol=1e-12)
    assert (pose.src, pose.dst) == ("flange", "base")
    fake.tcp_pose = [float("nan")] * 6
    with pytest.raises(TouchProbeError, match="no valid TCP pose"):
        probe.read_tcp()
    with pytest.raises(TouchProbeError, match="no jogging"):
        probe.jog(0, 0.001)


def test_disconnecting_the_probe_ends_freedrive_first():
    log = []
    probe, _ = ur_probe(log)
    probe.connect()
    probe.set_freedrive(True)
    assert ("freedriveMode",) in log
    probe.disconnect()
    names = [c[0] for c in log]
    assert names.index("endFreedriveMode") < names.index("disconnect")
    assert not probe.is_connected


def test_a_protective_stop_is_no_position():
    probe, _ = ur_probe([], protective_after=0)
    probe.connect()
    with pytest.raises(TouchProbeError, match="protective stop"):
        probe.read_tcp()


def test_the_active_tcp_is_read_and_compared_with_the_tool():
    probe, fake = ur_probe([])
    probe.connect()
    tool = (0.0, 0.0, 0.150, 0.0, 0.0, 0.0)
    fake.tcp_offset = list(tool)
    active = probe.active_tcp()
    np.testing.assert_array_equal(active, tool)
    assert tcp_problem(active, tool) == ""
    assert tcp_problem(active, None) == ""  # no tool stated: nothing to compare, but not the flange
    # the flange itself: every touch point would be a tool length off
    assert "flange" in tcp_problem(np.zeros(6), tool)
    assert "flange" in tcp_problem(np.zeros(6), None)
    # 2 mm longer on the pendant than the tool: refused, with both named
    why = tcp_problem(np.array([0.0, 0.0, 0.152, 0.0, 0.0, 0.0]), tool)
    assert "152.0 mm" in why and "150.0 mm" in why and "2.0 mm" in why
    # 0.3 mm is within the tolerance; 1 degree about x is not
    assert tcp_problem(np.array([0.0, 0.0, 0.1503, 0.0, 0.0, 0.0]), tool) == ""
    rot = Rotation.from_euler("x", 1.0, degrees=True).as_rotvec()
    why = tcp_problem(np.array([0.0, 0.0, 0.150, *rot]), tool)
    assert "1.0 deg" in why
    assert tcp_problem(None, tool) == ""  # the controller cannot tell


def test_the_simulated_cell_is_a_touch_probe():
    from thermoteach_app.core.calibration.board import ChessboardModel
    from thermoteach_app.core.calibration.simulated_cell import SimulatedCalibrationCell
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    cell = SimulatedCalibrationCell(default_rig(depth_scale=0.25, rgb_scale=0.25), ChessboardModel())
    assert isinstance(cell, TouchProbe) and cell.can_jog and not cell.can_freedrive
    before = np.array(cell.read_tcp())
    cell.jog(2, 0.004)
    np.testing.assert_allclose(np.array(cell.read_tcp()) - before, [0.0, 0.0, 0.004], atol=1e-12)
    with pytest.raises(TouchProbeError):
        cell.set_freedrive(True)
