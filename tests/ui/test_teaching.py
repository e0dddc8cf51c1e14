"""Teaching sessions: Record/Stop into a session folder, processing in a worker, Open session."""

import json

import numpy as np
import pytest

from tests.support.fakes import FakeSensor
from tests.support.qt import EventLoopProbe
from tests.support.sim import fake_recording_spec, small_cell_spec
from thermoteach_app.core.contact_path import load_contact_path
from thermoteach_app.core.recording import Recording
from thermoteach_app.core.robot.pathjson import load_robot_path
from thermoteach_app.core.session import LiveSession
from thermoteach_app.core.teach_processing import ProcessingCancelled
from thermoteach_app.ui.workers import TaskWorker


def open_spec(qtbot, window, spec, timeout=30000, factory=None):
    """Open ``spec`` as the window's source; ``factory`` (default: ``spec`` again) is what the
    window calls to reopen the preview after a take: a real one makes a fresh sensor, since the
    window closes the preview's sensor when the take replaces it."""
    with qtbot.waitSignal(window.source_opened, timeout=timeout) as blocker:
        window.open_source(factory or (lambda: spec), spec.description)
    assert blocker.args == [True]


def test_record_stop_writes_the_frames_read_into_the_session(qtbot, make_window, dialogs, tmp_path):
    window = make_window(LiveSession(None), sessions_root=tmp_path / "sessions")
    open_spec(qtbot, window, fake_recording_spec())
    live = window.session
    qtbot.waitUntil(lambda: live.frames_published >= 2, timeout=5000)
    controls = window.controls
    assert controls.record_button.text() == "\N{BLACK CIRCLE}  Record   (F5)"
    shown = []
    live.frame_changed.connect(lambda f, t: shown.append(f.index) if live.is_recording else None)
    window.record_action.trigger()
    assert live.is_recording
    session = window.teach_session
    assert session.folder.parent == tmp_path / "sessions"
    assert window.status_strip.session_field.value.text() == session.folder.name
    assert window.windowTitle() == f"ThermoTeach \N{EM DASH} {session.name}"
    assert controls.record_button.text() == "\N{BLACK SQUARE}  Stop   (F5)"
    qtbot.waitUntil(lambda: live.recorded_frames >= 6, timeout=10000)
    assert controls.frames_label.text() != "0" and controls.disk_label.text().endswith("B")
    assert controls.elapsed_label.text().startswith("0:")
    with qtbot.waitSignal(window.take_processed, timeout=60000):
        window.record_action.trigger()  # Stop: the take is processed in a worker
    assert not live.is_recording
    rec = Recording.open(session.recording_dir)
    assert rec.closed and len(rec) >= 6
    # the frames in the session are the frames the fake sensor produced, consecutive
    fake = FakeSensor()
    indices = [round(rec.frame(i).timestamps["thermal"] * 30.0) for i in range(len(rec))]
    assert indices == list(range(indices[0], indices[0] + len(rec)))
    for i, k in enumerate(indices):
        f = rec.frame(i)
        np.testing.assert_array_equal(f.rgb, fake.expected_rgb(k))
        np.testing.assert_allclose(f.thermal_c, fake.expected_thermal(k), atol=0.011)
    assert set(shown) <= set(indices) | {indices[0] - 1}
    # the fake has no finger: no contact path worth a robot path; said in a dialog and the log
    assert [t for t, _ in dialogs] == ["No robot path"]
    assert "contact point" in dialogs[0][1]
    log = session.log_file.read_text()
    assert "recording stopped" in log and "No robot path" in log
    assert session.contact_path_file.is_file() and not session.robot_path_file.exists()


def test_cancel_stops_processing_and_keeps_the_recording(qtbot, make_window, tmp_path):
    window = make_window(LiveSession(None), sessions_root=tmp_path)
    open_spec(qtbot, window, fake_recording_spec())
    window.record_action.trigger()
    qtbot.waitUntil(lambda: window.session.recorded_frames >= 5, timeout=10000)
    with qtbot.waitSignal(window.take_processed, timeout=60000) as blocker:
        window.stop_recording()
        assert window.controls.progress_box.isVisibleTo(window)
        window.controls.cancel_button.click()
    assert blocker.args == [None]
    session = window.teach_session
    assert session.has_recording and not session.contact_path_file.exists()
    assert "processing cancelled" in session.log_file.read_text()
    assert not window.controls.progress_box.isVisibleTo(window)
    assert window.record_action.isEnabled()


def test_task_worker_reports_progress_errors_and_cancel(qtbot):
    import threading

    gate = threading.Event()

    def job(progress, cancelled):
        progress("contact path", 1, 3)
        gate.wait(5)
        if cancelled():
            raise ProcessingCancelled("processing cancelled")
        return 42

    seen = []
    worker = TaskWorker(job)
    worker.progressed.connect(lambda *a: seen.append(a))
    with qtbot.waitSignal(worker.failed, timeout=5000) as blocker:
        worker.start()
        qtbot.waitUntil(lambda: bool(seen), timeout=5000)
        worker.cancel()
        gate.set()
    assert isinstance(blocker.args[0], ProcessingCancelled) and seen == [("contact path", 1, 3)]

    def broken(progress, cancelled):
        raise ZeroDivisionError("division by zero")

    worker = TaskWorker(broken)
    with qtbot.waitSignal(worker.failed, timeout=5000) as blocker:
        worker.start()
    assert str(blocker.args[0]) == "unexpected ZeroDivisionError: division by zero"


def test_bad_session_folder_is_a_dialog(make_window, dialogs, tmp_path):
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False)
    assert not window.open_session(tmp_path)
    assert dialogs == [
        ("Cannot open session", f"{tmp_path / 'session.json'}: missing: not a teaching session folder")
    ]


@pytest.mark.slow
def test_simulated_take_end_to_end_and_open_session(qtbot, make_window, dialogs, tmp_path):
    """Record a preset on the simulated cell, let it stop at the stroke's end, process, reopen the session."""
    window = make_window(LiveSession(None), sessions_root=tmp_path)
    open_spec(qtbot, window, small_cell_spec(), timeout=60000, factory=small_cell_spec)
    assert window.controls.sim_box.isVisibleTo(window)
    window.controls.stroke_box.setCurrentIndex(window.controls.stroke_box.findData("line"))
    window.controls.speed_box.setValue(50.0)
    qtbot.waitUntil(lambda: window.session.frames_published >= 1, timeout=30000)
    live_snapshots = []
    show_live = window.controls.show_live_points
    window.controls.show_live_points = lambda snap: (live_snapshots.append(snap), show_live(snap))
    probe = EventLoopProbe().start()
    window.session.recording_changed.connect(lambda on: probe.mark("recording" if on else "processing"))
    window.take_processed.connect(lambda _r: probe.mark("edit step"))
    with qtbot.waitSignal(window.take_processed, timeout=240000) as blocker:
        assert window.start_recording()
        # the take stops by itself at the end of the stroke
    result = blocker.args[0]
    qtbot.wait(500)
    probe.stop()
    print("event loop: worst wall gap", probe.worst, "worst GUI-thread CPU between ticks", probe.worst_cpu)
    print("  GUI CPU > 30 ms:", [g for g in probe.gaps if g[1] > 0.03])
    # record, live estimate and processing run off the GUI thread: it never works 100 ms on end
    assert probe.worst_cpu[0] < 0.1, probe.worst_cpu
    assert dialogs == [], dialogs
    # while recording, the live estimate put contact points on the images as the finger moved
    counts = [s.count for s in live_snapshots if s is not None]
    assert counts and max(counts) >= 5 and counts == sorted(counts)
    assert any(0 < c < max(counts) for c in counts)  # they appeared during the take, not at once
    assert window.session.live_estimate is None and window._live_worker is None  # stopped with the take
    marks = window.views.rgb_view.image_view.markers
    assert marks is not None and len(marks) == max(counts)
    rgb_h, rgb_w = Recording.open(window.teach_session.recording_dir).frame(0).rgb.shape[:2]
    assert np.all((marks[:, 0] > 0) & (marks[:, 0] < rgb_w) & (marks[:, 1] > 0) & (marks[:, 1] < rgb_h))
    assert "contact points" in window.controls.live_label.text()
    assert result is not None and result.robot_path is not None
    session = window.teach_session
    rec = Recording.open(session.recording_dir)
    assert rec.closed and rec.stroke_truth() is not None
    meta_text = json.dumps(rec.metadata)  # the take's simulation is in the recording's metadata
    assert '"speed_m_s": 0.05' in meta_text and '"stroke": "line"' in meta_text
    assert len(rec) == rec.metadata.get("frame_count")
    cp = load_contact_path(session.contact_path_file)
    assert len(cp) >= 10 and len(cp) == len(result.contact_path)
    rp = load_robot_path(session.robot_path_file)
    np.testing.assert_allclose(rp.positions_m, result.robot_path.positions_m, atol=1e-9)
    assert window.tabs.currentWidget() is window.edit_page
    assert f"Robot path: {len(rp)} waypoints" in window.edit_page.summary_label.text()
    assert result.report.ok == (window.edit_page.failure_list.count() == 0)
    scene = result.scene
    assert len(scene.object_points_m) > 1000 and scene.frame_index == int(cp.frame_indices[-1])
    assert scene.object_temperature_c.max() > scene.object_temperature_c.min() + 1.0  # the trace
    # the looping preview comes back after the take
    qtbot.waitUntil(lambda: window.session.sensor is not None and not window.is_opening, timeout=60000)
    assert window.session.sensor.looping

    # a fresh window restores the session: its recording, contact path and robot path
    window.close()
    again = make_window(LiveSession(None), sessions_root=tmp_path, autostart=False)
    with qtbot.waitSignal(again.take_processed, timeout=60000) as restored:
        assert again.open_session(session.folder)
    r2 = restored.args[0]
    np.testing.assert_array_equal(r2.contact_path.positions_sensor_m, cp.positions_sensor_m)
    np.testing.assert_allclose(r2.robot_path.positions_m, rp.positions_m, atol=1e-9)
    assert again.status_strip.source_field.value.text() == "recording"
    assert again.teach_session.folder == session.folder
    assert again.tabs.currentWidget() is again.edit_page
    from thermoteach_app.ui.settings import recent_sessions

    assert recent_sessions()[0] == session.folder
