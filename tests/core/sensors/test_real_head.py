import subprocess
import sys

import cv2
import numpy as np
import pytest

from tests.core.sensors.real_fakes import (
    COLOUR_WH,
    DEPTH_SCALE_M,
    DEPTH_WH,
    THERMAL_WH,
    FakeCapture,
    FakeClock,
    FakeHarvester,
    FakeRealSense,
    thermal_counts,
    write_rig_calibration,
)
from thermoteach_app.core.sensors.base import Sensor
from thermoteach_app.core.sensors.real import (
    ClockMapper,
    DeviceError,
    GigEThermalCamera,
    MissingSdkError,
    NearestMatcher,
    RealSenseCamera,
    RealSensorHead,
    UvcThermalCamera,
    counts_to_celsius,
)
from thermoteach_app.errors import InputFileError

T0 = 1.7e9  # host wall clock (s) of RealSense global-time stamps
OFFSET = 95.0  # host - device clock of the thermal camera
LATENCY = 0.003  # the thermal camera's smallest transfer latency


def depth_time(k: int) -> float:
    return T0 + k / 30.0


def thermal_host(j: int) -> float:
    """True host-clock capture time of thermal frame j (60 Hz, 2 ms after the depth clock)."""
    return T0 + 0.002 + j / 60.0


def make_head(
    tmp_path, thermal_frames, *, colour_ms=None, max_skew_s=0.01, n_framesets=None, log=None, full=True
):
    log = [] if log is None else log
    rs = FakeRealSense(
        lambda k: depth_time(k) * 1e3, colour_ms, log=log, n_framesets=n_framesets,
        rotation=np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    )  # fmt: skip
    clock = FakeClock()
    # arrival = capture + offset + latency; frame 0 arrives with the smallest latency
    harv = FakeHarvester(
        thermal_frames,
        device_s=lambda j: thermal_host(j) - OFFSET,
        arrival_s=lambda j: thermal_host(j) + LATENCY * (1.0 + 0.5 * (j % 3 != 0 and j > 0)),
        clock=clock,
        log=log,
    )
    cam = RealSenseCamera("123", depth_size=DEPTH_WH, colour_size=COLOUR_WH, fps=30, rs_module=rs)
    thermal = GigEThermalCamera("/opt/producer.cti", resolution_k=0.04, harvester_factory=harv, clock=clock)
    calib = write_rig_calibration(tmp_path / "rig.yaml", full=full)
    head = RealSensorHead(cam, thermal, calib, max_skew_s=max_skew_s, max_consecutive_drops=20)
    return head, log


def reference_pairs(depth_ks, thermal_js, max_skew_s):
    """Independent reference: each depth frame's nearest thermal frame (mapped clock) within the skew."""
    out = []
    for k in depth_ks:
        best = min(thermal_js, key=lambda j: abs(thermal_host(j) + LATENCY - depth_time(k)))
        if abs(thermal_host(best) + LATENCY - depth_time(k)) <= max_skew_s:
            out.append((k, best))
    return out


def test_counts_to_celsius_closed_form():
    counts = np.array([[0, 6829, 7400], [7500, 16383, 29515]], np.uint16)
    for res in (0.04, 0.01):
        got = counts_to_celsius(counts, res)
        assert got.dtype == np.float32 and got.shape == counts.shape
        np.testing.assert_allclose(got, counts.astype(float) * res - 273.15, atol=2e-5)
    assert counts_to_celsius(np.array([29515]), 0.01)[0] == pytest.approx(22.0, abs=1e-5)
    with pytest.raises(ValueError, match="resolution_k"):
        counts_to_celsius(counts, 0.0)


def test_clock_mapper_recovers_offset_plus_minimum_latency():
    m = ClockMapper(window=50)
    rng = np.random.default_rng(0)
    device = np.arange(200) / 60.0
    latency = 0.002 + rng.exponential(0.004, 200)
    latency[7] = 0.0015  # the fastest frame
    mapped = [m.to_host(d, d + 12.5 + lat) for d, lat in zip(device, latency, strict=True)]
    # after the fastest frame, every frame maps to device + offset + 1.5 ms (within the window)
    np.testing.assert_allclose(np.array(mapped[7:57]) - device[7:57], 12.5 + 0.0015, atol=1e-9)
    assert m.offset_s is not None and m.offset_s >= 12.5 + 0.0015 - 1e-12


def test_nearest_matcher_matches_nearest_and_never_reuses():
    m: NearestMatcher[int] = NearestMatcher(max_skew_s=0.01)
    for j, t in enumerate([0.0, 0.016, 0.033, 0.05]):
        m.push(t, j)
    assert m.match(0.03).item == 2  # nearest of 0.016 / 0.033
    # frames 0..2 are gone; 0.05 is 16 ms from 0.034: too far, the depth frame is dropped
    assert m.match(0.034) is None and m.drops == {"thermal_skew": 1}
    assert m.match(0.045).item == 3
    assert m.match(0.05) is None and m.drops["no_thermal"] == 1


def test_nearest_matcher_counts_skew_and_empty_drops():
    m: NearestMatcher[int] = NearestMatcher(max_skew_s=0.01)
    assert m.match(1.0) is None and m.drops["no_thermal"] == 1
    m.push(1.0, 0)
    assert m.match(1.02) is None and m.drops["thermal_skew"] == 1
    m.push(1.05, 1)
    hit = m.match(1.045)
    assert hit is not None and hit.item == 1 and m.matched == 1
    assert m.match(1.05) is None  # frame 1 was used: not handed out twice


def test_head_call_sequence_and_frames(tmp_path):
    head, log = make_head(tmp_path, range(40))
    assert log == []  # building connects nothing
    assert isinstance(head, Sensor)
    head.connect()
    frames = [head.read() for _ in range(5)]
    head.close()
    calls = [c[0] for c in log]
    # configure, then start, then frames, then stop
    assert calls[:3] == ["enable_device", "enable_stream", "enable_stream"]
    assert log[1] == ("enable_stream", "depth", *DEPTH_WH, "z16", 30)
    assert log[2] == ("enable_stream", "color", *COLOUR_WH, "rgb8", 30)
    assert calls.index("start") < calls.index("wait_for_frames")
    assert ("set", "PixelFormat", "Mono14") in log and ("add_file", "/opt/producer.cti") in log
    assert calls[-4:] == ["stop", "destroy", "reset", "stop"]  # thermal stopped, then the RealSense
    assert calls.count("wait_for_frames") == 5
    expected = reference_pairs(range(5), range(40), 0.01)
    assert [(f.index, j) for f, (_, j) in zip(frames, expected, strict=True)] == [
        (i, 2 * i) for i in range(5)
    ]
    for f, (k, j) in zip(frames, expected, strict=True):
        # depth: counts * scale metres, 0 -> NaN
        np.testing.assert_allclose(f.depth_m[1:, 1:], (1000 + k) * DEPTH_SCALE_M, rtol=1e-6)
        assert np.isnan(f.depth_m[0, 0]) and f.depth_m.dtype == np.float32
        assert f.rgb.shape == (COLOUR_WH[1], COLOUR_WH[0], 3) and f.rgb[0, 0, 0] == k
        np.testing.assert_allclose(f.thermal_c, thermal_counts(j) * 0.04 - 273.15, atol=2e-5)
        assert f.thermal_c.shape == THERMAL_WH[::-1]
        t0 = depth_time(0)
        assert f.timestamps["depth"] == pytest.approx(depth_time(k) - t0, abs=1e-6)
        assert f.timestamps["thermal"] == pytest.approx(thermal_host(j) + LATENCY - t0, abs=1e-6)
    assert head.drops == {}
    assert head.metadata()["frames_delivered"] == 5 and head.truth() is None


def test_skewed_thermal_timestamps_drop_frames(tmp_path):
    thermal = [j for j in range(60) if not 6 <= j <= 9]  # a 4-frame gap in the thermal stream
    head, _ = make_head(tmp_path, thermal)
    head.connect()
    frames = [head.read() for _ in range(6)]
    expected = reference_pairs(range(10), thermal, 0.01)[:6]
    assert [k for k, _ in expected] == [0, 1, 2, 5, 6, 7]
    t0 = depth_time(0)
    got = [round(f.timestamps["depth"] + t0 - T0, 6) for f in frames]
    assert got == [round(depth_time(k) - T0, 6) for k, _ in expected]
    for f, (_, j) in zip(frames, expected, strict=True):
        np.testing.assert_allclose(f.thermal_c, thermal_counts(j) * 0.04 - 273.15, atol=2e-5)
    assert head.drops == {"thermal_skew": 2}
    assert [f.index for f in frames] == list(range(6))
    head.close()


def test_colour_skew_drops_the_frameset(tmp_path):
    head, _ = make_head(
        tmp_path, range(40), colour_ms=lambda k: (depth_time(k) + (0.02 if k == 1 else 0)) * 1e3
    )
    head.connect()
    a, b = head.read(), head.read()
    assert head.drops == {"rgb_skew": 1}
    assert b.timestamps["depth"] == pytest.approx(2 / 30.0, abs=1e-6)
    assert a.timestamps["thermal"] < b.timestamps["thermal"]
    head.close()


def test_dead_thermal_camera_gives_a_clear_error(tmp_path):
    head, _ = make_head(tmp_path, [])
    head.connect()
    with pytest.raises(DeviceError, match="no synchronized frame in 20 .*no_thermal"):
        head.read()
    head.close()


def test_device_intrinsics_are_the_default_without_calibrated_ones(tmp_path):
    head, _ = make_head(tmp_path, range(10), full=False)
    with pytest.raises(DeviceError, match="connect first"):
        _ = head.rig
    head.connect()
    rig = head.rig
    assert rig.depth_camera.fx == 61.0 and rig.rgb_camera.fx == 71.0
    assert (rig.depth_camera.width, rig.depth_camera.height) == DEPTH_WH
    # rs.extrinsics stores the rotation column-major
    np.testing.assert_allclose(rig.T_sensor_rgb.rotation, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(rig.T_sensor_thermal.translation, [0.05, 0, 0])
    head.close()


def test_calibration_without_thermal_pose_is_refused(tmp_path):
    import cv2 as _cv2  # noqa: F401 - the calibration writer's dependency

    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, write_calibration

    path = write_calibration(tmp_path / "rgb_only.yaml", CalibrationRecord())
    rs = FakeRealSense(lambda k: k * 33.0)
    with pytest.raises(InputFileError, match=r"rgb_only\.yaml.*thermal"):
        RealSensorHead(RealSenseCamera(rs_module=rs), UvcThermalCamera(capture_factory=FakeCapture([])), path)


def test_calibration_size_mismatch_names_the_file(tmp_path):
    rs = FakeRealSense(lambda k: k * 33.0)
    calib = write_rig_calibration(tmp_path / "rig.yaml")
    cam = RealSenseCamera(depth_size=(848, 480), colour_size=COLOUR_WH, rs_module=rs)
    head = RealSensorHead(cam, UvcThermalCamera(capture_factory=FakeCapture([])), calib)
    with pytest.raises(InputFileError, match=r"rig\.yaml: depth_camera is 64x48.*848x480"):
        head.connect()
    assert rs.log[-1] == ("stop",)  # the RealSense is stopped again


def test_uvc_camera_y16_centikelvin():
    h, w = THERMAL_WH[1], THERMAL_WH[0]
    counts = np.full((h, w), 29515, np.uint16)
    counts[3, 4] = 30815  # 35.0 C
    cap = FakeCapture([counts, counts.reshape(-1).view(np.uint8).reshape(1, -1), np.zeros((5, 5), np.uint16)])
    clock = FakeClock(42.0)
    cam = UvcThermalCamera("/dev/video2", width=w, height=h, capture_factory=cap, clock=clock)
    assert cap.log == []
    cam.connect()
    assert cap.log[0] == ("open", "/dev/video2", cv2.CAP_V4L2)
    assert ("set", cv2.CAP_PROP_CONVERT_RGB, 0) in cap.log
    assert ("set", cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"Y16 ")) in cap.log
    for _ in range(2):  # 16-bit image, then the same as raw little-endian bytes
        img = cam.grab(1.0)
        assert img is not None and img.time_s == 42.0
        np.testing.assert_allclose(img.temperature_c, counts * 0.01 - 273.15, atol=2e-5)
        assert img.temperature_c[3, 4] == pytest.approx(35.0, abs=1e-4)
    with pytest.raises(DeviceError, match="Y16"):
        cam.grab(1.0)
    assert cam.grab(1.0) is None  # no frame
    cam.close()
    cam.close()
    assert cap.log.count(("release",)) == 1


def test_gige_node_failure_and_no_device_are_clear(tmp_path):
    clock = FakeClock()
    bad = FakeHarvester([], lambda j: 0.0, lambda j: 0.0, clock, bad_node="TemperatureLinearMode")
    cam = GigEThermalCamera("/x.cti", harvester_factory=bad)
    with pytest.raises(DeviceError, match="TemperatureLinearMode"):
        cam.connect()
    assert bad.log[-2:] == [("destroy",), ("reset",)]
    none = FakeHarvester([], lambda j: 0.0, lambda j: 0.0, clock, n_devices=0)
    with pytest.raises(DeviceError, match="no GenICam camera"):
        GigEThermalCamera("/x.cti", harvester_factory=none).connect()
    with pytest.raises(DeviceError, match="not connected"):
        GigEThermalCamera("/x.cti").grab(0.1)


def test_missing_sdk_gives_the_package_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails as if not installed
    monkeypatch.setitem(sys.modules, "harvesters.core", None)
    monkeypatch.setitem(sys.modules, "harvesters", None)
    with pytest.raises(MissingSdkError, match=r"pip install pyrealsense2"):
        RealSenseCamera().connect()
    with pytest.raises(MissingSdkError, match=r"pip install harvesters"):
        GigEThermalCamera("/x.cti").connect()
    head = RealSensorHead(
        RealSenseCamera(), GigEThermalCamera("/x.cti"), write_rig_calibration(tmp_path / "r.yaml")
    )
    with pytest.raises(MissingSdkError, match=r"thermoteach\[realsense\]"):
        head.connect()


def test_nothing_connects_or_loads_an_sdk_at_import():
    code = (
        "import sys\n"
        "import thermoteach_app.core.devices, thermoteach_app.core.sensors.real\n"
        "bad = [m for m in ('pyrealsense2', 'harvesters', 'rtde_control', 'rtde_receive') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
