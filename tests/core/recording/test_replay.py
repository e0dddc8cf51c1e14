import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from recording_synth import DT_S, N_FRAMES, FakeSensor, small_rig, synthetic_frame, synthetic_truth

from thermoteach_app.core.recording import Recording, ReplaySensor, record
from thermoteach_app.core.sensors.base import Sensor, SensorError


def test_replay_plays_the_written_frames(rec_path: Path) -> None:
    rig = small_rig()
    sensor = ReplaySensor(rec_path)
    assert isinstance(sensor, Sensor)
    assert sensor.rig.to_dict() == rig.to_dict()
    assert sensor.frame_rate_hz == pytest.approx(1.0 / DT_S)
    assert sensor.metadata()["source"] == FakeSensor(1).metadata()
    for i in range(N_FRAMES):
        got, want = sensor.read(), synthetic_frame(rig, i)
        assert got.index == i and got.timestamps == want.timestamps
        np.testing.assert_array_equal(got.rgb, want.rgb)
        ok = ~np.isnan(want.depth_m)
        np.testing.assert_array_equal(np.isnan(got.depth_m), ~ok)
        assert np.max(np.abs(got.depth_m[ok] - want.depth_m[ok])) <= 0.5e-4 + 1e-7
        np.testing.assert_array_equal(sensor.truth().labels, synthetic_truth(rig, i).labels)
        assert sensor.truth().pressure == synthetic_truth(rig, i).pressure
    assert sensor.read() is None and sensor.truth() is None
    sensor.close()
    with pytest.raises(SensorError, match="closed"):
        sensor.read()


def test_replay_loop_keeps_time_running(rec_path: Path) -> None:
    with ReplaySensor(rec_path, loop=True) as sensor:
        frames = [sensor.read() for _ in range(2 * N_FRAMES + 2)]
    assert [f.index for f in frames] == list(range(2 * N_FRAMES + 2))
    times = np.array([f.time_s for f in frames])
    np.testing.assert_allclose(np.diff(times), DT_S, rtol=1e-9)
    np.testing.assert_array_equal(frames[N_FRAMES].rgb, frames[0].rgb)


def test_replay_realtime_paces_reads(rec_path: Path) -> None:
    sensor = ReplaySensor(rec_path, realtime=True)
    t0 = time.monotonic()
    while sensor.read() is not None:
        pass
    elapsed = time.monotonic() - t0
    assert elapsed >= (N_FRAMES - 1) * DT_S - 0.005


def test_record_a_replay_copies_the_recording_bit_for_bit(rec_path: Path, tmp_path: Path) -> None:
    copy = record(ReplaySensor(rec_path), tmp_path / "copy")
    a, b = Recording.open(rec_path), Recording.open(copy)
    assert len(b) == N_FRAMES and b.has_truth
    assert b.metadata["sensor"]["kind"] == "replay"
    np.testing.assert_array_equal(b.stroke_truth().polyline_sensor, a.stroke_truth().polyline_sensor)
    for i in range(N_FRAMES):
        for s in ("depth", "rgb", "thermal"):
            name = f"{s}/{i:06d}.png"
            ia = cv2.imread(str(rec_path / name), cv2.IMREAD_UNCHANGED)
            ib = cv2.imread(str(copy / name), cv2.IMREAD_UNCHANGED)
            np.testing.assert_array_equal(ia, ib)
        assert a.frame(i).timestamps == b.frame(i).timestamps


def test_replay_of_an_empty_recording(tmp_path: Path) -> None:
    path = record(FakeSensor(0), tmp_path / "empty")
    sensor = ReplaySensor(path, loop=True)
    assert len(sensor.recording) == 0 and sensor.read() is None
    assert sensor.frame_rate_hz == pytest.approx(1.0 / DT_S)
