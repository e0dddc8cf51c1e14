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


def _sampled_motion(path, lim, h=0.5e-3):
    """Finite differences of the timed trajectory sampled every ``h`` s (not of its internals)."""
    from thermoteach_app.core.robot.kinematics import forward_kinematics

    traj = path.trajectory(lim)
    t = np.arange(0.0, traj.duration_s + h, h)
    q = traj.sample(t)
    qd = np.diff(q, axis=0) / h  # at t + h/2
    qdd = np.diff(qd, axis=0) / h  # at t + h
    tcp = forward_kinematics(path.model, q)[:, :3, 3]  # zero TCP in these paths
    v_tcp = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / h
    return traj, t, q, qd, qdd, v_tcp


@pytest.mark.parametrize("scale", [1.0, 0.25])
def test_sampled_trajectory_respects_joint_and_tcp_limits(good_path, scale):
    lim = RobotLimits().scaled(scale)
    h = 0.5e-3
    traj, t, q, qd, qdd, v_tcp = _sampled_motion(good_path, lim, h)
    vmax = np.minimum(lim.joint_speed_rad_s, good_path.model.max_joint_speed_rad_s)
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-6))
    # TCP speed from forward kinematics of the sampled joints: linear joint interpolation
    # between waypoints 5 to 10 mm apart bends the TCP line by far less than 0.1 %
    assert v_tcp.max() <= lim.tcp_speed_m_s * 1.001
    # a limit is active (the profile is not needlessly slow): here the wrist's 1 rad/s
    ratio = max(np.abs(qd).max() / lim.joint_speed_rad_s, v_tcp.max() / lim.tcp_speed_m_s)
    assert ratio > 0.99
    # inside a segment (all three samples of the stencil in it) accelerations stay in the limit
    k = np.searchsorted(traj.times_s, t, side="right") - 1
    inside = (k[:-2] == k[2:]) & (k[:-2] < len(good_path) - 1)
    assert np.abs(qdd[inside]).max() <= lim.joint_accel_rad_s2 * (1 + 1e-6)
    # starts and ends at rest, at the first and last waypoint
    np.testing.assert_allclose(q[[0, -1]], good_path.joints[[0, -1]], atol=1e-12)
    assert np.abs(qd[[0, -1]]).max() < lim.joint_accel_rad_s2 * 1e-3  # v = a h / 2 after one step
    # across a waypoint the velocity turns: its change, measured on the samples next to it, is
    # at most the acceleration limit over the time the neighbouring half segments take at the
    # speed measured there (the bound the joint polyline's corners are timed by)
    ds = np.linalg.norm(np.diff(good_path.joints, axis=0), axis=1)
    checked = 0
    for i in range(1, len(good_path) - 1):
        j = int(np.searchsorted(t, traj.times_s[i]))
        if j < 2 or j + 1 >= len(qd):
            continue
        speed = np.linalg.norm(qd[j - 2])
        if speed < 1e-9:
            continue
        jump = np.abs(qd[j] - qd[j - 2])
        window = 0.5 * (ds[i - 1] + ds[i]) / speed
        assert np.all(jump <= lim.joint_accel_rad_s2 * window * 1.02 + 2 * lim.joint_accel_rad_s2 * h), i
        checked += 1
    assert checked > len(good_path) // 2


def test_touch_down_and_lift_off_are_rest_points(good_path):
    traj = good_path.trajectory()
    contact = np.flatnonzero(good_path.kinds == 1)
    assert set(good_path.rest_indices.tolist()) == {0, int(contact[0]), int(contact[-1]), len(good_path) - 1}
    assert np.all(traj.path_speed[good_path.rest_indices] == 0.0)
    assert np.all(traj.path_speed[contact[1:-1]] > 0.0)
