"""The thermoteach-app entry point and its sources: simulated cell, recordings, screenshots."""

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtGui import QImage

from tests.support.fakes import FakeSensor
from tests.support.qt import qimage_to_array
from thermoteach_app.core.recording import RecordingError, record
from thermoteach_app.core.session import LiveSession
from thermoteach_app.core.thermal_display import trace_range
from thermoteach_app.errors import InputFileError, ThermoTeachError
from thermoteach_app.ui import app as app_module
from thermoteach_app.ui.sources import SourceSpec, open_recording, open_simulated_cell

REPO = Path(__file__).resolve().parents[2]


def run_app(*args, fake=True):
    """Run the app in a child process (offscreen); with ``fake`` on the FakeSensor.

    Its settings and data folders are temporary (XDG_CONFIG_HOME, XDG_DATA_HOME): never the user's.
    """
    with tempfile.TemporaryDirectory(prefix="thermoteach-app-test-") as tmp:
        home = Path(tmp)
        env = {
            **os.environ,
            "QT_QPA_PLATFORM": "offscreen",
            "XDG_CONFIG_HOME": str(home / "config"),
            "XDG_DATA_HOME": str(home / "data"),
        }
        module = "tests.support.fake_app" if fake else "thermoteach_app.ui.app"
        cmd = [sys.executable, "-m", module, *map(str, args)]
        return subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=60)


def test_screenshot_then_quit(tmp_path):
    shot = tmp_path / "img" / "shot.png"
    done = run_app("--screenshot", shot, "--quit-after", "0.8")
    assert done.returncode == 0, done.stderr
    image = QImage(str(shot))
    assert not image.isNull() and image.width() >= 1000 and image.height() >= 400
    pixels = qimage_to_array(image).astype(int)
    # the hot spot of the fake thermal image is painted in inferno's brightest colours
    assert (pixels.sum(axis=-1) > 600).sum() > 50
    # the depth hole is black inside the depth pane (the darkest window colour is 18)
    assert (pixels.sum(axis=-1) == 0).sum() > 100


def test_bad_recording_at_start_is_one_line_and_exit_2(tmp_path):
    missing = tmp_path / "nope"
    done = run_app("--recording", missing, "--quit-after", "1", fake=False)
    assert done.returncode == 2
    err = done.stderr.strip().splitlines()
    assert [line for line in err if line.startswith("thermoteach-app")] == [
        f"thermoteach-app: error: {missing}: not a folder (a recording is a folder with metadata.json)"
    ]


def test_bad_simulation_option_is_reported():
    done = run_app("--stroke", "circle", "--quit-after", "1", fake=False)
    assert done.returncode == 2
    assert "thermoteach-app: error: simulated cell: SimulationConfig.stroke='circle'" in done.stderr


def test_unwritable_screenshot_is_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    done = run_app("--screenshot", blocker / "shot.png", "--quit-after", "0.3")
    assert done.returncode == 2 and f"{blocker}: cannot create the folder" in done.stderr


def test_window_opens_a_source_off_the_gui_thread(qtbot, make_window):
    import threading

    opened_in = []

    def factory():
        opened_in.append(threading.current_thread())
        return SourceSpec(FakeSensor(), "slow fake", FakeSensor)

    session = LiveSession(None)
    window = make_window(session)
    with qtbot.waitSignal(window.source_opened, timeout=5000) as blocker:
        window.open_source(factory, "slow fake")
        assert window.source_label.text() == "opening slow fake…"
    assert blocker.args == [True]
    assert opened_in and opened_in[0] is not threading.main_thread()
    qtbot.waitUntil(lambda: session.frames_published >= 2, timeout=5000)
    assert window.source_label.text() == "slow fake"


def test_failed_open_shows_a_dialog(qtbot, make_window, dialogs):
    def factory():
        raise RecordingError("/data/rec/metadata.json", "missing")

    window = make_window(LiveSession(None))
    with qtbot.waitSignal(window.source_opened, timeout=5000) as blocker:
        window.open_source(factory, "a recording")
    assert blocker.args == [False]
    assert dialogs == [("Cannot open the source", "/data/rec/metadata.json: missing")]
    assert window.source_label.text() == "no source" and not window.play_action.isEnabled()


def test_closing_while_opening_closes_the_late_sensor(qtbot, make_window):
    import threading

    release = threading.Event()
    made = []

    def factory():
        release.wait(5)
        made.append(FakeSensor())
        return SourceSpec(made[-1], "late", FakeSensor)

    window = make_window(LiveSession(None))
    window.open_source(factory, "late")
    assert window.is_opening
    threading.Timer(0.2, release.set).start()
    window.close()  # waits for the opener
    qtbot.waitUntil(lambda: bool(made) and made[0].closed, timeout=5000)
    assert window.session.sensor is None


def test_bad_command_line_values():
    with pytest.raises(SystemExit):
        app_module.build_parser().parse_args(["--fps", "-3"])
    args = app_module.build_parser().parse_args(["--recording", "r", "--no-loop", "--fps", "5"])
    assert str(args.recording) == "r" and args.no_loop and args.fps == 5.0


def test_default_source_is_the_looping_simulated_cell():
    args = app_module.build_parser().parse_args(["--scale", "0.1", "--stroke", "arc", "--fps", "5"])
    spec = app_module.make_default_sensor(args)
    try:
        from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

        assert isinstance(spec.sensor, SimulatedCell) and spec.sensor.looping
        assert spec.sensor.config.stroke == "arc" and spec.sensor.frame_rate_hz == 5.0
        assert spec.description == "simulated cell: plate, arc stroke, 5 Hz (looping)"
        session = LiveSession(spec.sensor, source=spec.description, reopen=spec.reopen)
        frame = session.step()
        assert frame.depth_m.shape == (102, 128) and frame.thermal_c.shape == (256, 320)
        # a live cell never ends: the frame after the last one is frame n again
        assert 15.0 < float(np.nanmax(frame.thermal_c)) < 40.0
    finally:
        spec.sensor.close()


def test_recording_round_trip_through_the_window(qtbot, make_window, dialogs, tmp_path):
    folder = record(FakeSensor(n_frames=3), tmp_path / "rec")
    spec = open_recording(folder, loop=False)
    replayed = [spec.sensor.read() for _ in range(3)]
    assert spec.sensor.read() is None and spec.description == f"recording {folder}"
    spec.sensor.close()

    session = LiveSession(FakeSensor(), source="fake")
    indices = []
    session.frame_changed.connect(lambda f, t: indices.append(f.index))
    window = make_window(session, recording_opener=lambda p: open_recording(p, loop=False))
    assert window.open_recording(folder)
    qtbot.waitUntil(lambda: len(indices) >= 3 and not window.worker.is_running, timeout=5000)
    assert dialogs == []
    assert indices[-3:] == [0, 1, 2]
    shown = qimage_to_array(window.views.rgb_view.image_view.image())
    np.testing.assert_array_equal(shown, replayed[2].rgb)
    t = replayed[2].thermal_c
    bar = window.views.thermal_view.colorbar
    assert bar.value_range == trace_range(t, window.thermal_display.setting.trace_span_k)


def test_corrupt_recording_raises_a_thermoteach_error_with_the_path(make_window, dialogs, tmp_path):
    folder = record(FakeSensor(n_frames=2), tmp_path / "rec")
    (folder / "metadata.json").write_text("{ not json", encoding="utf-8")
    with pytest.raises(RecordingError) as info:
        open_recording(folder)
    assert isinstance(info.value, ThermoTeachError) and str(folder) in str(info.value)
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False)
    assert not window.open_recording(folder)
    ((title, message),) = dialogs
    assert title == "Cannot open recording" and message == str(info.value)
    assert window.source_label.text() == "fake"


def test_open_recording_rejects_a_file(tmp_path):
    f = tmp_path / "x.txt"
    f.write_text("x")
    with pytest.raises(InputFileError, match="not a folder"):
        open_recording(f)


def test_open_simulated_cell_bad_object():
    with pytest.raises(ThermoTeachError, match="SimulationConfig.object"):
        open_simulated_cell(object_name="teapot")


def test_window_on_the_real_simulated_cell(qtbot, make_window, dialogs):
    window = make_window(LiveSession(None))
    frames = []
    window.session.frame_changed.connect(lambda f, t: frames.append((f, t)))
    with qtbot.waitSignal(window.source_opened, timeout=60000) as blocker:
        window.open_source(lambda: open_simulated_cell(stroke="line", scale=0.1), "simulated cell")
    assert blocker.args == [True] and dialogs == []
    qtbot.waitUntil(lambda: len(frames) >= 2, timeout=30000)
    frame, truth = frames[-1]
    assert truth is not None  # the simulator gives ground truth
    assert [f.index for f, _ in frames[:2]] == [0, 1]
    t = window.session.frame.thermal_c
    bar = window.views.thermal_view.colorbar
    assert window.session.frame is frame
    assert bar.value_range == trace_range(t, window.thermal_display.setting.trace_span_k)
    shown = qimage_to_array(window.views.depth_view.image_view.image())
    assert shown.shape == (*frame.depth_m.shape, 3)
    assert (shown[np.isnan(frame.depth_m)] == 0).all()
    assert window.source_label.text().startswith("simulated cell: plate, line stroke")


def test_without_a_display_the_app_says_so_in_one_line():
    """No DISPLAY, no WAYLAND_DISPLAY, Qt's default platform: one line naming xvfb-run, exit 2."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    with tempfile.TemporaryDirectory(prefix="thermoteach-app-test-") as tmp:
        home = Path(tmp)
        env |= {"XDG_CONFIG_HOME": str(home / "config"), "XDG_DATA_HOME": str(home / "data")}
        proc = subprocess.run(
            [sys.executable, "-m", "thermoteach_app.ui.app"],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("thermoteach-app: no display") and "xvfb-run" in err[0]


@pytest.mark.parametrize(
    ("env", "platform", "refused"),
    [
        ({}, "linux", True),
        ({"DISPLAY": ":99"}, "linux", False),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", False),
        ({"QT_QPA_PLATFORM": "offscreen"}, "linux", False),
        ({"QT_QPA_PLATFORM": "xcb"}, "linux", True),
        ({}, "win32", False),
    ],
)
def test_display_problem(env, platform, refused):
    assert (app_module.display_problem(env, platform) is not None) is refused
