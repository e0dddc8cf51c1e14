"""End to end: ``thermoteach check|export|run`` on a contact path from the simulated cell.

The stroke is the paper's experiment: a 15 cm straight line on the plate (the table plane
z = 0.01 m of the cell's world frame), normals +z world, written in the 3D sensor's frame with
the simulated rig's ``T_base_sensor``, as ``thermoteach process`` would write it.
"""

import functools
import json
import re
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from thermoteach_app.cli import build_parser, main
from thermoteach_app.cli import robot as robot_cli
from thermoteach_app.core.contact_path import ContactPath, save_contact_path
from thermoteach_app.core.robot import urscript as urscript_module
from thermoteach_app.core.robot.interpolate import pose_from_vectors, tcp_matrix
from thermoteach_app.core.robot.kinematics import forward_kinematics, forward_kinematics_frames, get_model
from thermoteach_app.core.sensors.simulated.rig import CellLayout, default_rig

NUM = r"-?\d+\.\d+"
VEC6 = rf"{NUM}(?:, {NUM}){{5}}"
MOVE = re.compile(rf"^  (movel|movep)\(p\[({VEC6})\], a=({NUM}), v=({NUM}), r=({NUM})\)$")
MOVEJ = re.compile(rf"^  movej\(\[({VEC6})\], a=({NUM}), v=({NUM}), r=0\)$")
SET_TCP = re.compile(rf"^  set_tcp\(p\[({VEC6})\]\)$")


def vec(text):
    return np.array([float(x) for x in text.split(",")])


def parse_urscript(text):
    """A strict reading of the exported program: every line must be one of the known forms."""
    lines = text.splitlines()
    m = re.fullmatch(r"def ([A-Za-z][A-Za-z0-9_]*)\(\):", lines[0])
    assert m, lines[0]
    name = m.group(1)
    assert lines[-2:] == ["end", f"{name}()"], lines[-2:]
    assert lines[1].startswith("  # ") and "\n" not in lines[1]
    header = [ln for ln in lines[1:] if ln.startswith("  # ")]
    lines = [lines[0]] + [ln for ln in lines[1:] if not ln.startswith("  # ")]
    tcp = vec(SET_TCP.match(lines[1]).group(1))
    mj = MOVEJ.match(lines[2])
    assert mj, lines[2]
    moves = [MOVE.match(ln) for ln in lines[3:-2]]
    assert all(moves), [ln for ln, mv in zip(lines[3:-2], moves, strict=True) if not mv][:1]
    return {
        "name": name,
        "header": header,
        "movej_a": float(mj.group(2)),
        "movej_v": float(mj.group(3)),
        "tcp": tcp,
        "q0": vec(mj.group(1)),
        "kind": {mv.group(1) for mv in moves},
        "poses": np.array([vec(mv.group(2)) for mv in moves]),
        "a": np.array([float(mv.group(3)) for mv in moves]),
        "v": np.array([float(mv.group(4)) for mv in moves]),
        "r": np.array([float(mv.group(5)) for mv in moves]),
    }


def cell_line_world(n=15, shift=(0.0, 0.0, 0.0)):
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([-0.075 + 0.15 * t, np.zeros(n), np.full(n, 0.01)]) + np.asarray(shift)


def write_cell_contact(tmp_path, world, name="contact_path.json", times=None):
    layout, rig = CellLayout(), default_rig(depth_scale=0.1, rgb_scale=0.1)
    T_sensor_world = layout.T_world_sensor.inverse()  # noqa: N806
    n = len(world)
    cp = ContactPath(
        times_s=np.arange(n) * 0.2 if times is None else times,
        positions_sensor_m=T_sensor_world.apply(world),
        normals_sensor=T_sensor_world.apply_vectors(np.tile([0.0, 0.0, 1.0], (n, 1))),
        confidence=np.full(n, 0.9),
        frame_indices=np.arange(n) * 2,
        T_base_sensor=rig.T_base_sensor,
        recording="rec/sim_line",
        method="divergence",
    )
    f = tmp_path / name
    save_contact_path(f, cp)
    return f


@pytest.fixture
def line_file(tmp_path):
    return write_cell_contact(tmp_path, cell_line_world())


def test_straight_line_in_the_simulated_cell_checks_exports_and_runs(tmp_path, line_file, capsys):
    layout = CellLayout()
    T_base_world = layout.T_world_base.inverse()  # noqa: N806
    line_base = T_base_world.apply(cell_line_world(2))  # the stroke's end points, base frame
    assert main(["check", str(line_file), "--robot", "ur5e"]) == 0
    assert capsys.readouterr().out.startswith("ok: all ")

    script = tmp_path / "line.script"
    assert main(["export", str(line_file), "--robot", "ur5e", "--format", "urscript", "--out", str(script),
                 "--name", "line 15cm\nend"]) == 0  # fmt: skip
    prog = parse_urscript(script.read_text(encoding="ascii"))
    assert prog["name"] == "line_15cm_end" and prog["kind"] == {"movel"}
    model = get_model("ur5e")
    # the movej target is the first waypoint: 20 mm above the line's start, tool pointing down
    T0 = forward_kinematics(model, prog["q0"]) @ tcp_matrix(prog["tcp"])  # noqa: N806
    np.testing.assert_allclose(T0[:3, 3], line_base[0] + [0, 0, 0.02], atol=1e-5)
    np.testing.assert_allclose(T0[:3, 2], [0, 0, -1], atol=1e-5)
    # the elbow of that joint solution is above the table the robot stands on
    assert forward_kinematics_frames(model, prog["q0"])[2, 2, 3] > 0.1
    T = pose_from_vectors(prog["poses"])  # noqa: N806
    np.testing.assert_allclose(T[:, :3, 2], np.tile([0, 0, -1.0], (len(T), 1)), atol=1e-5)
    # every contact move lies on the 15 cm line (z = 0.01 m world = 0.01 m base), spaced <= 10 mm
    on_table = np.abs(T[:, 2, 3] - line_base[0, 2]) < 1e-6
    contact = T[on_table, :3, 3]
    d = line_base[1] - line_base[0]
    off = contact - line_base[0] - np.outer((contact - line_base[0]) @ d / (d @ d), d)
    assert np.abs(off).max() < 1e-6 and len(contact) >= 16
    np.testing.assert_allclose(contact[[0, -1]], line_base, atol=1e-6)
    assert np.linalg.norm(np.diff(contact, axis=0), axis=1).max() <= 0.01 + 1e-6
    # blends: 0 on the last move and at touch-down / lift-off, else <= 40 % of the shorter segment
    pts = np.vstack([T0[None, :3, 3], T[:, :3, 3]])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert prog["r"][-1] == 0.0
    assert np.all(prog["r"][:-1] <= 0.4 * np.minimum(seg[:-1], seg[1:]) + 1e-5)
    first_contact = int(np.argmax(on_table))
    assert prog["r"][first_contact] == 0.0 and prog["r"][np.flatnonzero(on_table)[-1]] == 0.0
    assert 0 < prog["v"].max() <= 0.25 and np.all(prog["a"] == 0.5)

    out_json = tmp_path / "robot_path.json"
    assert main(["export", str(line_file), "--format", "json", "--out", str(out_json), "--speed", "0.1"]) == 0
    doc = json.loads(out_json.read_text())
    assert doc["format"] == "thermoteach.robot_path" and doc["timing"]["tcp_speed_m_s"] == 0.1
    assert doc["source"]["recording"] == "rec/sim_line" and doc["source"]["contact_path"] == str(line_file)
    q = np.array([w["joints"] for w in doc["waypoints"]])
    fk = forward_kinematics(model, q) @ tcp_matrix(doc["tcp"])
    Tj = pose_from_vectors([w["pose"] for w in doc["waypoints"]])  # noqa: N806
    assert np.linalg.norm(fk[:, :3, 3] - Tj[:, :3, 3], axis=1).max() < 1e-5  # 0.01 mm
    times = [w["time_s"] for w in doc["waypoints"]]
    assert times[0] == 0.0 and np.all(np.diff(times) >= 0) and times[-1] == doc["timing"]["duration_s"]
    # the robot path JSON is accepted by check, export and run, and exports the same program
    assert main(["check", str(out_json)]) == 0
    again = tmp_path / "again.script"
    assert main(["export", str(out_json), "--format", "urscript", "--out", str(again),
                 "--name", "line 15cm\nend"]) == 0  # fmt: skip
    p1, p2 = parse_urscript(script.read_text()), parse_urscript(again.read_text())
    assert p2["name"] == p1["name"] and len(p2["poses"]) == len(p1["poses"])
    np.testing.assert_allclose(p2["q0"], p1["q0"], atol=2e-6)
    # the same poses (a rotation of pi has two axis-angle vectors: compare the matrices)
    np.testing.assert_allclose(pose_from_vectors(p2["poses"]), pose_from_vectors(p1["poses"]), atol=2e-6)
    np.testing.assert_allclose(p2["r"], p1["r"], atol=1e-5)
    np.testing.assert_allclose(p2["v"], p1["v"], atol=1e-3)
    assert main(["check", str(out_json), "--robot", "ur10e"]) == 2  # wrong robot for the file
    capsys.readouterr()

    assert (
        main(["export", str(line_file), "--format", "urscript", "--move", "movep", "--out", str(script),
              "--overwrite"]) == 0
    )  # fmt: skip
    assert parse_urscript(script.read_text())["kind"] == {"movep"}
    assert (
        main(["export", str(line_file), "--format", "urscript", "--speed", "0.1", "--out", str(script),
              "--overwrite"]) == 0
    )  # fmt: skip
    assert parse_urscript(script.read_text())["v"].max() == pytest.approx(0.1)  # --speed caps every move
    stream = tmp_path / "stream.script"
    assert main(["export", str(line_file), "--format", "urscript", "--streaming", "--out", str(stream)]) == 0
    lines = stream.read_text().splitlines()
    servo = [ln for ln in lines if ln.startswith("  servoj([")]
    assert lines[0] == "def thermoteach_path():" and lines[-3:] == [
        "  stopj(2.0)",
        "end",
        "thermoteach_path()",
    ]
    last = vec(servo[-1].split("[")[1].split("]")[0])
    np.testing.assert_allclose(last, q[-1], atol=2e-6)  # ends on the last waypoint of the JSON export
    assert len(servo) * 0.002 > 1.5  # 2 ms samples of the 1.9 s trajectory (and the hold)
    # a zero TCP is run only when given explicitly
    assert main(["run", str(line_file), "--robot-ip", "10.0.0.2", "--dry-run"]) == 2
    assert "the TCP is zero" in capsys.readouterr().err
    zero = ["--tcp", "0,0,0,0,0,0"]
    for f in (line_file, out_json):
        assert main(["run", str(f), "--robot-ip", "10.0.0.2", "--dry-run", *zero]) == 0
        out = capsys.readouterr().out
        assert "dry run:" in out and "speed scale 0.25" in out and "nothing sent" in out
        # the ur_rtde call sequence it would make: setTcp, moveJ to the first waypoint's joints, moveL
        calls = [ln.split("(")[0] for ln in out.splitlines() if re.match(r"^(setTcp|moveJ|moveL)\(", ln)]
        assert calls == ["setTcp", "moveJ", "moveL"]
        mj = re.search(r"^moveJ\(\[([^\]]*)\]", out, re.M).group(1)
        np.testing.assert_allclose(vec(mj), q[0], atol=2e-6)
    assert (
        main(["run", str(line_file), "--robot-ip", "10.0.0.2", "--dry-run", "--speed-scale", "0.5", *zero])
        == 0
    )
    captured = capsys.readouterr()
    assert "speed scale 0.5" in captured.out and "above the reduced first-run speed" in captured.err


def test_a_failing_path_is_named_and_never_written_or_sent(tmp_path, capsys):
    bad = write_cell_contact(tmp_path, cell_line_world(shift=(1.5, 0.0, 0.0)), "far.json")
    assert main(["check", str(bad), "--robot", "ur5e"]) == 1
    out = capsys.readouterr().out
    fails = [ln for ln in out.splitlines() if ln.startswith("FAIL waypoint")]
    assert fails[0].startswith("FAIL waypoint 0: unreachable: ")
    assert re.search(r"fail: waypoints 0-\d+: unreachable", out)
    # an existing output (an earlier, good export) is left exactly as it was, even with --overwrite
    for fmt, name in (("urscript", "keep.script"), ("json", "keep.json")):
        target = tmp_path / name
        target.write_bytes(b"earlier export\n")
        assert main(["export", str(bad), "--format", fmt, "--out", str(target), "--overwrite"]) == 1
        assert target.read_bytes() == b"earlier export\n"
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(f".{name}")] == []
    assert "FAIL waypoint 0" in capsys.readouterr().err
    # nor sent: a listener on the script port sees no connection
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        server.settimeout(0.3)
        port = str(server.getsockname()[1])
        assert (
            main(["run", str(bad), "--robot-ip", "127.0.0.1", "--via", "script", "--script-port", port]) == 1
        )
        with pytest.raises(TimeoutError):
            server.accept()
    assert main(["run", str(bad), "--robot-ip", "127.0.0.1", "--dry-run"]) == 1


def test_run_via_the_script_port_sends_the_checked_program(line_file, capsys):
    from thermoteach_app.cli.robot import load_path

    received = []
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)

        def serve():
            conn, _ = server.accept()
            with conn:
                received.append(b"".join(iter(lambda: conn.recv(65536), b"")))

        thread = threading.Thread(target=serve)
        thread.start()
        port = str(server.getsockname()[1])
        tcp = ["--tcp", "0,0,0.15,0,0,0"]
        rc = main(
            ["run", str(line_file), "--robot-ip", "127.0.0.1", "--via", "script", "--script-port", port, *tcp]
        )
        thread.join(5)
    assert rc == 0 and "sent:" in capsys.readouterr().out
    args = build_parser().parse_args(["check", str(line_file), *tcp])
    limits = robot_cli._limits(args)
    path = load_path(line_file, None, robot_cli.plan_config(args, limits))
    expected = urscript_module.urscript_programs(path, "thermoteach_run", limits.scaled(0.25), call=False)
    # exactly one def ... end block, end its last line (no call after it: the port would run it apart)
    assert received == [expected[0].encode("ascii")]
    text = received[0].decode("ascii")
    assert (
        text.splitlines()[-1] == "end"
        and text.count("\ndef ") == 0
        and text.startswith("def thermoteach_run():")
    )
    prog = parse_urscript(text + "thermoteach_run()\n")
    np.testing.assert_allclose(prog["tcp"], [0, 0, 0.15, 0, 0, 0])
    assert prog["v"].max() <= 0.05 * 0.25 + 1e-9  # the reduced first-run speed of the contact speed


def test_long_programs_are_written_as_parts_and_stale_parts_are_reported(
    tmp_path, line_file, monkeypatch, capsys
):
    split = functools.partial(urscript_module.urscript_programs, max_moves=5)
    monkeypatch.setattr(urscript_module, "urscript_programs", split)
    out = tmp_path / "p.script"
    assert main(["export", str(line_file), "--format", "urscript", "--out", str(out)]) == 0
    files = sorted(tmp_path.glob("p*.script"))
    assert len(files) >= 4 and (tmp_path / "p_2.script").exists()
    progs = [parse_urscript((tmp_path / (f"p_{i}.script" if i > 1 else "p.script")).read_text())
             for i in range(1, len(files) + 1)]  # fmt: skip
    assert [p["name"] for p in progs[:2]] == ["thermoteach_path", "thermoteach_path_2"]
    model = get_model("ur5e")
    for prev, nxt in zip(progs[:-1], progs[1:], strict=True):
        assert prev["r"][-1] == 0.0  # each part ends at rest where the next one starts
        start = forward_kinematics(model, nxt["q0"])[:3, 3]
        np.testing.assert_allclose(start, prev["poses"][-1, :3], atol=1e-5)
    capsys.readouterr()
    monkeypatch.setattr(urscript_module, "urscript_programs", functools.partial(split.func, max_moves=1000))
    assert main(["export", str(line_file), "--format", "urscript", "--out", str(out), "--overwrite"]) == 0
    err = capsys.readouterr().err
    assert "p_2.script" in err and "earlier export" in err


def test_bad_input_is_one_line_and_exit_2(tmp_path, line_file, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something.else"}')
    assert main(["check", str(bad)]) == 2
    assert "something.else" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "missing.json")]) == 2
    assert "file not found" in capsys.readouterr().err
    bad.write_text("[" * 100_000)
    assert main(["check", str(bad)]) == 2
    assert "cannot read a JSON path" in capsys.readouterr().err
    assert (
        main(
            ["export", str(line_file), "--format", "json", "--out", str(tmp_path / "x.json"), "--speed", "3"]
        )
        == 2
    )
    assert "--speed 3 m/s must lie in [0.001, 1]" in capsys.readouterr().err
    assert main(["run", str(line_file), "--robot-ip", "h", "--dry-run", "--speed-scale", "0"]) == 2
    capsys.readouterr()
    # every motion option is bounded, checked before planning, one line naming the flag
    for argv, text in (
        (
            ["export", str(line_file), "--format", "urscript", "--out", "x", "--speed", "1e-9"],
            "--speed 1e-09 m/s",
        ),
        (
            ["run", str(line_file), "--robot-ip", "h", "--dry-run", "--speed-scale", "1e-6"],
            "--speed-scale 1e-06",
        ),
        (["check", str(line_file), "--joint-speed", "50"], "--joint-speed 50 rad/s must lie in [0.01, 3]"),
        (["check", str(line_file), "--accel", "nan"], "--accel nan m/s^2"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0], err
    for bad in (["--tcp", "0,0,0.1"], ["--tcp", "0,0,nan,0,0,0"], ["--roll", "spin"], ["--roll", "fixed:x"]):
        with pytest.raises(SystemExit) as exc:
            main(["check", str(line_file), *bad])
        assert exc.value.code == 2
    capsys.readouterr()


def test_run_reports_an_unreachable_controller_in_one_line(line_file, monkeypatch, capsys):
    import types

    def refuse(host):
        raise RuntimeError(f"Failed to connect to {host}: Connection refused")

    for name, cls in (("rtde_control", "RTDEControlInterface"), ("rtde_receive", "RTDEReceiveInterface")):
        mod = types.ModuleType(name)
        setattr(mod, cls, refuse)
        monkeypatch.setitem(sys.modules, name, mod)
    assert main(["run", str(line_file), "--robot-ip", "192.0.2.7", "--tcp", "0,0,0.1,0,0,0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("thermoteach run: error:") and "192.0.2.7" in err[-1]
    assert "Connection refused" in err[-1]


def test_help_texts_name_the_options_and_exit_codes():
    def help_of(cmd):
        return subprocess.run(
            [sys.executable, "-m", "thermoteach_app.cli", cmd, "--help"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout

    export, check, run = help_of("export"), help_of("check"), help_of("run")
    assert "--format {urscript,json}" in export and "--out OUT" in export and "nothing is written" in export
    assert "exit code 0 if all pass, 1 if any fails" in " ".join(check.split())
    assert "--speed-scale" in run and "--dry-run" in run and "--via {rtde,script}" in run
    assert "default 0.25" in run


def test_a_failed_write_leaves_the_earlier_parts_untouched(tmp_path):
    from thermoteach_app.cli.robot import _part_files, _write_texts_atomic

    files = _part_files(tmp_path / "p.script", 2)
    for f in files:
        f.write_text("earlier\n")
    with pytest.raises(UnicodeEncodeError):  # the second part cannot be written
        _write_texts_atomic(files, ["def a():\nend\na()\n", "def b():\n  # \u00fc\nend\nb()\n"])
    assert [f.read_text() for f in files] == ["earlier\n", "earlier\n"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.script", "p_2.script"]  # no temporaries
    _write_texts_atomic(files, ["def a():\nend\na()\n", "def b():\nend\nb()\n"])
    assert files[1].read_text() == "def b():\nend\nb()\n"


@pytest.mark.slow
def test_the_default_cli_path_from_a_simulated_stroke_to_a_program(tmp_path, capsys):
    """simulate (small) -> process (default: classical segmentation) -> check -> export.

    Against the simulator's ground truth: the exported program sets the given TCP, rolls the
    tool by at most 5 degrees between contact waypoints, moves along the contact part at the
    --speed given, and stays on the true stroke.
    """
    from thermoteach_app.core.contact_path import load_contact_path
    from thermoteach_app.core.evaluation import point_polyline_distances
    from thermoteach_app.core.recording import Recording
    from thermoteach_app.core.robot.interpolate import pose_from_vectors

    rec, contact = tmp_path / "rec", tmp_path / "contact.json"
    assert main(["simulate", "--object", "plate", "--stroke", "line", "--length", "0.08", "--speed", "0.04",
                 "--seed", "5", "--resolution-scale", "0.25", "--out", str(rec)]) == 0  # fmt: skip
    assert main(["process", str(rec), "--out", str(contact), "--quiet"]) == 0
    tcp, speed = [0.0, 0.0, 0.12, 0.0, 0.0, 0.0], 0.04
    common = ["--robot", "ur5e", "--tcp", ",".join(map(str, tcp)), "--speed", str(speed)]
    assert main(["check", str(contact), *common]) == 0
    script, robot_json = tmp_path / "p.script", tmp_path / "p.json"
    assert main(["export", str(contact), *common, "--format", "urscript", "--out", str(script)]) == 0
    assert main(["export", str(contact), *common, "--format", "json", "--out", str(robot_json)]) == 0
    capsys.readouterr()
    prog = parse_urscript(script.read_text(encoding="ascii"))
    doc = json.loads(robot_json.read_text())
    np.testing.assert_allclose(prog["tcp"], tcp, atol=1e-9)  # set_tcp with the TCP given
    assert any("Script" in h for h in prog["header"])  # the header says how to load it
    assert prog["movej_v"] == 1.0 and prog["movej_a"] == 2.0  # the configured joint limits
    kinds = np.array([w["kind"] for w in doc["waypoints"]])
    T = pose_from_vectors(prog["poses"])  # noqa: N806 - the moves into waypoints 1..N-1
    np.testing.assert_allclose(T, pose_from_vectors([w["pose"] for w in doc["waypoints"]])[1:], atol=2e-6)
    contact_moves = (kinds[1:] == "contact") & (kinds[:-1] == "contact")
    # the roll about the tool axis between consecutive contact waypoints (relative rotation)
    Tc = pose_from_vectors([w["pose"] for w in doc["waypoints"]])  # noqa: N806
    rel = np.einsum("nji,njk->nik", Tc[:-1, :3, :3], Tc[1:, :3, :3])
    roll = np.degrees(np.abs(np.arctan2(rel[:, 1, 0] - rel[:, 0, 1], rel[:, 0, 0] + rel[:, 1, 1])))
    assert roll[contact_moves].max() <= 5.0
    # the commanded speed along the contact part: within 10 % of --speed
    v = prog["v"][contact_moves]
    assert np.all(np.abs(v - speed) <= 0.1 * speed)
    # the flange is 0.12 m back along the tool axis from the TCP: FK of the movej's joints
    T0 = forward_kinematics(get_model("ur5e"), prog["q0"])  # noqa: N806
    np.testing.assert_allclose(T0[:3, 3] + 0.12 * T0[:3, 2], Tc[0, :3, 3], atol=1e-5)
    # on the true stroke (ground truth of the simulator, in the base frame of the rig)
    truth = Recording.open(rec).stroke_truth().polyline_sensor
    T_base_sensor = load_contact_path(contact).T_base_sensor  # noqa: N806
    d = point_polyline_distances(Tc[kinds == "contact", :3, 3], T_base_sensor.apply(truth))
    assert np.median(d) <= 1e-3 and d.max() <= 5e-3


def test_a_closed_stdout_pipe_ends_quietly(tmp_path):
    """``thermoteach run --dry-run | head``: no traceback when the reader goes away."""
    contact = write_cell_contact(tmp_path, cell_line_world(), "contact.json")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "thermoteach_app.cli",
            "run",
            str(contact),
            "--robot-ip",
            "192.0.2.10",
            "--tcp",
            "0,0,0.15,0,0,0",
            "--dry-run",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=Path(__file__).resolve().parents[2],
    )
    proc.stdout.close()  # the reader goes away before the command writes (imports take a second)
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipeError" not in err
    assert proc.returncode in (0, 141)


def test_check_says_where_the_tool_lifts_off(tmp_path, capsys):
    """Two strokes: the note names the frames either side of the lift and the gap, so that a
    lift the finger never made (points lost by the estimator) is seen before the robot runs."""
    back = cell_line_world(15, shift=(0.0, 0.04, 0.0))[::-1]  # lifted 1.4 s, back along a line 40 mm over
    world = np.vstack([cell_line_world(15), back])
    times = np.concatenate([np.arange(15) * 0.2, 2.8 + 1.4 + np.arange(15) * 0.2])
    f = write_cell_contact(tmp_path, world, times=times)
    assert main(["check", str(f), "--robot", "ur5e"]) == 0
    err = capsys.readouterr().err
    assert (
        "note: 2 strokes: the tool lifts off and approaches again after frame 28, before frame 30 "
        "(1.40 s, 40.0 mm without a contact point) (check that the finger was lifted there)"
    ) in err, err
