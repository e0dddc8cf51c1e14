import numpy as np
import pytest
from robot_support import T_BASE_SENSOR, plan, stroke_sensor

from thermoteach_app.core.robot.interpolate import tcp_matrix
from thermoteach_app.core.robot.kinematics import forward_kinematics
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path


def test_contact_points_reach_the_base_frame_and_tool_points_into_the_surface():
    p, n = stroke_sensor()
    path = plan(p, n, smoothing_window=0)
    contact = path.kinds == 1
    base = T_BASE_SENSOR.apply(p)
    # end points of the stroke are kept exactly (sensor -> base with the rig's transform)
    np.testing.assert_allclose(path.positions_m[contact][[0, -1]], base[[0, -1]], atol=1e-12)
    # every original contact point lies on the resampled polyline within the chord tolerance
    cp = path.positions_m[contact]
    seg_a, seg_b = cp[:-1], cp[1:]
    d = seg_b - seg_a
    t = np.clip(np.einsum("mij,ij->mi", base[:, None] - seg_a, d) / np.sum(d * d, axis=1), 0, 1)
    dist = np.linalg.norm(base[:, None] - (seg_a + t[..., None] * d), axis=2).min(axis=1)
    assert dist.max() <= 0.5e-3 + 1e-9
    # flat part, normals +z in base: tool z points straight down everywhere
    np.testing.assert_allclose(path.tool_axes, np.tile([0, 0, -1.0], (len(path), 1)), atol=1e-9)
    # approach starts 20 mm back along the tool axis
    np.testing.assert_allclose(path.positions_m[0], base[0] + [0, 0, 0.02], atol=1e-12)
    np.testing.assert_allclose(path.positions_m[-1], base[-1] + [0, 0, 0.02], atol=1e-12)


def test_curved_surface_normals_and_tcp_offset():
    # contact points over a cylinder of radius 0.1 m around the base x axis line (y=0.45, z=-0.03)
    ang = np.linspace(-0.6, 0.6, 25)
    base = np.column_stack(
        [np.linspace(-0.05, 0.05, 25), 0.45 + 0.1 * np.sin(ang), -0.03 + 0.1 * np.cos(ang)]
    )
    normals_base = np.column_stack([np.zeros(25), np.sin(ang), np.cos(ang)])
    inv = T_BASE_SENSOR.inverse()
    tcp = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    path = plan(inv.apply(base), inv.apply_vectors(normals_base), smoothing_window=0, tcp=tcp)
    assert path.check().ok, path.check().summary()
    contact = path.kinds == 1
    # analytic normal of the cylinder at each resampled point
    rel = path.positions_m[contact] - [0, 0.45, -0.03]
    rel[:, 0] = 0
    analytic = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    cosang = np.einsum("ij,ij->i", -path.tool_axes[contact], analytic)
    assert np.all(cosang > np.cos(np.radians(1.0)))
    # the TCP offset: the flange sits 0.15 m back along the tool axis
    flange = forward_kinematics(path.model, path.joints)
    tcp_pos = (flange @ tcp_matrix(tcp))[:, :3, 3]
    np.testing.assert_allclose(tcp_pos, path.positions_m, atol=1e-9)
    np.testing.assert_allclose(flange[:, :3, 3], path.positions_m - 0.15 * path.tool_axes, atol=1e-9)


def test_planning_rejects_bad_input():
    p, n = stroke_sensor()
    with pytest.raises(ValueError, match="at least 2"):
        plan(p[:1], n[:1])
    bad = p.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        plan(bad, n)


def test_a_stroke_in_the_simulated_cell_is_reachable_for_every_e_series_arm():
    from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
    from thermoteach_app.core.sensors.simulated.rig import CellLayout

    layout = CellLayout()
    T_world_sensor = layout.T_world_sensor  # noqa: N806
    t = np.linspace(0, 1, 15)
    world = np.column_stack([-0.075 + 0.15 * t, 0.01 * np.sin(3 * t), np.full(15, 0.02)])
    pos_sensor = T_world_sensor.inverse().apply(world)
    nrm_sensor = T_world_sensor.inverse().apply_vectors(np.tile([0, 0, 1.0], (15, 1)))
    for model in ("ur5e", "ur10e", "ur16e"):
        path = plan_robot_path(pos_sensor, nrm_sensor, layout.T_base_sensor, model, PlanConfig())
        assert path.check().ok, f"{model}: {path.check().summary()}"
        # the table normal in the base frame is +z (base stands on the table): tool points down
        np.testing.assert_allclose(
            path.tool_axes[path.kinds == 1], np.tile([0, 0, -1.0], (np.sum(path.kinds == 1), 1)), atol=1e-6
        )


@pytest.mark.parametrize("model", ["ur5e", "ur10e", "ur16e", "ur5", "ur10"])
def test_straight_line_in_the_simulated_cell_passes_on_a_natural_branch(model):
    """The paper's 15 cm straight line: dense enough for the joint checks, elbow above the table."""
    from thermoteach_app.core.robot.kinematics import forward_kinematics_frames
    from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
    from thermoteach_app.core.sensors.simulated.rig import CellLayout

    layout = CellLayout()
    t = np.linspace(0, 1, 15)
    world = np.column_stack([-0.075 + 0.15 * t, np.zeros(15), np.full(15, 0.01)])
    inv = layout.T_world_sensor.inverse()
    nrm = inv.apply_vectors(np.tile([0, 0, 1.0], (15, 1)))
    path = plan_robot_path(inv.apply(world), nrm, layout.T_base_sensor, model, PlanConfig())
    assert path.check().ok, path.check().summary()
    contact = path.positions_m[path.kinds == 1]
    assert np.linalg.norm(np.diff(contact, axis=0), axis=1).max() <= 0.01 + 1e-9
    # the elbow (origin of link frame 2) is well above the base plane at every waypoint
    assert forward_kinematics_frames(path.model, path.joints)[:, 2, 2, 3].min() > 0.1
    # linear joint interpolation between waypoints stays on the Cartesian line within the
    # chord tolerance (the joint-space step bound is what makes this true)
    s = np.linspace(0, 1, 21)[1:-1]
    q = path.joints[:-1, None, :] + s[None, :, None] * np.diff(path.joints, axis=0)[:, None, :]
    x = forward_kinematics(path.model, q)[..., :3, 3]
    chord = path.positions_m[:-1, None, :] + s[None, :, None] * np.diff(path.positions_m, axis=0)[:, None, :]
    assert np.linalg.norm(x - chord, axis=-1).max() < 0.5e-3


def test_without_the_step_bound_the_straight_line_fails_the_joint_jump_check():
    """Why PlanConfig.max_spacing_m exists: the tolerance alone leaves the line as one segment."""
    from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
    from thermoteach_app.core.sensors.simulated.rig import CellLayout

    layout = CellLayout()
    t = np.linspace(0, 1, 15)
    world = np.column_stack([-0.075 + 0.15 * t, np.zeros(15), np.full(15, 0.01)])
    inv = layout.T_world_sensor.inverse()
    nrm = inv.apply_vectors(np.tile([0, 0, 1.0], (15, 1)))
    path = plan_robot_path(
        inv.apply(world), nrm, layout.T_base_sensor, "ur5e", PlanConfig(max_spacing_m=None)
    )
    assert (path.kinds == 1).sum() == 2
    assert "joint_jump" in {f.check for f in path.check().failures}


def test_elbow_below_the_base_plane_is_a_failing_check():
    from thermoteach_app.core.robot.checks import CheckConfig, check_path
    from thermoteach_app.core.robot.kinematics import forward_kinematics_frames, get_model

    model = get_model("ur5e")
    # elbow down below the mounting plane: shoulder lifted 30 degrees below horizontal
    q = np.array([[0.0, -1.2, 1.5, -1.8, -1.5, 0.0], [0.0, 0.5, -1.5, -0.5, -1.5, 0.0]])
    elbow_z = forward_kinematics_frames(model, q)[:, 2, 2, 3]
    assert elbow_z[0] > 0 > elbow_z[1]
    steps = dict(max_joint_step_rad=10, max_cartesian_step_m=10, max_rotation_step_rad=10)  # two far poses
    report = check_path(model, forward_kinematics(model, q), q, config=CheckConfig(**steps))
    assert [(f.index, f.check) for f in report.failures] == [(1, "elbow_below_base")]
    assert "mm above the base plane" in report.failures[0].detail
    off = CheckConfig(**steps, min_elbow_height_m=None)
    assert check_path(model, forward_kinematics(model, q), q, config=off).ok


@pytest.mark.parametrize("step_m", [0.003, 0.005, 0.008])
def test_a_tight_circle_is_not_pulled_in_by_the_smoothing(step_m):
    # a 10 mm radius turn (the corpus spirals' inner turns) sampled at 30, 50 and 80 mm/s at
    # 10 Hz: the smoothing (a local quadratic over 5 points, or none where only 3 would fit in
    # its span) keeps the waypoints on the circle; a mean over 3 points 5 mm apart would lie
    # r (1 - (1 + 2 cos a) / 3) = 0.82 mm inside it (a = 5 mm / r)
    r = 0.01
    th = np.arange(0.0, 1.6 * np.pi, step_m / r)
    base = np.column_stack([0.3 + r * np.cos(th), 0.4 + r * np.sin(th), np.full(th.size, -0.03)])
    inv = T_BASE_SENSOR.inverse()
    normals = inv.apply_vectors(np.tile([0.0, 0.0, 1.0], (th.size, 1)))
    times = np.arange(th.size) * 0.1  # 10 Hz: the finger moves, no stall
    path = plan_robot_path(inv.apply(base), normals, T_BASE_SENSOR, "ur5e", PlanConfig(), times_s=times)
    cp = path.positions_m[path.kinds == 1]
    radial = np.abs(np.hypot(cp[:, 0] - 0.3, cp[:, 1] - 0.4) - r)
    assert radial.max() < 0.2e-3
    # without the bound on the window's turn, five points 5 mm apart pull it in
    loose = plan_robot_path(
        inv.apply(base), normals, T_BASE_SENSOR, "ur5e", PlanConfig(smoothing_max_turn_rad=None), times_s=times
    )
    cl = loose.positions_m[loose.kinds == 1]
    pulled = np.abs(np.hypot(cl[:, 0] - 0.3, cl[:, 1] - 0.4) - r).max()
    if step_m == 0.005:
        assert pulled > 0.5e-3
    mean3 = r * (1 - (1 + 2 * np.cos(0.005 / r)) / 3)
    assert mean3 == pytest.approx(0.82e-3, abs=0.01e-3)
