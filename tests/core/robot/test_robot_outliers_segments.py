"""Outliers, strokes and stalls of a contact path: the pure functions and their use by the planner."""

import numpy as np
import pytest
from robot_support import T_BASE_SENSOR

from thermoteach_app.core.robot.orientation import lipschitz_midpoint, tool_rotations, travel_headings
from thermoteach_app.core.robot.outliers import OutlierConfig, flag_outliers, robust_normals
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
from thermoteach_app.core.robot.segments import merge_stalls, split_segments


def line_points(n=40, speed=0.03, dt=0.1, rng=None, noise=0.0):
    t = np.arange(n) * dt
    p = np.column_stack([-0.06 + speed * t, np.full(n, 0.45), np.full(n, 0.05)])
    if rng is not None:
        p[:, :2] += rng.normal(0, noise, (n, 2))
    return t, p


def roll_deg(rotations):
    """Roll about the (vertical) tool axis of each rotation: heading of the x axis, degrees."""
    x = rotations[:, :, 0]
    return np.degrees(np.unwrap(np.arctan2(x[:, 1], x[:, 0])))


def test_a_far_first_point_a_burst_and_a_lone_point_are_flagged_with_their_reasons():
    t, p = line_points()
    p[0, 2] += 0.2  # 20 cm above the part (the first estimate of a lifted hand)
    p[20:22, 1] += 0.05  # two estimates 5 cm off the stroke
    t = np.append(t, t[-1] + 2.0)  # one detection 2 s after the stroke, 1 cm from its end
    p = np.vstack([p, p[-1] + [0.01, 0, 0]])
    flags = flag_outliers(t, p)
    assert flags.reasons[0] == "jump" and list(flags.reasons[20:22]) == ["jump", "jump"]
    assert flags.reasons[-1] == "isolated"
    assert flags.count == 4 and flags.indices().tolist() == [0, 20, 21, len(t) - 1]
    assert "4 outlier(s) removed (3 jump, 1 isolated) at frames 100, 120, 121, 140" in flags.summary(
        np.arange(len(t)) + 100
    )


def test_a_fast_noisy_finger_is_no_outlier_and_surface_distances_flag_off_surface_points():
    rng = np.random.default_rng(3)
    t, p = line_points(n=60, speed=0.08, rng=rng, noise=0.001)  # 80 mm/s with 1 mm jitter
    assert flag_outliers(t, p).count == 0
    d = np.zeros(len(t))
    d[[5, 30]] = [0.006, -0.01]
    d[40] = np.nan  # unknown: not tested
    flags = flag_outliers(t, p, d)
    assert np.flatnonzero(~flags.inlier).tolist() == [5, 30] and set(flags.reasons[[5, 30]]) == {
        "off_surface"
    }
    assert flag_outliers(t, p, d, OutlierConfig(max_surface_distance_m=0.02)).count == 0
    with pytest.raises(ValueError, match="increase"):
        flag_outliers(t[::-1], p)
    with pytest.raises(ValueError, match="shape"):
        flag_outliers(t, p, d[:-1])


def test_strokes_are_cut_at_pauses_in_time_and_jumps_in_space():
    t = np.array([0.0, 0.1, 0.2, 1.0, 1.1, 1.2, 1.3, 1.4])
    p = np.zeros((8, 3))
    p[:, 0] = [0, 0.003, 0.006, 0.01, 0.013, 0.05, 0.053, 0.056]
    parts = split_segments(t, p, max_gap_s=0.5, max_gap_m=0.02)
    assert [ix.tolist() for ix in parts] == [[0, 1, 2], [3, 4], [5, 6, 7]]
    assert len(split_segments(None, p, None, None)) == 1


def test_a_rest_becomes_one_point_with_its_duration():
    rng = np.random.default_rng(0)
    t, p = line_points(n=20)
    rest = p[-1] + rng.normal(0, 0.0003, (15, 3))  # 1.5 s at rest with 0.3 mm noise
    t2 = np.concatenate([t, t[-1] + 0.1 * np.arange(1, 16)])
    p2 = np.vstack([p, rest])
    nrm = np.tile([0, 0, 1.0], (len(t2), 1))
    m = merge_stalls(t2, p2, nrm, 0.0015)
    # the 3 mm steps stay, the rest (and the last moving point within 1.5 mm of it) is one point
    assert len(m.positions_m) <= 21 and m.duration_s[-1] >= 1.4
    np.testing.assert_allclose(m.positions_m[-1], p2[-16:].mean(axis=0), atol=0.001)
    assert np.all(m.duration_s[:-1] < 0.2)


def test_lipschitz_midpoint_is_the_closest_rate_bounded_curve():
    s = np.linspace(0, 0.1, 101)
    step = np.where(s < 0.05, 0.0, 1.0)
    out = lipschitz_midpoint(step, s, 20.0)  # 1 rad step, 20 rad/m: a 50 mm ramp centred on it
    assert np.all(np.abs(np.diff(out)) <= 20.0 * np.diff(s) + 1e-12)
    ramp = np.clip(0.5 + 20.0 * (s - 0.0495), 0, 1)  # the fastest ramp allowed, centred on the step
    assert np.abs(out - ramp).max() <= 0.02  # within one sample's rise of it
    assert np.all(out[s <= 0.0495 - 0.027] == 0) and np.all(out[s >= 0.0495 + 0.027] == 1)
    smooth = np.sin(s)  # already within the bound: unchanged
    np.testing.assert_allclose(lipschitz_midpoint(smooth, s, 20.0), smooth, atol=1e-12)


def test_headings_are_unreliable_where_the_finger_creeps_or_turns_back():
    t = np.arange(30) * 0.1
    p = np.zeros((30, 3))
    p[:, 0] = np.linspace(0, 0.087, 30)  # 30 mm/s
    h, ok = travel_headings(p, t, window_m=0.015, min_speed_m_s=0.002)
    assert ok[3:-3].all() and not ok[:2].any() and not ok[-2:].any()  # ends: the window is cut short
    np.testing.assert_allclose(h, np.tile([1.0, 0, 0], (30, 1)), atol=1e-12)
    _, ok = travel_headings(p / 30, t, window_m=0.0015, min_speed_m_s=0.002)  # creeping at 1 mm/s
    assert not ok.any()
    hairpin = np.vstack([p[:15], p[14::-1] + [0, 0.001, 0]])  # out and back
    _, ok = travel_headings(hairpin, t, window_m=0.015)
    assert not ok[14] and not ok[15] and ok[3:10].all() and ok[20:-3].all()


def test_roll_follows_a_corner_within_the_rate_and_fixed_roll_keeps_its_angle():
    # an L: 40 mm along +x, then 40 mm along +y, points 2 mm apart; tool pointing down
    a = np.column_stack([np.linspace(0, 0.04, 21), np.zeros(21), np.zeros(21)])
    b = np.column_stack([np.full(20, 0.04), np.linspace(0.002, 0.04, 20), np.zeros(20)])
    p = np.vstack([a, b])
    nrm = np.tile([0, 0, 1.0], (41, 1))
    rate = np.radians(3.0) / 1e-3
    r = tool_rotations(nrm, p, "travel", max_roll_rate_rad_m=rate)
    roll = roll_deg(r)
    # the tool x axis follows travel: +x first, +y at the end (90 degrees turned)
    assert abs(roll[0]) < 1 and abs(roll[-1] - 90) < 1
    assert np.all(np.abs(np.diff(roll)) <= 3.0 * 2.0 + 1e-6)  # 3 degrees/mm over 2 mm steps
    fixed = tool_rotations(nrm, p, "fixed", roll_offset_rad=np.radians(30))
    # 30 degrees about the tool axis, which points down: -30 degrees about the base z axis
    np.testing.assert_allclose(roll_deg(fixed), -30.0, atol=1e-9)


def plan_timed(times, base_points, **kw):
    inv = T_BASE_SENSOR.inverse()
    n = len(times)
    return plan_robot_path(
        inv.apply(base_points),
        inv.apply_vectors(np.tile([0.0, 0.0, 1.0], (n, 1))),
        T_BASE_SENSOR,
        "ur5e",
        PlanConfig(**kw),
        times_s=times,
        frame_indices=np.arange(n) + 10,
    )


def test_a_finger_resting_at_the_end_gives_one_waypoint_and_no_turn():
    rng = np.random.default_rng(7)
    t, p = line_points(n=40, rng=rng, noise=0.0005)
    rest = p[-1] + np.column_stack([rng.normal(0, 0.0004, (18, 2)), np.zeros(18)])
    t2 = np.concatenate([t, t[-1] + 0.1 * np.arange(1, 19)])
    path = plan_timed(t2, np.vstack([p, rest]), dwell=True)
    assert path.check().ok, path.check().summary()
    contact = np.flatnonzero(path.kinds == 1)
    # the rest is the last contact waypoint, with its dwell; the roll does not turn toward it
    assert path.dwell_s[contact[-1]] >= 1.5 and np.count_nonzero(path.dwell_s) == 1
    roll = roll_deg(path.rotations[contact])
    # along the line (heading 0 in the base frame) the 0.5 mm jitter moves the roll by little
    assert np.abs(np.diff(roll)).max() < 2.5 and np.abs(roll).max() < 5.0
    steps = np.linalg.norm(np.diff(path.positions_m[contact], axis=0), axis=1)
    assert steps.min() > 0.001  # no chatter of sub-millimetre waypoints


def test_a_lift_off_plans_two_strokes_and_outliers_are_kept_in_the_provenance():
    t1, p1 = line_points(n=20)
    t2 = t1 + t1[-1] + 1.5  # lifted for 1.5 s
    p2 = p1 + [0.0, 0.04, 0.0]  # re-touched 4 cm to the side
    t = np.concatenate([t1, t2])
    p = np.vstack([p1, p2])
    p[5, 2] += 0.1  # one estimate 10 cm up
    path = plan_timed(t, p)
    assert path.check().ok, path.check().summary()
    k = path.kinds
    # approach, contact, retreat, (transfer) approach, contact, retreat
    runs = [int(k[0])] + [int(b) for a, b in zip(k[:-1], k[1:], strict=True) if a != b]
    assert runs == [0, 1, 2, 0, 1, 2]
    assert path.source["strokes"] == 2
    assert [(o["frame_index"], o["reason"]) for o in path.source["outliers"]] == [(15, "jump")]
    # where the tool lifts: between the contact points of frames 29 and 30 (the frames start at 10)
    (lift,) = path.source["lifts"]
    assert (lift["after_frame"], lift["before_frame"]) == (29, 30)
    assert lift["gap_s"] == pytest.approx(t2[0] - t1[-1])
    assert lift["gap_m"] == pytest.approx(float(np.linalg.norm(p2[0] - p1[-1])))
    # the transfer stays above the part: nothing is drawn straight through the gap
    first_retreat_end = np.flatnonzero(k == 2)[np.argmax(np.diff(np.flatnonzero(k == 2)) > 1)]
    second_contact = np.flatnonzero(k == 1)[np.argmax(np.diff(np.flatnonzero(k == 1)) > 1) + 1]
    transfer = path.positions_m[first_retreat_end : second_contact - 3]  # before the 20 mm descent
    np.testing.assert_allclose(transfer[:, 2], 0.05 + 0.02, atol=1e-9)
    assert np.linalg.norm(np.diff(transfer, axis=0), axis=1).max() <= 0.01 + 1e-9
    # every contact waypoint lies on one of the two strokes
    contact = path.positions_m[k == 1]
    d = np.minimum(np.abs(contact[:, 1] - 0.45), np.abs(contact[:, 1] - 0.49))
    assert d.max() < 1e-6 and np.all(np.abs(contact[:, 2] - 0.05) < 1e-9)


def test_a_normal_that_turns_away_from_its_neighbours_is_replaced_and_the_tool_stays_upright():
    """The stroke corpus's arc on the flat plate: its last estimate's normal lay in the plate (91 degrees off)."""
    t, p = line_points(n=25)
    nrm = np.tile([0.0, 0.0, 1.0], (25, 1))
    nrm[-1] = [0.0, 1.0, 0.0]
    nrm[10] = [np.sin(0.1), 0.0, np.cos(0.1)]  # 6 degrees: a plausible normal is kept
    out, replaced = robust_normals(t, nrm)
    assert np.flatnonzero(replaced).tolist() == [24]
    np.testing.assert_allclose(out[-1], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_array_equal(out[:24], nrm[:24])
    # sparse first estimates, two of three neighbours wrong (the corpus's V on the plate)
    sparse = nrm[:12].copy()
    sparse[[3, 5]] = [0.0, 1.0, 0.0]
    _, replaced = robust_normals(np.r_[3.2, 3.4 + 0.1 * np.arange(11)], sparse)
    assert np.flatnonzero(replaced).tolist() == [3, 5]
    inv = T_BASE_SENSOR.inverse()
    path = plan_robot_path(
        inv.apply(p), inv.apply_vectors(nrm), T_BASE_SENSOR, "ur10e", PlanConfig(), times_s=t,
        frame_indices=np.arange(25) + 7,
    )  # fmt: skip
    assert path.check().ok, path.check().summary()
    assert [r["frame_index"] for r in path.source["normals_replaced"]] == [31]
    tilt = np.degrees(np.arccos(np.clip(path.tool_axes @ [0.0, 0.0, -1.0], -1, 1)))
    contact = tilt[path.kinds == 1]
    assert contact.max() < 6.0 and contact[-3:].max() < 0.5  # only the kept 6-degree normal, smoothed
    assert len(path) < 30  # no waypoints crammed into the last millimetres
