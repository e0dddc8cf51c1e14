import os
import textwrap

import pytest

from tests.core.sensors.real_fakes import (
    COLOUR_WH,
    DEPTH_WH,
    FakeClock,
    FakeHarvester,
    FakeRealSense,
    write_rig_calibration,
)
from thermoteach_app.core.devices import (
    DeviceConfig,
    load_device_config,
    open_calibration_source,
    open_robot,
    open_sensor,
)
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.errors import InputFileError


def write(tmp_path, text, name="devices.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


REAL = """
[sensor]
backend = "realsense-thermal"

[sensor.realsense-thermal]
calibration = "rig.yaml"
serial = "123"
depth_width = 64
depth_height = 48
colour_width = 80
colour_height = 60
fps = 30
max_skew_s = 0.008

[sensor.realsense-thermal.thermal]
source = "gige"
cti = "producer.cti"
resolution_k = 0.04

[sensor.realsense-thermal.thermal.nodes]
PixelFormat = "Mono14"
TemperatureLinearResolution = "High"

[robot]
backend = "ur-rtde"
model = "UR10e"
host = "192.168.1.10"
"""


def test_default_is_simulated_everything():
    cfg = load_device_config(None)
    assert cfg == DeviceConfig()
    assert cfg.sensor.backend == "simulated" and cfg.sensor.simulated == SimulationConfig()
    assert cfg.robot.backend == "simulated" and cfg.robot.model == "ur5e" and cfg.source is None
    from thermoteach_app.core.robot.simulated import SimulatedUR

    assert isinstance(open_robot(None), SimulatedUR)


def test_simulated_section_maps_onto_simulation_config(tmp_path):
    p = write(
        tmp_path,
        """
        [sensor.simulated]
        stroke = "arc"
        depth_scale = 0.2
        rgb_scale = 0.2
        seconds = 1
        frame_rate_hz = 5
        stream_offsets_s = [0.0, 0.01, 0.0]
        """,
    )
    cfg = load_device_config(p)
    sim = cfg.sensor.simulated
    assert sim == SimulationConfig(
        stroke="arc",
        depth_scale=0.2,
        rgb_scale=0.2,
        seconds=1.0,
        frame_rate_hz=5.0,
        stream_offsets_s=(0, 0.01, 0),
    )
    sensor = open_sensor(cfg)
    try:
        frame = sensor.read()
        assert frame.depth_m.shape == (sensor.rig.depth_camera.height, sensor.rig.depth_camera.width)
        assert sensor.frame_rate_hz == 5.0 and sensor.n_frames == 6
    finally:
        sensor.close()


def test_real_config_parses_and_opens_with_injected_sdks(tmp_path):
    write_rig_calibration(tmp_path / "rig.yaml")
    cfg = load_device_config(write(tmp_path, REAL))
    real = cfg.sensor.realsense_thermal
    assert real.calibration == tmp_path / "rig.yaml"  # relative to the configuration file
    assert real.depth_size == DEPTH_WH and real.colour_size == COLOUR_WH and real.max_skew_s == 0.008
    assert real.thermal.cti == str(tmp_path / "producer.cti") and real.thermal.kelvin_per_count == 0.04
    assert dict(real.thermal.nodes) == {"PixelFormat": "Mono14", "TemperatureLinearResolution": "High"}
    assert cfg.robot.model == "ur10e" and cfg.robot.host == "192.168.1.10"
    log: list = []
    rs = FakeRealSense(lambda k: 1000.0 + k * 1000 / 30, log=log)
    clock = FakeClock()
    harv = FakeHarvester(range(20), lambda j: 1.0 + j / 60, lambda j: 1.0 + j / 60, clock, log=log)
    head = open_sensor(cfg, realsense_module=rs, harvester_factory=harv)
    try:
        assert head.is_connected and ("enable_device", "123") in log
        assert ("set", "TemperatureLinearResolution", "High") in log
        assert head.max_skew_s == 0.008
    finally:
        head.close()
    assert log[-1] == ("stop",)

    calls: list = []
    robot = open_robot(
        cfg, control_factory=lambda h: calls.append(("ctl", h)), receive_factory=lambda h: None
    )
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot

    assert isinstance(robot, URRtdeRobot) and robot.host == "192.168.1.10" and calls == []  # not connected


def test_script_robot_and_replay(tmp_path):
    p = write(
        tmp_path,
        """
        [sensor]
        backend = "replay"
        [sensor.replay]
        path = "take1"
        loop = true
        [robot]
        backend = "script"
        host = "10.0.0.2"
        port = 30001
        """,
    )
    cfg = load_device_config(p)
    assert cfg.sensor.replay.path == tmp_path / "take1" and cfg.sensor.replay.loop
    from thermoteach_app.core.robot.script_sender import URScriptSender

    sender = open_robot(cfg)
    assert isinstance(sender, URScriptSender) and (sender.host, sender.port) == ("10.0.0.2", 30001)
    with pytest.raises(InputFileError, match="take1"):
        open_sensor(cfg)  # no such recording


def test_uvc_source_defaults_to_centikelvin(tmp_path):
    p = write(
        tmp_path,
        """
        [sensor]
        backend = "realsense-thermal"
        [sensor.realsense-thermal]
        calibration = "/abs/rig.yaml"
        [sensor.realsense-thermal.thermal]
        source = "uvc"
        device = "/dev/video2"
        """,
    )
    th = load_device_config(p).sensor.realsense_thermal.thermal
    assert th.source == "uvc" and th.device == "/dev/video2" and th.kelvin_per_count == 0.01
    assert (th.width, th.height) == (160, 120)


@pytest.mark.parametrize(
    ("text", "key", "problem"),
    [
        ('[sensor]\nbackend = "kinect"\n', "sensor.backend", "unknown backend 'kinect'"),
        ("[sensor]\nbackend = 3\n", "sensor.backend", "must be str"),
        ('[sensor]\nbakend = "simulated"\n', "sensor.bakend", "unknown key"),
        ("[camera]\nx = 1\n", "camera", "unknown section"),
        ("[sensor.simulated]\nspeed_m_s = -1.0\n", "sensor.simulated.speed_m_s", "must lie in"),
        ('[sensor.simulated]\nspeed_m_s = "fast"\n', "sensor.simulated.speed_m_s", "must be number"),
        ("[sensor.simulated]\nwarp = 9\n", "sensor.simulated.warp", "unknown key"),
        ("[sensor.simulated]\nseed = true\n", "sensor.simulated.seed", "must be int"),
        ('[sensor]\nbackend = "replay"\n', "sensor.replay.path", "missing"),
        ('[sensor.replay]\npath = "r"\nloop = "yes"\n', "sensor.replay.loop", "must be bool"),
        ('[sensor]\nbackend = "realsense-thermal"\n', "sensor.realsense-thermal.thermal.cti", "missing"),
        (
            '[sensor.realsense-thermal]\ncalibration = "r.yaml"\nmax_skew_s = 0\n[sensor.realsense-thermal.thermal]\ncti = "x"\n',
            "sensor.realsense-thermal.max_skew_s",
            "must be positive",
        ),
        (
            '[sensor.realsense-thermal]\ncalibration = "r.yaml"\n',
            "sensor.realsense-thermal.thermal.cti",
            "missing",
        ),
        (
            '[sensor.realsense-thermal]\ncalibration = "r.yaml"\n[sensor.realsense-thermal.thermal]\nsource = "usb"\n',
            "sensor.realsense-thermal.thermal.source",
            "unknown thermal camera source 'usb'",
        ),
        (
            '[sensor.realsense-thermal]\ncalibration = "r.yaml"\ndepth_width = 6.5\n[sensor.realsense-thermal.thermal]\ncti = "x"\n',
            "sensor.realsense-thermal.depth_width",
            "must be int",
        ),
        ('[robot]\nbackend = "ur-rtde"\n', "robot.host", "missing"),
        ('[robot]\nbackend = "abb"\n', "robot.backend", "unknown backend 'abb'"),
        ('[robot]\nmodel = "ur7"\n', "robot.model", "unknown robot model 'ur7'"),
    ],
)
def test_bad_files_name_the_file_and_the_key(tmp_path, text, key, problem):
    p = write(tmp_path, text, "bad.toml")
    with pytest.raises(InputFileError) as info:
        load_device_config(p)
    msg = str(info.value)
    assert msg.startswith(str(p) + ": ") and key in msg and problem in msg, msg


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(InputFileError, match="not found"):
        load_device_config(tmp_path / "nope.toml")
    p = write(tmp_path, "[sensor\nbackend = 1\n", "broken.toml")
    with pytest.raises(InputFileError, match=r"broken\.toml: not a valid TOML file.*line 1"):
        load_device_config(p)


def test_tests_never_read_a_user_configuration(tmp_path, monkeypatch):
    # a configuration in the working folder or the home folder is not picked up by the default
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    write(tmp_path, '[sensor]\nbackend = "replay"\n')
    os.makedirs(tmp_path / ".config" / "thermoteach", exist_ok=True)
    write(tmp_path / ".config" / "thermoteach", '[sensor]\nbackend = "replay"\n')
    assert load_device_config(None).sensor.backend == "simulated"


def test_app_opens_the_configured_sensor(tmp_path):
    from thermoteach_app.ui import app as app_module

    p = write(tmp_path, '[sensor.simulated]\ndepth_scale = 0.1\nrgb_scale = 0.1\nstroke = "zigzag"\n')
    args = app_module.build_parser().parse_args(["--config", str(p)])
    assert app_module.describe_default_source(args) == f"sensor of {p}"
    spec = app_module.make_default_sensor(args)
    try:
        assert spec.sensor.config.stroke == "zigzag" and spec.sensor.looping  # a live view never runs dry
        assert spec.description == f"simulated sensor from {p}"
        assert spec.sensor.read().depth_m.shape == (102, 128)
    finally:
        spec.sensor.close()
    with pytest.raises(SystemExit):
        app_module.build_parser().parse_args(["--config", str(p), "--recording", "r"])
    bad = write(tmp_path, '[sensor]\nbackend = "kinect"\n', "bad.toml")
    with pytest.raises(InputFileError, match="bad.toml: sensor.backend"):
        app_module.make_default_sensor(app_module.build_parser().parse_args(["--config", str(bad)]))


def test_the_robot_tcp_is_six_finite_numbers(tmp_path):
    from thermoteach_app.core.devices import load_device_config
    from thermoteach_app.errors import InputFileError

    f = tmp_path / "devices.toml"
    f.write_text("[robot]\ntcp = [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]\n")
    assert load_device_config(f).robot.tcp == (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    for bad in (
        "[0.0, 0.0, 0.15]",
        "[0.0, 0.0, true, 0.0, 0.0, 0.0]",
        "[0.0, 0.0, nan, 0.0, 0.0, 0.0]",
        '"0,0,0"',
    ):
        f.write_text(f"[robot]\ntcp = {bad}\n")
        with pytest.raises(InputFileError, match="robot.tcp"):
            load_device_config(f)


def test_the_guided_calibration_streams_the_real_head_without_a_rig_file(tmp_path):
    """No calibration file yet (the first calibration): the head cannot fuse and says why, but the
    calibration source streams each camera's own image, the RealSense's infrared with its depth
    (emitter off), and knows the image sizes and the 3D sensor's factory model."""
    import numpy as np

    from tests.core.sensors.real_fakes import THERMAL_WH, colour_image, infrared_image
    from thermoteach_app.core.sensors.real import DeviceError

    text = REAL.replace('calibration = "rig.yaml"\n', "")
    assert (
        "calibration"
        not in text.split("[sensor.realsense-thermal.thermal]")[0].split("[sensor.realsense-thermal]")[1]
    )
    cfg = load_device_config(write(tmp_path, text))
    assert cfg.sensor.realsense_thermal.calibration is None
    with pytest.raises(DeviceError, match="no calibration file.*guided calibration"):
        open_sensor(cfg, realsense_module=FakeRealSense(lambda k: 1000.0 + k * 33.3))
    log: list = []
    rs = FakeRealSense(lambda k: 1000.0 + k * 1000 / 30, log=log)
    harv = FakeHarvester(range(20), lambda j: 1.0 + j / 60, lambda j: 1.0 + j / 60, FakeClock(), log=log)
    src = open_calibration_source(cfg, realsense_module=rs, harvester_factory=harv)
    assert not src.connected and log == []  # made, not connected (the app connects it off the GUI thread)
    src.connect()
    try:
        assert ("enable_stream", "infrared", 1, *DEPTH_WH, "y8", 30) in log
        assert ("set_option", "emitter_enabled", 0) in log
        assert src.image_size("rgb") == COLOUR_WH and src.image_size("thermal") == THERMAL_WH
        assert (src.depth_camera.width, src.depth_camera.height) == DEPTH_WH
        f = src.render()
        k = rs.served - 1
        np.testing.assert_array_equal(f.intensity, infrared_image(k))
        np.testing.assert_array_equal(f.rgb, colour_image(k))
        assert f.depth_m.shape == DEPTH_WH[::-1] and f.thermal_c.shape == THERMAL_WH[::-1]
    finally:
        src.close()
    assert ("stop",) in log and not src.connected
    # a recording is no calibration source
    replay = load_device_config(
        write(tmp_path, '[sensor]\nbackend = "replay"\n[sensor.replay]\npath = "r"\n')
    )
    with pytest.raises(ValueError, match="needs live cameras"):
        open_calibration_source(replay)
    assert open_calibration_source(DeviceConfig()) is None  # the simulated cell: the wizard's own
