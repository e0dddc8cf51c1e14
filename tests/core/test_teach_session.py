"""The teaching session folder (Qt-free): create, record, recover after a crash, save and reopen paths."""

import numpy as np
import pytest

from tests.support.fakes import FakeSensor
from thermoteach_app.core.recording import Recording
from thermoteach_app.core.session import LiveSession
from thermoteach_app.core.teach_processing import (
    ProcessingCancelled,
    choose_segmentation,
    plan_and_check,
    process_take,
)
from thermoteach_app.core.teach_session import TeachSession, TeachSessionError


def record_frames(session, n):
    live = LiveSession(FakeSensor(), source="fake")
    live.start_recording(session.begin_recording(live.sensor))
    frames = [live.step() for _ in range(n)]
    writer = live.stop_recording()
    assert writer.frame_count == n and not live.is_recording
    return frames


def test_create_names_the_folder_by_time_and_never_reuses_one(tmp_path):
    a = TeachSession.create(tmp_path, source="fake", name="take")
    b = TeachSession.create(tmp_path, source="fake", name="take")
    assert a.folder == tmp_path / "take" and b.folder == tmp_path / "take-2"
    assert (a.folder / "session.json").is_file() and a.exports_dir.is_dir()
    assert TeachSession.open(a.folder).info["source"] == "fake"


def test_recording_through_the_live_session_holds_the_frames_read(tmp_path):
    session = TeachSession.create(tmp_path)
    frames = record_frames(session, 4)
    rec = Recording.open(session.recording_dir)
    assert rec.closed and len(rec) == 4
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(rec.frame(i).rgb, f.rgb)
        np.testing.assert_array_equal(np.isnan(rec.frame(i).depth_m), np.isnan(f.depth_m))
    with pytest.raises(TeachSessionError, match="already holds a recording"):
        session.begin_recording(FakeSensor())


def test_a_session_killed_while_recording_opens_recovered(tmp_path):
    session = TeachSession.create(tmp_path)
    writer = session.begin_recording(FakeSensor())
    sensor = FakeSensor()
    for _ in range(3):
        writer.write(sensor.read(), sensor.truth())
    # killed: the writer is never closed, and the frame in flight left half a line
    with open(session.recording_dir / "index.jsonl", "ab") as f:
        f.write(b'{"index": 3, "timest')
    opened = TeachSession.open(session.folder)
    assert len(opened.open_recording()) == 3
    assert any("recovered a recording that was not closed (3 complete frames)" in n for n in opened.notes)
    assert any("incomplete last line" in n for n in opened.notes)


def test_open_refuses_what_is_not_a_session(tmp_path):
    with pytest.raises(TeachSessionError, match="not a folder"):
        TeachSession.open(tmp_path / "nope")
    (tmp_path / "session.json").write_text('{"format": "other"}')
    with pytest.raises(TeachSessionError, match="'format' must be"):
        TeachSession.open(tmp_path)


def test_processing_can_be_cancelled_and_saves_nothing(tmp_path):
    session = TeachSession.create(tmp_path)
    record_frames(session, 3)
    with pytest.raises(ProcessingCancelled):
        process_take(session, cancelled=lambda: True)
    assert not session.contact_path_file.exists() and not session.robot_path_file.exists()


def test_too_few_contact_points_is_a_problem_not_a_crash(tmp_path):
    session = TeachSession.create(tmp_path)
    record_frames(session, 3)
    rec = session.open_recording()
    assert choose_segmentation(rec) == "classical"  # the fake's truth has no labels
    result = process_take(session)
    assert result.robot_path is None and "a robot path needs at least 2" in result.problem
    # with the estimator's reason, as process prints it (the counts of frames)
    assert "frames with a hand" in result.problem or "no hand was seen" in result.problem
    reopened = TeachSession.open(session.folder)
    assert reopened.contact_path is not None and reopened.robot_path is None
    path, report, problem = plan_and_check(reopened.contact_path)
    assert path is None and report is None and problem == result.problem
