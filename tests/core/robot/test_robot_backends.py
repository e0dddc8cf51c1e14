import socket
import struct
import threading

import numpy as np
import pytest

from tests.support.rtde_fake import FakeRtde
from thermoteach_app.core.robot.base import Robot
from thermoteach_app.core.robot.errors import (
    PathCheckError,
    ProtectiveStopError,
    RobotConnectionError,
    RobotError,
)
from thermoteach_app.core.robot.script_sender import URScriptSender
from thermoteach_app.core.robot.simulated import SimulatedUR
from thermoteach_app.core.robot.timing import RobotLimits
from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot
from thermoteach_app.core.robot.urscript import move_speeds, urscript_programs


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


@pytest.fixture
def bad_path():
    from robot_support import T_BASE_SENSOR

    from thermoteach_app.core.robot.planner import plan_robot_path

    inv = T_BASE_SENSOR.inverse()
    pts = inv.apply(np.array([[0.0, 0.4, 0.05], [1.6, 0.0, 0.05]]))
    return plan_robot_path(pts, inv.apply_vectors(np.tile([0, 0, 1.0], (2, 1))), T_BASE_SENSOR, "ur5e")


def test_simulated_ur_plays_in_real_time_and_caps_the_first_run(good_path):
    clock = FakeClock()
    states = []
    sim = SimulatedUR("ur5e", on_state=states.append, clock=clock, sleep=clock.sleep)
    assert isinstance(sim, Robot)
    sim.execute(good_path, speed_scale=1.0)
    assert sim.last_speed_scale == 0.25  # first run of this path
    duration = sim.last_trajectory.duration_s
    assert clock.t == pytest.approx(duration, abs=0.03)  # real time: wall clock = trajectory time
    assert states[-1].status == "done"
    np.testing.assert_allclose(states[-1].joints_rad, good_path.joints[-1], atol=1e-12)
    np.testing.assert_allclose(states[-1].tcp_pose[:3], good_path.positions_m[-1], atol=1e-9)
    times = [s.time_s for s in states]
    assert np.all(np.diff(times) > 0)
    clock.t = 0.0
    sim.execute(good_path, speed_scale=1.0)  # second run: full speed allowed
    assert sim.last_speed_scale == 1.0
    assert sim.last_trajectory.duration_s < duration


def test_simulated_ur_faster_time_scale_and_stop(good_path):
    clock = FakeClock()
    sim = SimulatedUR("ur5e", time_scale=10.0, clock=clock, sleep=clock.sleep)
    sim.on_state = lambda s: sim.stop() if s.waypoint >= 5 else None
    sim.execute(good_path)
    assert sim.state().status == "stopped"
    assert 5 <= sim.state().waypoint < len(good_path) - 1


def test_simulated_ur_refuses_failing_path(bad_path):
    states = []
    sim = SimulatedUR("ur5e", on_state=states.append, time_scale=1e9)
    with pytest.raises(PathCheckError, match="unreachable"):
        sim.execute(bad_path)
    assert states == []


def test_script_sender_delivers_the_program_to_a_tcp_listener(good_path):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    received = []

    state_package = struct.pack(">iB", 9, 16) + b"\x00" * 4  # a state message of the controller

    def serve():
        conn, _ = server.accept()
        with conn:
            chunks = []
            while not b"".join(chunks).endswith(b"\nend\n"):
                chunks.append(conn.recv(65536))
            conn.sendall(state_package)  # the controller's reply, read before the sender closes
            while data := conn.recv(65536):
                chunks.append(data)
            received.append(b"".join(chunks))

    t = threading.Thread(target=serve)
    t.start()
    program = urscript_programs(good_path, "sent")[0]  # the pendant file: def ... end, then its call
    reply = URScriptSender("127.0.0.1", server.getsockname()[1], timeout_s=5, reply_s=0.3).send(program)
    t.join(5)
    server.close()
    # exactly the def ... end block, end its last line: the call line stays out
    assert program.endswith("end\nsent()\n")
    assert received == [program[: -len("sent()\n")].encode("ascii")]
    assert reply == state_package


def runtime_exception(line, column, text):
    body = struct.pack(">Qbb", 0, -2, 10) + struct.pack(">ii", line, column) + text.encode()
    return struct.pack(">iB", 5 + len(body), 20) + body


def test_script_sender_reports_the_controllers_runtime_exception_and_refuses_two_programs(good_path):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)

    def serve():
        conn, _ = server.accept()
        with conn:
            conn.recv(65536)
            conn.sendall(runtime_exception(3, 7, "syntax_error_on_line:3:compile_error"))
            while conn.recv(65536):
                pass

    t = threading.Thread(target=serve)
    t.start()
    sender = URScriptSender("127.0.0.1", server.getsockname()[1], timeout_s=5, reply_s=0.5)
    with pytest.raises(RobotError, match="line 3, column 7: syntax_error_on_line"):
        sender.send("def a():\n  movel(\nend\n")
    t.join(5)
    server.close()
    for bad in (
        "def a():\n  sleep(1)\nend\ndef b():\n  sleep(1)\nend\n",
        "def a():\n  sleep(1)\n",
        "sleep(1)\n",
    ):
        with pytest.raises(ValueError):
            sender.send(bad)


def test_script_sender_reports_a_refused_connection():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(RobotConnectionError, match=f"127.0.0.1:{port}"):
        URScriptSender("127.0.0.1", port, timeout_s=2).send("def a():\n  sleep(1)\nend\na()\n")


def test_the_rtde_fake_refuses_what_the_real_classes_refuse():
    import rtde_control

    fake = FakeRtde([]).control("h")
    with pytest.raises(AttributeError):
        fake.moveLinear([[0.0] * 9], True)  # no such method
    with pytest.raises(TypeError, match="no overload"):
        fake.moveL([0.0] * 9, "fast")  # a pose with a string speed
    with pytest.raises(TypeError, match="no overload"):
        fake.setTcp([0.0] * 6, True)  # one argument too many
    assert fake.moveL([[0.0] * 9], True) is True
    assert fake.moveJ([0.0] * 6, 1.0, 2.0, True) is True
    assert isinstance(fake, rtde_control.RTDEControlInterface)


def moves(log):
    return [c for c in log if c[0] in ("moveJ", "moveL")]


def test_rtde_adapter_call_sequence(good_path):
    log = []
    fake = FakeRtde(log)
    robot = URRtdeRobot(
        "10.0.0.5", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None
    )
    robot.connect()
    robot.execute(good_path, speed_scale=1.0)
    names = [
        c[0]
        for c in log
        if c[0] in ("RTDEControlInterface", "RTDEReceiveInterface", "setTcp", "moveJ", "moveL")
    ]
    assert names == ["RTDEReceiveInterface", "RTDEControlInterface", "setTcp", "moveJ", "moveL"]
    mj, ml = moves(log)
    np.testing.assert_allclose(mj[1], good_path.joints[0])
    assert mj[2] == pytest.approx(0.25) and mj[3] == pytest.approx(2.0 * 0.25**2) and mj[4] is True
    path_arg = np.array(ml[1])
    assert path_arg.shape == (len(good_path) - 1, 9)
    np.testing.assert_allclose(path_arg[:, :6], good_path.pose_vectors[1:], atol=1e-12)
    # first run: at most 0.25 x 0.25 m/s, and the timing's own speeds at that scale
    assert path_arg[:, 6].max() <= 0.25 * 0.25 + 1e-12
    np.testing.assert_allclose(path_arg[:, 6], move_speeds(good_path, RobotLimits().scaled(0.25))[1:])
    assert path_arg[-1, 8] == 0.0
    robot.disconnect()
    assert [c[0] for c in log[-2:]] == ["disconnect", "disconnect"]


def test_rtde_failing_path_is_never_sent(bad_path):
    log = []
    fake = FakeRtde(log)
    robot = URRtdeRobot("h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None)
    robot.connect()
    with pytest.raises(PathCheckError):
        robot.execute(bad_path)
    assert moves(log) == [] and not any(c[0] == "setTcp" for c in log)


def test_rtde_protective_stop_and_disconnect_are_reported(good_path):
    for kwargs, exc, text in (
        (dict(protective_after=1), ProtectiveStopError, "protective stop"),
        (dict(disconnect_after=1), RobotConnectionError, "lost"),
    ):
        log = []
        fake = FakeRtde(log, **kwargs)
        robot = URRtdeRobot(
            "h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None
        )
        robot.connect()
        with pytest.raises(exc, match=text):
            robot.execute(good_path)
        assert [c[0] for c in moves(log)] == ["moveJ"]  # no retry, no further move


def test_rtde_stop_stops_at_once(good_path):
    log = []
    holder = {}
    fake = FakeRtde(log, busy_polls=1000, on_poll=lambda n: holder["robot"].stop() if n == 3 else None)
    robot = URRtdeRobot("h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None)
    holder["robot"] = robot
    robot.connect()
    robot.execute(good_path)
    assert [c[0] for c in log if c[0] in ("stopL", "stopJ")] == ["stopL", "stopJ"]
    assert [c[0] for c in moves(log)] == ["moveJ"]
    assert fake.polls == 3


def test_rtde_connection_failure_is_one_clear_error():
    def refuse(host):
        raise RuntimeError("One of the RTDE input registers are already in use!")

    robot = URRtdeRobot("192.168.1.9", control_factory=refuse, receive_factory=refuse)
    with pytest.raises(RobotConnectionError, match="192.168.1.9.*already in use"):
        robot.connect()
    assert not robot.is_connected


def test_rtde_move_without_progress_report_finishes_after_the_grace_time(good_path):
    log = []
    fake = FakeRtde(log, busy_polls=0)  # the controller never reports a running operation
    robot = URRtdeRobot(
        "h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None, poll_s=0.1
    )
    robot.connect()
    robot.execute(good_path)
    assert robot.state().status == "done"
    assert fake.polls == 2 * 11  # moveJ and moveL each wait 1 s of 0.1 s polls (11 polls)


def test_rtde_long_path_goes_in_parts_that_end_at_rest(good_path):
    log = []
    fake = FakeRtde(log)
    robot = URRtdeRobot(
        "h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None, max_moves=10
    )
    robot.connect()
    robot.execute(good_path)
    parts = [np.array(c[1]) for c in moves(log) if c[0] == "moveL"]
    assert len(parts) == int(np.ceil((len(good_path) - 1) / 10)) and all(len(p) <= 10 for p in parts)
    np.testing.assert_allclose(np.vstack(parts)[:, :6], good_path.pose_vectors[1:], atol=1e-12)
    assert all(p[-1, 8] == 0.0 for p in parts)  # blend 0 where a part ends
    assert robot.state().status == "done"


def test_rtde_freedrive_on_and_off_and_no_run_while_it_is_on(good_path):
    log = []
    fake = FakeRtde(log)
    robot = URRtdeRobot("h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None)
    with pytest.raises(RobotConnectionError, match="not connected"):
        robot.set_freedrive(True)
    robot.connect()
    robot.set_freedrive(True)
    assert log[-1] == ("freedriveMode",)
    assert robot.state().status == "freedrive"
    with pytest.raises(RobotError, match="freedrive"):
        robot.execute(good_path, speed_scale=1.0)
    assert moves(log) == []
    robot.set_freedrive(False)
    assert log[-1] == ("endFreedriveMode",) and robot.state().status == "idle"
    fake.tcp_offset = [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
    np.testing.assert_array_equal(robot.tcp_offset(), [0.0, 0.0, 0.15, 0.0, 0.0, 0.0])


def test_rtde_freedrive_refused_by_the_controller_is_an_error():
    log = []
    fake = FakeRtde(log)
    answer = fake._answer
    fake._answer = lambda name, args: False if name == "freedriveMode" else answer(name, args)
    robot = URRtdeRobot("h", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None)
    robot.connect()
    with pytest.raises(RobotError, match="refused freedrive on"):
        robot.set_freedrive(True)
    assert robot.state().status == "idle"
