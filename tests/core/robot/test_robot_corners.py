"""Sharp corners kept sharp, curves left alone, orientation rates and rotation-vector forms.

References are closed forms: the true polyline a finger drew, a circle's radius, the rate of a
direction turning steadily, the rotation each rotation vector stands for.
"""

import numpy as np
import pytest
from robot_support import T_BASE_SENSOR, plan
from scipy.spatial.transform import Rotation

from thermoteach_app.core.evaluation import point_polyline_distances
from thermoteach_app.core.robot.corners import find_corners
from thermoteach_app.core.robot.interpolate import continuous_rotvecs, resample, smooth_curve, smooth_series
from thermoteach_app.core.robot.orientation import bound_direction_rate, bound_rates, smooth_over_length

Z_TABLE = 0.05


def _sample(vertices, step, offset=0.0, jitter=0.0, seed=0):
    """Points every ``step`` along a polyline from arc length ``offset``, with Gaussian jitter (m)."""
    v = np.asarray(vertices, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    at = np.arange(offset, s[-1] + 1e-12, step)
    p = np.stack([np.interp(at, s, v[:, k]) for k in range(v.shape[1])], axis=1)
    rng = np.random.default_rng(seed)
    p[:, :2] += rng.normal(0.0, jitter, (len(p), 2))
    return p


def _zigzag_base(length=0.12, legs=4):
    """The simulator's zigzag (four legs, amplitude a tenth of the length) on the table, base frame."""
    amp, leg = length / 10, length / legs
    dx = np.sqrt(leg**2 - (2 * amp) ** 2)
    xs = (np.arange(legs + 1) - legs / 2) * dx
    ys = np.where(np.arange(legs + 1) % 2 == 0, -amp, amp)
    return np.column_stack([xs, 0.45 + ys, np.full(legs + 1, Z_TABLE)])


def _plan_base(points_base, **kw):
    inv = T_BASE_SENSOR.inverse()
    normals = np.tile([0.0, 0.0, 1.0], (len(points_base), 1))
    times = np.arange(len(points_base)) * 0.1
    from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path

    return plan_robot_path(
        inv.apply(points_base),
        inv.apply_vectors(normals),
        T_BASE_SENSOR,
        "ur5e",
        PlanConfig(**kw),
        times_s=times,
    )


def _contact_dev(path, truth):
    c = path.positions_m[path.kinds == 1]
    seg = [c[:1]]
    for a, b in zip(c[:-1], c[1:], strict=True):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / 2e-4)))
        seg.append(a + np.linspace(0, 1, k + 1)[1:, None] * (b - a))
    return point_polyline_distances(np.concatenate(seg), truth)


def test_a_zigzag_sampled_off_its_corners_keeps_them_as_the_finger_drew_them():
    truth = _zigzag_base()
    pts = _sample(truth, 0.005, offset=0.0025, jitter=0.0002, seed=3)  # 5 mm: 50 mm/s at 10 Hz
    corners = find_corners(pts)
    assert len(corners) == 3
    for c, v in zip(corners, truth[1:-1], strict=True):
        assert np.linalg.norm(c.vertex - v) < 1e-3  # the p95 target of the robot path
        assert np.degrees(c.turn_rad) == pytest.approx(106.3, abs=5.0)
    kept = _contact_dev(_plan_base(pts), truth)
    cut = _contact_dev(_plan_base(pts, corners=None), truth)
    # the samples 2.5 mm either side cut each 106 degree corner by 2.5 mm x sin(53 deg) = 2.0 mm
    # along their chord; the modified Akima curve through them bulges back about half of it
    # (the smoothing leaves a 106 degree turn alone): still more than 1 mm, and well beyond
    # the path that keeps the corners (whose worst is the samples' own jitter)
    assert cut.max() > 1.0e-3 and cut.max() > kept.max() + 0.3e-3
    # kept: no further from the true zigzag than the samples' own jitter
    assert kept.max() <= point_polyline_distances(pts, truth).max() + 0.05e-3


@pytest.mark.parametrize("radius", [0.008, 0.012, 0.02, 0.048])
@pytest.mark.parametrize("step", [0.003, 0.005])
def test_circles_and_spiral_turns_have_no_corners(radius, step):
    sweep = min(0.15 / radius, 2 * np.pi * 0.9)
    th = np.linspace(0.0, sweep, 2000)
    circle = radius * np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    for seed in range(5):
        assert find_corners(_sample(circle, step, jitter=0.0003, seed=seed)) == []


def test_smooth_curve_keeps_a_circle_where_the_moving_average_pulls_it_in():
    r = 0.008
    th = np.arange(0.0, 4.0, 0.003 / r)  # 3 mm apart: a 30 mm/s spiral's inner turn
    circle = r * np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    radius = lambda p: np.linalg.norm(p[2:-2, :2], axis=1)  # noqa: E731 - inner points
    assert np.max(np.abs(radius(smooth_curve(circle, 5)) - r)) < 0.05e-3
    # the mean of 5 points 3 mm apart on an 8 mm circle lies 0.75 mm inside it (closed form:
    # r (1 - (1 + 2 cos a + 2 cos 2a) / 5), a = 3 mm / r)
    a = 0.003 / r
    inward = r * (1 - (1 + 2 * np.cos(a) + 2 * np.cos(2 * a)) / 5)
    np.testing.assert_allclose(r - radius(smooth_series(circle, 5)), inward, rtol=1e-9)
    line = np.column_stack([np.linspace(0, 0.1, 30) ** 1.5, np.zeros(30), np.zeros(30)])
    np.testing.assert_allclose(smooth_curve(line, 5), line, atol=1e-15)


def test_resampling_with_a_break_passes_through_the_corner_on_straight_pieces():
    truth = np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.03, 0.03, 0.0]])
    pts = _sample(truth, 0.005)
    k = int(np.flatnonzero(np.all(np.isclose(pts, truth[1]), axis=1))[0])
    rot = np.repeat(np.eye(3)[None], len(pts), axis=0)
    out, _ = resample(pts, rot, 0.5e-4, breaks=[k])
    assert np.any(np.all(np.isclose(out, truth[1], atol=1e-12), axis=1))
    assert point_polyline_distances(out, truth).max() < 1e-12  # straight pieces stay straight


def test_an_orientation_swinging_between_agreeing_ends_is_split_so_no_step_exceeds_the_tolerance():
    s = np.linspace(0.0, 0.03, 31)
    p = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    swing = np.radians(8.0) * np.sin(np.pi * s / 0.03)  # out 8 degrees and back, ends agree
    rot = Rotation.from_rotvec(np.outer(swing, [0, 0, 1.0])).as_matrix()
    out_p, out_r = resample(p, rot, 0.5e-3, max_spacing_m=0.01)
    steps = Rotation.from_matrix(out_r[:-1]).inv() * Rotation.from_matrix(out_r[1:])
    assert np.all(steps.magnitude() <= 0.05 + 1e-9)
    # and every waypoint still has the orientation planned at its place
    planned = np.radians(8.0) * np.sin(np.pi * out_p[:, 0] / 0.03)
    got = Rotation.from_matrix(out_r).as_rotvec()[:, 2]
    assert np.max(np.abs(got - planned)) < 0.05


def test_a_direction_turning_slower_than_the_bound_is_kept_and_jitter_is_bounded():
    s = np.linspace(0.0, 0.156, 40)
    ang = 7.7 * s - 0.6  # a 100 mm cylinder crossed obliquely: 7.7 rad/m
    d = np.column_stack([np.zeros_like(s), np.sin(ang), np.cos(ang)])
    np.testing.assert_allclose(bound_direction_rate(d, s, np.radians(0.5) / 1e-3), d, atol=1e-12)
    rng = np.random.default_rng(1)
    flat = np.tile([0.0, 0.0, 1.0], (200, 1)) + rng.normal(0, 0.03, (200, 3))
    flat /= np.linalg.norm(flat, axis=1, keepdims=True)
    s = np.cumsum(np.full(200, 0.001))
    out = bound_direction_rate(flat, s, 5.0)
    turn = np.arccos(np.clip(np.sum(out[1:] * out[:-1], axis=1), -1, 1))
    assert np.all(turn <= np.sqrt(2) * 5.0 * 0.001 + 1e-12)


def test_smoothing_normals_over_length_keeps_a_steady_turn_at_the_ends():
    s = np.linspace(0.0, 0.1, 30)
    ang = 10.0 * s  # a 100 mm radius crossed at right angles
    d = np.column_stack([np.zeros_like(s), np.sin(ang), np.cos(ang)])
    p = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    out = smooth_over_length(d, p, 0.006)
    err = np.degrees(np.arccos(np.clip(np.sum(out * d, axis=1), -1, 1)))
    assert err.max() < 0.1


def test_the_roll_is_held_around_a_stall_and_bounded_elsewhere():
    s = np.linspace(0.0, 0.06, 61)
    p = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    roll = np.radians(30.0) * s / 0.06  # 0.5 degree per mm
    z = np.tile([0.0, 0.0, -1.0], (61, 1))
    x = np.column_stack([np.cos(roll), np.sin(roll), np.zeros_like(s)])
    rot = np.stack([x, np.cross(z, x), z], axis=2)
    out = bound_rates(rot, p, None, np.radians(1.0) / 1e-3, hold_at=[30])
    got = np.unwrap(np.arctan2(out[:, 1, 0], out[:, 0, 0]))
    near = np.abs(s - s[30]) <= 0.003 + 1e-12
    assert np.ptp(got[near]) < 1e-9
    assert np.all(np.abs(np.diff(got)) <= np.radians(1.0) + 1e-9)
    np.testing.assert_allclose(out[:, :, 2], z, atol=1e-12)


def test_rotation_vectors_stay_continuous_through_a_half_turn():
    ang = np.linspace(np.pi - 0.3, np.pi + 0.3, 31)  # the tool down, its x axis turning through pi
    r = Rotation.from_rotvec(np.outer(ang, [0, 0, 1.0])) * Rotation.from_rotvec([np.pi, 0, 0])
    canonical = r.as_rotvec()
    assert np.max(np.linalg.norm(np.diff(canonical, axis=0), axis=1)) > 3.0  # the flip
    v = continuous_rotvecs(canonical)
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 0.1
    np.testing.assert_allclose(Rotation.from_rotvec(v).as_matrix(), r.as_matrix(), atol=1e-12)


def test_a_path_through_a_half_turn_of_roll_exports_continuous_rotation_vectors():
    truth = np.array([[-0.06, 0.45, Z_TABLE], [0.0, 0.45, Z_TABLE], [0.0, 0.51, Z_TABLE]])
    inv = T_BASE_SENSOR.inverse()
    pts = _sample(truth, 0.003)
    path = plan(
        inv.apply(pts),
        inv.apply_vectors(np.tile([0.0, 0.0, 1.0], (len(pts), 1))),
        roll_mode="fixed",
        reference_x=(-1.0, 0.0, 0.0),
    )
    v = path.pose_vectors
    steps = np.linalg.norm(np.diff(v[:, 3:], axis=0), axis=1)
    turns = (
        Rotation.from_matrix(path.rotations[:-1]).inv() * Rotation.from_matrix(path.rotations[1:])
    ).magnitude()
    assert np.all(steps <= 2 * turns + 1e-6)
    np.testing.assert_allclose(Rotation.from_rotvec(v[:, 3:]).as_matrix(), path.rotations, atol=1e-9)


def test_smooth_curve_leaves_a_sparsely_sampled_tight_turn_alone():
    # 6 mm steps on an 8 mm circle (0.75 rad a step): a quadratic over five points pulls the
    # turn in; with the half-chord bound (0.9 rad) the points stay where they are
    r = 0.008
    th = np.arange(0.0, 4.0, 0.006 / r)
    circle = r * np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    radius = lambda p: np.linalg.norm(p[:, :2], axis=1)  # noqa: E731
    assert np.max(np.abs(radius(smooth_curve(circle, 5)) - r)) > 0.3e-3
    np.testing.assert_allclose(smooth_curve(circle, 5, max_turn_rad=0.9), circle, atol=1e-15)
    # a gentle curve (a 48 mm radius, 1 mm steps) is smoothed as before, but for the second and
    # the last but one point, whose window would be a 3-point line: they stay
    big = 0.048 * np.column_stack([np.cos(th / 6), np.sin(th / 6), np.zeros_like(th)])
    capped, free = smooth_curve(big, 5, max_turn_rad=0.9), smooth_curve(big, 5)
    np.testing.assert_allclose(capped[2:-2], free[2:-2], atol=1e-15)
    np.testing.assert_allclose(capped[[1, -2]], big[[1, -2]], atol=1e-15)
