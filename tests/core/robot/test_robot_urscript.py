import re

import numpy as np
import pytest
from robot_support import T_BASE_SENSOR

from thermoteach_app.core.robot.errors import PathCheckError
from thermoteach_app.core.robot.interpolate import pose_from_vectors
from thermoteach_app.core.robot.kinematics import forward_kinematics
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
from thermoteach_app.core.robot.urscript import (
    blend_radii,
    sanitize_program_name,
    servoj_programs,
    urscript_program,
    urscript_programs,
)

NUM = r"-?\d+(?:\.\d+)?"
MOVE = re.compile(rf"^  (movel|movep)\(p\[([^\]]*)\], a=({NUM}), v=({NUM}), r=({NUM})\)$")


def parse(script):
    lines = script.splitlines()
    m = re.match(r"^def ([A-Za-z][A-Za-z0-9_]*)\(\):$", lines[0])
    assert m, lines[0]
    name = m.group(1)
    assert lines[-2:] == ["end", f"{name}()"]
    assert lines[1].startswith("  # thermoteach robot path")
    lines = [lines[0], lines[1]] + [ln for ln in lines[2:] if not ln.startswith("  # ")]  # the loading note
    movej = re.match(rf"^  movej\(\[([^\]]*)\], a=({NUM}), v=({NUM}), r=0\)$", lines[3])
    assert movej and lines[2].startswith("  set_tcp(p[")
    q0 = np.array([float(x) for x in movej.group(1).split(",")])
    poses, radii = [], []
    for line in lines[4:-2]:
        mm = MOVE.match(line)
        assert mm, line
        poses.append([float(x) for x in mm.group(2).split(",")])
        radii.append(float(mm.group(5)))
    return name, q0, np.array(poses), np.array(radii)


def zigzag_path():
    """A path with 90 and 150 degree corners and short and long segments."""
    base = np.array([[-0.1, 0.40, 0.05], [0.0, 0.40, 0.05], [0.0, 0.43, 0.05], [0.02, 0.38, 0.05],
                     [0.021, 0.42, 0.05], [0.1, 0.42, 0.05]])  # fmt: skip
    # densify the polyline lightly so there are many segment lengths
    pts = [base[0]]
    for a, b in zip(base[:-1], base[1:], strict=True):
        k = int(np.ceil(np.linalg.norm(b - a) / 0.015))
        pts += [a + (b - a) * s for s in np.linspace(0, 1, k + 1)[1:]]
    pts = np.array(pts)
    inv = T_BASE_SENSOR.inverse()
    normals = inv.apply_vectors(np.tile([0, 0, 1.0], (len(pts), 1)))
    cfg = PlanConfig(smoothing_window=0, curve="linear", roll_mode="fixed")
    return plan_robot_path(inv.apply(pts), normals, T_BASE_SENSOR, "ur5e", cfg)


def test_sharp_corners_never_have_overlapping_blends():
    path = zigzag_path()
    assert path.check().ok
    name, q0, poses, radii = parse(urscript_program(path, "zig zag", blend_max_m=0.01))
    assert name == "zig_zag"
    pts = np.vstack([path.positions_m[:1], poses[:, :3]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)  # seg[k] ends at move k
    assert radii[-1] == 0.0
    assert len(radii) == len(path) - 1
    # the move into waypoint k blends around waypoint k: between segments seg[k] and seg[k+1]
    shorter = np.minimum(seg[:-1], seg[1:])
    assert np.all(radii[:-1] <= 0.4 * shorter + 1e-5)
    # neighbouring blends never overlap on the segment between them
    assert np.all(radii[:-1] + radii[1:] <= seg[1:] + 1e-9)
    assert radii.max() > 0.001  # blends are really used


def test_a_blend_at_a_sharp_corner_stays_within_the_blend_tolerance():
    # a 106 degree turn (the simulator's zigzag) between 10 mm segments, and a 3 degree one
    a = np.radians(53.0)
    p = np.array(
        [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.01 + 0.01 * np.cos(2 * a), 0.01 * np.sin(2 * a), 0.0]]
    )
    q = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.02, 0.01 * np.tan(np.radians(3.0)), 0.0]])
    for pts, turn in ((p, 106.0), (q, 3.0)):
        r = blend_radii(pts)[1]
        u0, u1 = pts[1] - pts[0], pts[2] - pts[1]
        u0, u1 = u0 / np.linalg.norm(u0), u1 / np.linalg.norm(u1)
        assert np.degrees(np.arccos(u0 @ u1)) == pytest.approx(turn, abs=1e-6)
        # the quadratic blend from r before to r after the waypoint: its middle point
        mid = 0.25 * (pts[1] - r * u0) + 0.5 * pts[1] + 0.25 * (pts[1] + r * u1)
        inside = np.linalg.norm(mid - pts[1])
        assert inside <= 0.25e-3 + 1e-12
        if turn < 10:
            assert r == pytest.approx(0.002)  # a smooth curve keeps the full radius


def test_exported_joints_and_poses_reproduce_the_path(good_path):
    _, q0, poses, _ = parse(urscript_program(good_path))
    T0 = forward_kinematics(good_path.model, q0)
    np.testing.assert_allclose(T0[:3, 3], good_path.positions_m[0], atol=1e-5)  # 0.01 mm
    np.testing.assert_allclose(T0[:3, :3], good_path.rotations[0], atol=1e-3)
    T = pose_from_vectors(poses)
    np.testing.assert_allclose(T[:, :3, 3], good_path.positions_m[1:], atol=1e-6)
    np.testing.assert_allclose(T[:, :3, :3], good_path.rotations[1:], atol=1e-5)


@pytest.mark.parametrize(
    "text",
    [
        'x():\n  popup("pwned")\nend\nx()\ndef y',
        "a; halt",
        "end",
        "",
        "1st",
        "über path",
        "a" * 500,
        None,
        "stopj",
        "movel",
        "p",
        "a # comment",
        "\u0661\u0662",
        "name\r\nend\r\n",
        "x\u2028popup()",
        "\tdef",
    ],
)
def test_program_names_cannot_inject(text):
    name = sanitize_program_name(text)
    assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,43}", name)
    # URScript keywords, and built-ins the exported programs call (a def would shadow them)
    assert name not in {"end", "def", "halt", "stopj", "movel", "movej", "servoj", "set_tcp", "p"}


def test_injection_attempt_stays_inside_the_def_line(good_path):
    script = urscript_program(good_path, 'p():\n  popup("x")\nend\np()\ndef q')
    lines = script.splitlines()
    name = parse(script)[0]
    # the text survives only inside the mangled identifier: the def line and the call
    assert [i for i, ln in enumerate(lines) if "popup" in ln] == [0, len(lines) - 1]
    assert lines[-1] == f"{name}()" and "(" not in name and "\n" not in name
    assert lines.count("end") == 1


def test_failing_path_is_not_exported():
    inv = T_BASE_SENSOR.inverse()
    far = inv.apply(np.array([[1.5, 0.0, 0.05], [1.6, 0.0, 0.05]]))
    path = plan_robot_path(far, inv.apply_vectors(np.tile([0, 0, 1.0], (2, 1))), T_BASE_SENSOR, "ur5e")
    with pytest.raises(PathCheckError, match="unreachable"):
        urscript_programs(path)


def test_long_paths_are_split_and_parts_chain(good_path):
    parts = urscript_programs(good_path, "long", max_moves=5)
    assert len(parts) == int(np.ceil((len(good_path) - 1) / 5))
    names = [parse(p)[0] for p in parts]
    assert names[0] == "long" and names[1] == "long_2"
    # each part starts (movej) at the waypoint the previous part ended on
    for prev, nxt in zip(parts[:-1], parts[1:], strict=True):
        _, _, prev_poses, prev_r = parse(prev)
        _, q0, _, _ = parse(nxt)
        T = forward_kinematics(good_path.model, q0)
        np.testing.assert_allclose(T[:3, 3], prev_poses[-1, :3], atol=1e-5)
        assert prev_r[-1] == 0.0


def _servo_samples(program):
    lines = program.splitlines()
    q0 = np.array([float(x) for x in lines[2].split("[")[1].split("]")[0].split(",")])
    body = [ln for ln in lines if ln.startswith("  servoj(")]
    return q0, np.array([[float(x) for x in ln.split("[")[1].split("]")[0].split(",")] for ln in body])


def test_servoj_streaming_follows_the_trajectory(good_path):
    traj = good_path.trajectory()
    period = good_path.model.servo_period_s
    hold = int(np.ceil(0.1 / period))  # the last sample is held for the lookahead time
    (single,) = servoj_programs(good_path, traj, max_lines=100_000)
    q0, q = _servo_samples(single)
    assert abs(len(q) + 1 - hold - (traj.duration_s / period + 1)) <= 2
    np.testing.assert_allclose(q0, good_path.joints[0], atol=1e-6)
    np.testing.assert_allclose(q[-1], good_path.joints[-1], atol=1e-6)


def test_servoj_parts_end_at_rest_so_a_program_end_never_stops_a_moving_arm(good_path):
    traj = good_path.trajectory()
    period = good_path.model.servo_period_s
    hold = int(np.ceil(0.1 / period))
    parts = servoj_programs(good_path, traj, max_lines=600)
    assert len(parts) >= 3
    streamed = [_servo_samples(p) for p in parts]
    assert all(len(q) + 1 <= 600 for _, q in streamed)
    moving = max(np.abs(np.diff(q, axis=0)).max() / period for _, q in streamed)
    assert moving > 0.3  # rad/s: the joints really move within the parts
    for k, (_, q) in enumerate(streamed):
        moved = q[: len(q) - hold]
        np.testing.assert_array_equal(q[len(q) - hold :], np.repeat(q[-1:], hold, axis=0))
        # at rest where the part ends: the last step moves no faster than a * period
        end_speed = np.abs(moved[-1] - moved[-2]).max() / period
        assert end_speed < 0.01, (k, end_speed)
        if k + 1 < len(streamed):
            np.testing.assert_allclose(streamed[k + 1][0], q[-1], atol=2e-6)  # the next starts there
    np.testing.assert_allclose(streamed[0][0], good_path.joints[0], atol=1e-6)
    np.testing.assert_allclose(streamed[-1][1][-1], good_path.joints[-1], atol=1e-6)
    # the extra rests cost time: the parts together last longer than the unsplit trajectory
    assert sum(len(q) - hold for _, q in streamed) * period > traj.duration_s


def test_move_speeds_respect_the_joint_timing(good_path):
    from thermoteach_app.core.robot.timing import RobotLimits
    from thermoteach_app.core.robot.urscript import move_speeds

    slow_joints = RobotLimits(joint_speed_rad_s=0.05)
    v = move_speeds(good_path, slow_joints)
    traj = good_path.trajectory(slow_joints)
    # the TCP speed of each move times its joint-space ratio never exceeds the joint limit
    dq = np.abs(np.diff(good_path.joints, axis=0)).max(axis=1)
    dp = np.linalg.norm(np.diff(good_path.positions_m, axis=0), axis=1)
    assert np.all(v[1:] * dq / dp <= 0.05 * 1.0001 + 1e-9)
    assert v[1:].max() < 0.25 and traj.duration_s > good_path.trajectory().duration_s


def test_touch_down_and_lift_off_are_not_blended(good_path):
    _, _, _, radii = parse(urscript_program(good_path))
    kinds = good_path.kinds
    first, last = np.flatnonzero(kinds == 1)[[0, -1]]
    # radii[k - 1] is the move into waypoint k
    assert radii[first - 1] == 0.0 and radii[last - 1] == 0.0
    assert radii[first] > 0.0 and radii[first - 2] > 0.0  # inside the approach and contact: blended


def test_movep_program_and_servoj_program_are_well_formed(good_path):
    text = urscript_program(good_path, "proc", move="movep")
    name, q0, poses, radii = parse(text)  # every line matches the strict grammar of parse()
    assert name == "proc" and len(poses) == len(good_path) - 1
    body = [ln for ln in text.splitlines()[2:-2] if not ln.startswith("  # ")]
    assert all(ln.startswith("  movep(") for ln in body[2:])
    # servoj: def, set_tcp, movej, servoj lines with t= the controller period, stopj, end, call
    traj = good_path.trajectory()
    (prog,) = servoj_programs(good_path, traj, "stream", max_lines=100_000)
    lines = prog.splitlines()
    assert lines[0] == "def stream():" and lines[-2:] == ["end", "stream()"] and lines[-3] == "  stopj(2.0)"
    servo = re.compile(
        rf"^  servoj\(\[({NUM}(?:, {NUM}){{5}})\], t=0\.0020, lookahead_time=0\.100, gain=300\)$"
    )
    assert lines[1].startswith("  set_tcp(p[") and lines[2].startswith("  movej([")
    body = lines[3:-3]
    assert body and all(servo.match(ln) for ln in body)
    assert sum(ln == "end" for ln in lines) == 1 and sum(ln.startswith("def ") for ln in lines) == 1
    # the streamed samples follow the timed trajectory at 2 ms
    q = np.array([[float(x) for x in servo.match(ln).group(1).split(",")] for ln in body])
    np.testing.assert_allclose(
        q, traj.sample(np.minimum(np.arange(1, len(q) + 1) * 0.002, traj.duration_s)), atol=2e-6
    )
