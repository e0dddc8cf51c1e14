import numpy as np
import pytest

from thermoteach_app.core.robot.errors import RobotModelError
from thermoteach_app.core.robot.kinematics import (
    UR_MODELS,
    forward_kinematics,
    get_model,
    inverse_kinematics,
    solve_path_ik,
)


def rot_z(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rot_x(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


# UR's published DH table, typed in again here (not read from the module under test).
PUBLISHED = {
    "ur5e": dict(d1=0.1625, a2=-0.425, a3=-0.3922, d4=0.1333, d5=0.0997, d6=0.0996),
    "ur10e": dict(d1=0.1807, a2=-0.6127, a3=-0.57155, d4=0.17415, d5=0.11985, d6=0.11655),
    "ur3e": dict(d1=0.15185, a2=-0.24355, a3=-0.2132, d4=0.13105, d5=0.08535, d6=0.0921),
    "ur16e": dict(d1=0.1807, a2=-0.4784, a3=-0.36, d4=0.17415, d5=0.11985, d6=0.11655),
    "ur5": dict(d1=0.089159, a2=-0.425, a3=-0.39225, d4=0.10915, d5=0.09465, d6=0.0823),
    "ur10": dict(d1=0.1273, a2=-0.612, a3=-0.5723, d4=0.163941, d5=0.1157, d6=0.0922),
    "ur3": dict(d1=0.1519, a2=-0.24365, a3=-0.21325, d4=0.11235, d5=0.08535, d6=0.0819),
}


def fk_elementary(p, q):
    """Product of elementary transforms Rz(q) Tz(d) Tx(a) Rx(alpha), written out independently."""
    d = [p["d1"], 0, 0, p["d4"], p["d5"], p["d6"]]
    a = [0, p["a2"], p["a3"], 0, 0, 0]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    t = np.eye(4)
    for i in range(6):
        t = t @ rot_z(q[i]) @ trans(0, 0, d[i]) @ trans(a[i], 0, 0) @ rot_x(alpha[i])
    return t


def test_all_seven_models_are_known():
    assert set(UR_MODELS) == set(PUBLISHED)
    assert get_model("UR5e") is UR_MODELS["ur5e"]
    with pytest.raises(RobotModelError, match="ur7"):
        get_model("ur7")


def test_ur5e_zero_pose_matches_published_values():
    # At q = 0 the UR5e flange is at x = a2 + a3, y = -(d4 + d6), z = d1 - d5, with the flange
    # z axis along -y of the base (UR's DH article, figure of the zero configuration).
    t = forward_kinematics(get_model("ur5e"), np.zeros(6))
    np.testing.assert_allclose(t[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-9)
    np.testing.assert_allclose(t[:3, 2], [0.0, -1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_fk_matches_elementary_transform_product(name):
    rng = np.random.default_rng(1)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (20, 6))
    got = forward_kinematics(get_model(name), q)
    for k in range(len(q)):
        np.testing.assert_allclose(got[k], fk_elementary(PUBLISHED[name], q[k]), atol=1e-12)


@pytest.mark.parametrize("name", sorted(UR_MODELS))
def test_ik_round_trip_10000_random_configurations(name):
    model = get_model(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (10_000, 6))
    T = forward_kinematics(model, q)
    sols, valid = inverse_kinematics(model, T)
    assert sols.shape == (10_000, 8, 6) and valid.shape == (10_000, 8)
    # every returned solution reproduces the pose
    back = forward_kinematics(model, np.where(valid[..., None], sols, 0.0))
    pos_err = np.linalg.norm(back[..., :3, 3] - T[:, None, :3, 3], axis=-1)
    rot_err = np.abs(back[..., :3, :3] - T[:, None, :3, :3]).max(axis=(-1, -2))
    assert np.all(pos_err[valid] < 1e-8) and np.all(rot_err[valid] < 1e-8)
    # and the original configuration is among them (angles modulo 2 pi)
    diff = np.abs((sols - q[:, None, :] + np.pi) % (2 * np.pi) - np.pi).max(axis=-1)
    found = np.min(np.where(valid, diff, np.inf), axis=1)
    assert np.all(found < 1e-6), f"{np.sum(found >= 1e-6)} configurations not recovered"


def test_ik_of_unreachable_pose_has_no_solution():
    model = get_model("ur5e")
    T = np.eye(4)
    T[:3, 3] = (2.0, 0.0, 0.3)
    _, valid = inverse_kinematics(model, T)
    assert not valid.any()


def test_path_ik_is_continuous_and_near_the_seed():
    model = get_model("ur10e")
    rng = np.random.default_rng(3)
    q0 = np.array([0.3, -1.4, 1.6, -1.8, -1.5, 2.9])
    q = q0 + np.cumsum(rng.normal(0, 0.004, (500, 6)), axis=0)
    q[:, 5] += np.linspace(0, 1.5, 500)  # wrist 3 crosses +pi: must be unwrapped, not jump
    got, ok, branch = solve_path_ik(model, forward_kinematics(model, q), q0 + 0.05)
    assert ok.all() and 0 <= branch < 8
    np.testing.assert_allclose(got, q, atol=1e-7)


def test_arm_points_end_at_the_flange_and_the_tcp():
    from thermoteach_app.core.robot.arm_geometry import ARM_POINTS, arm_points
    from thermoteach_app.core.robot.interpolate import tcp_matrix
    from thermoteach_app.core.robot.kinematics import forward_kinematics, get_model

    m = get_model("ur5e")
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.5, 0.2])
    tcp = np.array([0.0, 0.0, 0.15, 0.0, 0.0, 0.0])
    pts = arm_points(m, q, tcp)
    assert pts.shape == (len(ARM_POINTS), 3)
    flange = forward_kinematics(m, q)
    np.testing.assert_allclose(pts[6], flange[:3, 3], atol=1e-12)
    np.testing.assert_allclose(pts[7], (flange @ tcp_matrix(tcp))[:3, 3], atol=1e-12)
    np.testing.assert_allclose(pts[0], 0.0)
    np.testing.assert_allclose(pts[1], [0, 0, m.d[0]], atol=1e-12)
    # upper arm and forearm drawn parallel to the DH links, at the shoulder offset
    assert np.linalg.norm(pts[3] - pts[2]) == pytest.approx(abs(m.a[1]))
    assert np.linalg.norm(pts[4] - pts[3]) == pytest.approx(abs(m.a[2]))
