import numpy as np
import pytest

from thermoteach_app.core.robot.timing import RobotLimits, time_parameterize


def test_single_joint_line_has_the_trapezoid_duration():
    # joint 1 moves 2 rad along a straight joint-space line: t = D/v + v/a (trapezoid)
    n = 2001
    q = np.zeros((n, 6))
    q[:, 0] = np.linspace(0, 2.0, n)
    p = np.zeros((n, 3))
    lim = RobotLimits(joint_speed_rad_s=1.0, joint_accel_rad_s2=2.0)
    traj = time_parameterize(q, p, lim)
    assert traj.duration_s == pytest.approx(2.0 / 1.0 + 1.0 / 2.0, rel=1e-9)
    assert traj.path_speed[0] == 0 and traj.path_speed[-1] == 0


def test_limits_hold_on_a_curved_cartesian_path():
    n = 400
    t = np.linspace(0, 1, n)
    q = np.column_stack([np.sin(3 * t), 0.5 * t, np.cos(2 * t), t**2, 0.2 * t, -t])
    p = np.column_stack([0.3 * np.cos(4 * t), 0.3 * np.sin(4 * t), 0.1 * t])
    lim = RobotLimits()
    traj = time_parameterize(q, p, lim)
    dt = np.diff(traj.times_s)
    assert np.all(dt > 0)
    qd = np.diff(q, axis=0) / dt[:, None]
    assert np.abs(qd).max() <= lim.joint_speed_rad_s * (1 + 1e-9)
    v_tcp = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    assert v_tcp.max() <= lim.tcp_speed_m_s * (1 + 1e-9)
    # one of the limits is active somewhere (the profile is not needlessly slow)
    assert max(np.abs(qd).max() / lim.joint_speed_rad_s, v_tcp.max() / lim.tcp_speed_m_s) > 0.95
    # accelerations between segment mean velocities stay near the limit (corners included)
    mid = 0.5 * (traj.times_s[1:] + traj.times_s[:-1])
    acc = np.diff(qd, axis=0) / np.diff(mid)[:, None]
    assert np.abs(acc).max() <= 1.1 * lim.joint_accel_rad_s2
    np.testing.assert_allclose(traj.sample(traj.times_s[[0, -1]]), q[[0, -1]])


def test_speed_scale_and_bad_limits():
    with pytest.raises(ValueError, match="joint_speed_rad_s"):
        RobotLimits(joint_speed_rad_s=0)
    s = RobotLimits().scaled(0.5)
    assert s.tcp_speed_m_s == 0.125 and s.joint_accel_rad_s2 == 0.5
    with pytest.raises(ValueError, match="finite"):
        time_parameterize(np.full((3, 6), np.nan), np.zeros((3, 3)))
