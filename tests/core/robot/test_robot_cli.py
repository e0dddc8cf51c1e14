import json
import re

import numpy as np
import pytest
from robot_support import T_BASE_SENSOR, stroke_sensor

from thermoteach_app.cli import main
from thermoteach_app.core.contact_path import ContactPath, save_contact_path
from thermoteach_app.core.robot.pathjson import load_robot_path


def write_contact(tmp_path, positions, normals, name="contact.json"):
    n = len(positions)
    cp = ContactPath(
        times_s=np.arange(n) * 0.1,
        positions_sensor_m=positions,
        normals_sensor=normals,
        confidence=np.full(n, 0.9),
        frame_indices=np.arange(n),
        T_base_sensor=T_BASE_SENSOR,
        recording="rec/stroke1",
        method="divergence",
    )
    f = tmp_path / name
    save_contact_path(f, cp)
    return f


@pytest.fixture
def contact_file(tmp_path):
    return write_contact(tmp_path, *stroke_sensor())


def test_check_and_export_from_a_contact_path(tmp_path, contact_file, capsys):
    assert main(["check", str(contact_file), "--robot", "ur5e"]) == 0
    assert "ok: all" in capsys.readouterr().out
    script = tmp_path / "out.script"
    assert main(["export", str(contact_file), "--robot", "ur5e", "--format", "urscript", "--out", str(script),
                 "--name", "my path!", "--speed", "0.1"]) == 0  # fmt: skip
    text = script.read_text()
    assert text.startswith("def my_path_():")
    speeds = [float(v) for v in re.findall(r"movel\(.*v=([0-9.]+),", text)]
    assert max(speeds) == pytest.approx(0.1)  # --speed caps the TCP speed of every move
    out_json = tmp_path / "robot.json"
    assert main(["export", str(contact_file), "--format", "json", "--out", str(out_json)]) == 0
    path = load_robot_path(out_json)
    assert path.source["recording"] == "rec/stroke1"
    assert json.loads(out_json.read_text())["timing"]["duration_s"] > 0
    # the robot path JSON is accepted by check and export too
    assert main(["check", str(out_json)]) == 0
    assert main(["export", str(out_json), "--format", "urscript", "--out", str(tmp_path / "b.script")]) == 0
    assert main(["check", str(out_json), "--robot", "ur10e"]) == 2  # wrong robot for the file


def test_check_prints_each_failing_waypoint_and_exits_nonzero(tmp_path, capsys):
    p, n = stroke_sensor()
    base = T_BASE_SENSOR.apply(p)
    base[:, 0] += 1.2  # out of reach
    f = write_contact(tmp_path, T_BASE_SENSOR.inverse().apply(base), n)
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr().out
    fails = [ln for ln in out.splitlines() if ln.startswith("FAIL waypoint")]
    assert fails and "unreachable" in fails[0]
    out_file = tmp_path / "x.script"
    assert main(["export", str(f), "--format", "urscript", "--out", str(out_file)]) == 1
    assert not out_file.exists()
    assert main(["run", str(f), "--robot-ip", "127.0.0.1", "--dry-run"]) == 1


def test_run_dry_run_and_bad_input(tmp_path, contact_file, capsys):
    assert main(["run", str(contact_file), "--robot-ip", "10.0.0.2", "--dry-run"]) == 0
    assert "dry run" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something.else"}')
    assert main(["check", str(bad)]) == 2
    assert "something.else" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "missing.json")]) == 2


def test_run_reports_an_unreachable_controller_in_one_line(contact_file, monkeypatch, capsys):
    import sys
    import types

    def refuse(host):
        raise RuntimeError(f"Failed to connect to {host}: Connection refused")

    for name, cls in (("rtde_control", "RTDEControlInterface"), ("rtde_receive", "RTDEReceiveInterface")):
        mod = types.ModuleType(name)
        setattr(mod, cls, refuse)
        monkeypatch.setitem(sys.modules, name, mod)
    assert main(["run", str(contact_file), "--robot-ip", "192.0.2.7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "192.0.2.7" in err[0] and "Connection refused" in err[0]
