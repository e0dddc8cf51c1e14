import numpy as np
from robot_support import plan, stroke_sensor

from thermoteach_app.core.robot.checks import CheckConfig, check_path
from thermoteach_app.core.robot.kinematics import forward_kinematics, get_model


def test_a_good_path_passes(good_path):
    report = good_path.check()
    assert report.ok and report.summary().startswith("all")


def test_unreachable_waypoints_are_named():
    p, n = stroke_sensor()
    p = p.copy()
    p[7:9, 0] += 1.5  # two contact points 1.5 m away: beyond a UR5e's 0.85 m reach
    path = plan(p, n, smoothing_window=0, curve="linear", chord_tolerance_m=1e-4)
    report = path.check()
    assert not report.ok
    far = np.flatnonzero(np.linalg.norm(path.positions_m[:, :2], axis=1) > 1.0)
    unreachable = sorted({f.index for f in report.failures if f.check == "unreachable"})
    assert unreachable == far.tolist()
    assert f"waypoint {far[0]}" in report.summary() or f"waypoints {far[0]}-" in report.summary()


def test_out_of_box_waypoints_are_named(good_path):
    cfg = CheckConfig(workspace_min_m=(-1, -1, 0.075), workspace_max_m=(1, 1, 1))
    report = good_path.check(cfg)
    low = np.flatnonzero(good_path.positions_m[:, 2] < 0.075)
    assert low.size > 0
    assert [f.index for f in report.failures if f.check == "workspace"] == low.tolist()
    assert report.runs()[0][:3] == (int(low[0]), int(low[-1]), "workspace")


def test_joint_limit_singularity_and_jump_are_detected():
    model = get_model("ur5e")
    q = np.tile([0.0, -1.5, 1.5, -1.5, -1.5, 0.0], (4, 1))
    q[1, 4] = 0.02  # wrist singularity
    q[2, 0] = 6.5  # beyond +2 pi
    q[3, 2] = 0.01  # stretched elbow
    T = forward_kinematics(model, q)
    report = check_path(model, T, q)
    got = {(f.index, f.check) for f in report.failures}
    assert (1, "wrist_singularity") in got
    assert (2, "joint_limit") in got
    assert (2, "joint_jump") in got and (1, "joint_jump") in got
    assert (3, "elbow_singularity") in got
    assert 0 not in {f.index for f in report.failures}
    assert "joint 1 at 6.500 rad" in str(next(f for f in report.failures if f.check == "joint_limit"))
