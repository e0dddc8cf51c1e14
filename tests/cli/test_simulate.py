import json
import re
import subprocess
import sys

import numpy as np
import pytest

from thermoteach_app.cli import main
from thermoteach_app.core.recording import Recording


def test_simulate_writes_a_recording_with_truth(tmp_path, capsys):
    out = tmp_path / "rec"
    rc = main(
        [
            "simulate",
            "--object",
            "plate",
            "--stroke",
            "line",
            "--length",
            "0.05",
            "--speed",
            "0.05",
            "--seconds",
            "1.5",
            "--fps",
            "10",
            "--resolution-scale",
            "0.2",
            "--seed",
            "3",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    assert "wrote 16 frames spanning 1.5 s" in capsys.readouterr().out
    rec = Recording.open(out)
    assert len(rec) == 16 and rec.has_truth
    stroke = rec.stroke_truth()
    # the true stroke is a 5 cm straight line
    length = np.sum(np.linalg.norm(np.diff(stroke.polyline_sensor, axis=0), axis=1))
    assert abs(length - 0.05) < 1e-3
    touching = [rec.truth(i).contact_point_sensor is not None for i in range(len(rec))]
    assert any(touching) and not touching[0]  # hover first, then contact
    rc = main(["info", str(out), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert rc == 0 and info["frames"] == 16


def test_simulate_bad_input_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "thermoteach_app.cli",
            "simulate",
            "--speed",
            "-1",
            "--out",
            str(tmp_path / "r"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == ["thermoteach simulate: error: --speed -1: must lie in (0.001, 1.0]"], proc.stderr


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--resolution-scale", "0"], "--resolution-scale 0: must lie in (0.05, 2.0]"),
        (["--resolution-scale", "2.5"], "--resolution-scale 2.5: must lie in (0.05, 2.0]"),
        (["--fps", "0"], "--fps 0: must lie in (0.1, 60.0]"),
        (["--length", "5"], "--length 5: must lie in (0.005, 2.0]"),
        (["--speed", "nan"], "--speed nan: must lie in (0.001, 1.0]"),
        (["--seconds", "-1"], "--seconds -1: must lie in (0, 3600] s"),
        (["--seed", "-1"], "--seed -1: must be a non-negative integer"),
        (["--object", "no_such_mesh.stl"], "--object no_such_mesh.stl: mesh file does not exist"),
    ],
)
def test_errors_name_the_option_not_the_config_field(tmp_path, capsys, argv, message):
    out = tmp_path / "r"
    assert main(["simulate", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"thermoteach simulate: error: {message}\n"
    assert "SimulationConfig" not in err and not out.exists()


def test_every_option_maps_to_its_config_field():
    """Each SimulationConfig field the command sets has its option (a new option needs a mapping)."""
    import inspect

    from thermoteach_app.cli import simulate

    source = inspect.getsource(simulate.run)
    # the base fields simulate sets itself (the cell options map theirs in cli/cell_options.py)
    config_call = source[source.index("build_config(") : source.index("cell = SimulatedCell")]
    fields = set(re.findall(r"(\w+)=args\.", config_call))
    assert fields == set(simulate.CONFIG_FLAGS)


@pytest.mark.parametrize(("rows", "columns"), [(24, 80), (0, 0)], ids=["80x24 terminal", "unsized terminal"])
def test_progress_is_shown_on_a_terminal(tmp_path, rows, columns):
    """On a terminal (a pseudo-terminal here) stderr shows a progress bar that reaches every frame.

    0 x 0 is what an unsized pseudo-terminal reports (``script``, some CI consoles): tqdm hid its
    bar there and printed an empty line.
    """
    import fcntl
    import os
    import pty
    import struct
    import termios

    out = tmp_path / "rec"
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    proc = subprocess.Popen(
        [sys.executable, "-m", "thermoteach_app.cli", "simulate", "--seconds", "0.5", "--resolution-scale",
         "0.25", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
    )  # fmt: skip
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    stdout, _ = proc.communicate(timeout=120)
    shown = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, shown
    n = len(Recording.open(out))
    assert f"wrote {n} frames" in stdout
    assert "simulating: 100%" in shown and f"| {n}/{n} [" in shown, repr(shown)


def test_simulate_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "rec"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    rc = main(["simulate", "--seconds", "0.3", "--resolution-scale", "0.2", "--out", str(out)])
    assert rc == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "precious.txt").read_text() == "keep me"


def test_simulate_calibration_session_then_calibrate_rig(tmp_path, capsys):
    out = tmp_path / "calib"
    rc = main(["simulate", "--calibration-session", "--views", "8", "--seed", "1", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert (out / "truth.json").is_file() and (out / "touch_pairs.csv").is_file()
    rc = main(
        ["calibrate", "robot", "--pairs", str(out / "touch_pairs.csv"), "--out", str(tmp_path / "robot.yaml")]
    )
    assert rc == 0, capsys.readouterr().err
    from thermoteach_app.core.calibration.calibration_file import read_calibration
    from thermoteach_app.core.frames import Rig

    truth = Rig.from_dict(json.loads((out / "truth.json").read_text())["rig"])
    T = read_calibration(tmp_path / "robot.yaml").transforms["T_base_sensor"]
    # 0.1 mm touch noise: the registered sensor pose is within 0.5 mm of the simulator's truth
    assert np.linalg.norm(T.translation - truth.T_base_sensor.translation) < 0.5e-3


def test_simulate_with_an_estimated_calibration(tmp_path, capsys):
    """A recording made with a calibration carries it; fusion then runs on the estimated rig."""
    session = tmp_path / "calib"
    assert (
        # random poses: the session this test was written with (a guided one takes longer to render)
        main(
            [
                "simulate",
                "--calibration-session",
                "--views",
                "12",
                "--seed",
                "2",
                "--poses",
                "random",
                "--out",
                str(session),
            ]
        )
        == 0
    )
    assert main(["calibrate", "rig", str(session), "--out", str(tmp_path / "rig.yaml")]) == 0
    from thermoteach_app.core.calibration.calibration_file import load_rig
    from thermoteach_app.core.frames import Rig

    estimated = load_rig(tmp_path / "rig.yaml")
    # the session renders at half resolution: record at the same resolution
    out = tmp_path / "rec"
    rc = main(
        [
            "simulate",
            "--seconds",
            "0.3",
            "--resolution-scale",
            "0.5",
            "--calibration",
            str(tmp_path / "rig.yaml"),
            "--out",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    rec = Recording.open(out)
    np.testing.assert_allclose(rec.rig.T_sensor_thermal.matrix, estimated.T_sensor_thermal.matrix)
    true_rig = Rig.from_dict(rec.metadata["sensor"]["true_rig"])
    # estimated and true rig differ, but by less than the calibration targets (1 mm)
    d = np.linalg.norm(rec.rig.T_sensor_thermal.translation - true_rig.T_sensor_thermal.translation)
    assert 0 < d < 1e-3
    # a calibration at another resolution is refused with one clear line
    rc = main(
        [
            "simulate",
            "--seconds",
            "0.3",
            "--resolution-scale",
            "0.25",
            "--calibration",
            str(tmp_path / "rig.yaml"),
            "--out",
            str(tmp_path / "rec2"),
        ]
    )
    assert rc == 2 and "sensor delivers" in capsys.readouterr().err


def test_simulate_configures_the_cell_and_records_every_setting(tmp_path, capsys):
    out = tmp_path / "rec"
    args = [
        "simulate",
        "--length", "0.04",
        "--speed", "0.05",
        "--seconds", "2.4",
        "--resolution-scale", "0.2",
        "--view-angle", "10",
        "--sensor-azimuth", "-60",
        "--sensor-distance", "0.9",
        "--rgb-offset", "0.12,0,0",
        "--thermal-offset=-0.08,0.01,0",  # a leading minus needs the = form
        "--depth-size", "1024x768",
        "--rgb-size", "1280x1024",
        "--thermal-size", "640x512",
        "--hand-lean", "along",
        "--hand-turn-rate", "120",
        "--finger-radius", "0.0065",
        "--contact-radius", "0.004",
        "--soft-fingertip",
        "--palm-scale", "1.2",
        "--skin-rgb", "0.6,0.45,0.35",
        "--object-rgb", "0.2,0.3,0.8",
        "--depth-edge-holes", "2",
        "--whole-forearm",
        "--frame-rate", "20",
        "--depth-rate", "10",
        "--rgb-rate", "15",
        "--thermal-rate", "20",
        "--pause", "0.01:0.2",
        "--lift", "0.02:0.3",
        "--lift-height", "0.015",
        "--rest-end", "0.1",
        "--out", str(out),
    ]  # fmt: skip
    assert main(args) == 0, capsys.readouterr().err
    capsys.readouterr()
    rec = Recording.open(out)
    cfg = rec.metadata["sensor"]["config"]
    expected = {
        "sensor_view_angle_deg": 10.0,
        "sensor_azimuth_deg": -60.0,
        "sensor_distance_m": 0.9,
        "rgb_offset_sensor_m": [0.12, 0.0, 0.0],
        "thermal_offset_sensor_m": [-0.08, 0.01, 0.0],
        "depth_size": [1024, 768],
        "rgb_size": [1280, 1024],
        "thermal_size": [640, 512],
        "hand_lean": "along",
        "hand_turn_rate_deg_s": 120.0,
        "finger_width_m": 0.013,
        "contact_radius_m": 0.004,
        "soft_fingertip": True,
        "palm_scale": 1.2,
        "skin_rgb": [0.6, 0.45, 0.35],
        "object_rgb": [0.2, 0.3, 0.8],
        "depth_edge_holes_px": 2,
        "render_whole_forearm": True,
        "frame_rate_hz": 20.0,
        "depth_rate_hz": 10.0,
        "rgb_rate_hz": 15.0,
        "thermal_rate_hz": 20.0,
        "pauses": [[0.01, 0.2]],
        "lifts": [[0.02, 0.3]],
        "lift_height_m": 0.015,
        "rest_end_s": 0.1,
    }
    assert {k: cfg[k] for k in expected} == expected
    layout = rec.metadata["sensor"]["layout"]
    assert (
        abs(layout["sensor_view_angle_deg"] - 10.0) < 1e-9 and abs(layout["sensor_distance_m"] - 0.9) < 1e-9
    )
    frame = rec.frame(3)
    assert (
        frame.timestamps["depth"] == 0.1
        and frame.timestamps["rgb"] == 2 / 15
        and frame.timestamps["thermal"] == 0.15
    )
    assert frame.depth_m.shape == (154, 205) and frame.thermal_c.shape == (512, 640)
    assert rec.rig.thermal_camera.width == 640
    extra = rec.stroke_truth().extra
    assert len(extra["lifts"]) == 1 and len(extra["pauses"]) == 1 and extra["rest_end_s"] == 0.1
    lifted = [
        i
        for i in range(len(rec))
        if extra["lifts"][0][1] + 0.03 < rec.times_s()[i] < extra["lifts"][0][2] - 0.03
    ]
    assert lifted and all(rec.truth(i).contact_point_sensor is None for i in lifted)
    assert main(["info", str(out), "--verify"]) == 0
    assert "error" not in capsys.readouterr().err


def test_simulate_without_cell_options_leaves_the_defaults_to_the_config():
    from thermoteach_app.cli import build_parser
    from thermoteach_app.cli.cell_options import build_config, cell_config_kwargs
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    args = build_parser().parse_args(["simulate", "--out", "x"])
    assert cell_config_kwargs(args) == {}
    assert build_config(args) == SimulationConfig()


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--view-angle", "95"], "--view-angle"),
        (["--view-angle", "steep"], "--view-angle"),
        (["--sensor-distance", "0.1"], "--sensor-distance"),
        (["--depth-size", "640"], "--depth-size"),
        (["--thermal-size", "4x4"], "--thermal-size"),
        (["--rgb-offset", "0.1,0"], "--rgb-offset"),
        (["--hand-lean", "up"], "--hand-lean"),
        (["--hand-turn-rate", "0"], "--hand-turn-rate"),
        (["--finger-radius", "0.05"], "--finger-radius"),
        (["--finger-radius", "0.004"], "--finger-radius"),  # smaller than the 5 mm contact patch
        (["--contact-radius", "0.009"], "--contact-radius"),
        (["--palm-scale", "5"], "--palm-scale"),
        (["--skin-rgb", "1.5,0.5,0.5"], "--skin-rgb"),
        (["--object-rgb", "red"], "--object-rgb"),
        (["--depth-edge-holes", "1.5"], "--depth-edge-holes"),
        (["--depth-edge-holes", "11"], "--depth-edge-holes"),
        (["--pause", "0.05"], "--pause"),
        (["--pause", "0.05:1", "--pause", "0.5:1"], "--pause"),  # beyond the 0.15 m stroke
        (["--lift", "0:1"], "--lift"),
        (["--lift-height", "1"], "--lift-height"),
        (["--rest-end", "-2"], "--rest-end"),
        (["--thermal-rate", "5"], "--thermal-rate"),  # below the 10 fps frame clock
        (["--depth-rate", "fast"], "--depth-rate"),
    ],
)
def test_simulate_bad_cell_option_is_one_line_naming_the_flag(tmp_path, capsys, argv, flag):
    rc = main(["simulate", *argv, "--out", str(tmp_path / "r")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err
    assert not (tmp_path / "r").exists()


def test_simulate_names_the_flag_for_a_calibration_of_another_resolution(tmp_path, capsys):
    """issue 11: a half-resolution calibration is refused with the flags to use, or scaled and said so."""
    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, write_calibration
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    rig = default_rig(depth_scale=0.5, rgb_scale=0.5)
    rec = CalibrationRecord()
    rec.cameras.update({"sensor": rig.depth_camera, "rgb": rig.rgb_camera, "thermal": rig.thermal_camera})
    rec.transforms.update(
        {
            "T_sensor_rgb": rig.T_sensor_rgb,
            "T_sensor_thermal": rig.T_sensor_thermal,
            "T_base_sensor": rig.T_base_sensor,
        }
    )
    cal = write_calibration(tmp_path / "rig.yaml", rec)
    args = ["simulate", "--seconds", "0.3", "--resolution-scale", "0.25", "--calibration", str(cal)]
    assert main([*args, "--out", str(tmp_path / "rec")]) == 2
    err = capsys.readouterr().err
    assert "sensor delivers" in err and "--resolution-scale" in err and "--scale-calibration" in err
    assert main([*args, "--scale-calibration", "--out", str(tmp_path / "rec2")]) == 0
    out = capsys.readouterr().out
    assert "rgb_camera: intrinsics scaled from 640x512 to 320x256 (x0.5)" in out
    rec2 = Recording.open(tmp_path / "rec2")
    assert rec2.rig.rgb_camera.width == 320
    assert abs(rec2.rig.rgb_camera.fx - default_rig(rgb_scale=0.25).rgb_camera.fx) < 1e-6
