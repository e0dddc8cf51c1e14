"""LiveSession: the Qt-free live-view model (no display, no threads)."""

import sys
from pathlib import Path

import numpy as np
import pytest

# `tests.support` also under a bare `pytest` (see tests/ui/conftest.py)
if str(Path(__file__).resolve().parents[2]) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.support.fakes import FakeSensor  # noqa: E402
from thermoteach_app.core.sensors.base import Sensor, SensorError  # noqa: E402
from thermoteach_app.core.session import FrameUpdate, LiveSession, RateMeter  # noqa: E402
from thermoteach_app.errors import ThermoTeachError  # noqa: E402


class Recorder:
    def __init__(self, session: LiveSession) -> None:
        self.frames, self.sources, self.errors, self.finished = [], [], [], 0
        session.frame_changed.connect(lambda f, t: self.frames.append((f, t)))
        session.source_changed.connect(self.sources.append)
        session.error.connect(self.errors.append)
        session.finished.connect(self._finished)

    def _finished(self) -> None:
        self.finished += 1


def test_fake_sensor_implements_the_protocol():
    assert isinstance(FakeSensor(), Sensor)


def test_step_publishes_frames_in_order_with_truth():
    sensor = FakeSensor(n_frames=3)
    session = LiveSession(sensor, source="fake")
    rec = Recorder(session)
    frames = [session.step() for _ in range(3)]
    assert [f.index for f in frames] == [0, 1, 2]
    assert [f.index for f, _ in rec.frames] == [0, 1, 2]
    assert session.frame is frames[-1]
    np.testing.assert_array_equal(session.frame.thermal_c, sensor.expected_thermal(2))
    assert rec.frames[0][1].pressure == 0.5
    assert session.frames_published == 3
    # end of a finite source: None and one finished event, no new frame
    assert session.step() is None
    assert rec.finished == 1 and len(rec.frames) == 3
    assert session.frame is frames[-1]


def test_read_does_not_publish_until_publish():
    session = LiveSession(FakeSensor())
    rec = Recorder(session)
    update = session.read()
    assert isinstance(update, FrameUpdate) and update.frame.index == 0
    assert session.frame is None and rec.frames == []
    session.publish(update)
    assert session.frame is update.frame and len(rec.frames) == 1


def test_source_error_is_reported_and_raised():
    session = LiveSession(FakeSensor(fail_at=1))
    rec = Recorder(session)
    session.step()
    with pytest.raises(SensorError, match="frame 1 is corrupt"):
        session.step()
    assert rec.errors == ["fake sensor: frame 1 is corrupt"]


def test_report_error_keeps_one_line():
    session = LiveSession(None)
    rec = Recorder(session)
    session.report_error(ThermoTeachError("rec/index.jsonl: line 3 is truncated\ndetails"))
    session.report_error(SensorError(""))
    assert rec.errors == ["rec/index.jsonl: line 3 is truncated", "SensorError"]


def test_no_sensor():
    session = LiveSession(None, source="ignored")
    rec = Recorder(session)
    assert session.source == "" and session.frame_rate_hz == 0.0
    assert session.step() is None
    assert rec.finished == 0 and not session.can_restart
    with pytest.raises(ThermoTeachError, match="cannot be restarted"):
        session.restart()


def test_set_sensor_closes_the_old_one_and_forgets_the_frame():
    old, new = FakeSensor(), FakeSensor(frame_rate_hz=10.0)
    session = LiveSession(old, source="old")
    rec = Recorder(session)
    session.step()
    session.set_sensor(new, source="new")
    assert old.closed and not new.closed
    assert session.frame is None and session.source == "new" and session.frame_rate_hz == 10.0
    assert rec.sources == ["new"]
    assert session.step().index == 0


def test_restart_reopens_from_the_beginning():
    made = []

    def reopen():
        made.append(FakeSensor())
        return made[-1]

    session = LiveSession(reopen(), source="fake", reopen=reopen)
    rec = Recorder(session)
    for _ in range(4):
        session.step()
    session.restart()
    assert len(made) == 2 and made[0].closed
    assert session.sensor is made[1] and session.source == "fake"
    assert session.step().index == 0
    assert rec.sources == ["fake"]


def test_failed_restart_leaves_no_sensor():
    def reopen():
        raise ThermoTeachError("rec: gone")

    first = FakeSensor()
    session = LiveSession(first, source="fake", reopen=reopen)
    with pytest.raises(ThermoTeachError, match="rec: gone"):
        session.restart()
    assert first.closed and session.sensor is None and session.source == ""


def test_pixel_queries_match_the_frame():
    sensor = FakeSensor()
    session = LiveSession(sensor)
    assert session.thermal_at(0, 0) is None  # no frame yet
    session.step()
    t = sensor.expected_thermal(0)
    u0, v0 = sensor.spot_center(0)
    assert session.thermal_at(int(u0), int(v0)) == pytest.approx(float(t[int(v0), int(u0)]))
    assert session.thermal_at(int(u0), int(v0)) == pytest.approx(22.0 + 8.0, abs=1e-4)
    cam = sensor.rig.depth_camera
    assert session.depth_at(3, 5) == pytest.approx(0.9 + 0.006 + 0.005, rel=1e-6)
    assert session.depth_at(cam.width // 2, cam.height // 2) is None  # NaN hole
    assert session.depth_at(cam.width, 0) is None and session.thermal_at(-1, 0) is None


def test_rate_meter_against_a_fake_clock():
    now = [0.0]
    meter = RateMeter(window=4, clock=lambda: now[0])
    assert meter.rate_hz == 0.0
    for _ in range(10):
        meter.tick()
        now[0] += 0.04
    assert meter.rate_hz == pytest.approx(25.0)
    meter.reset()
    assert meter.rate_hz == 0.0
    with pytest.raises(ValueError, match="window"):
        RateMeter(window=0)
