"""Render the app's main screens into docs/images/ (run under Xvfb).

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python packaging/screenshots.py [--out docs/images]

Drives the real main window on the simulated cell, as a technician would: the Calibrate step,
the live Teach step (heat trace in "trace" range, and the same frame in the old whole-frame
range for comparison; the live 3D cloud coloured by RGB, temperature and surface Laplacian), a stroke drawn with the mouse over the RGB pane (and the simulated finger
performing it), a take being recorded (a zigzag performed by the simulated finger), its
processing, the Edit step with the 3D view, the checked path and a failing waypoint selected,
the robot playback, the export dialog (refused while waypoints fail; then after the failing
waypoints are deleted) and the Run step with the simulated arm moving. Settings and
sessions go to a temporary folder: the user's are never touched.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> int:
    """Render every screen; returns the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=REPO / "docs" / "images")
    p.add_argument("--scale", type=float, default=0.5, help="simulated 3D sensor / RGB resolution factor")
    p.add_argument("--stroke", default="zigzag")
    p.add_argument(
        "--session",
        type=Path,
        default=None,
        help="render only the Edit, playback, export and Run screens, of this session folder (no new take)",
    )
    p.add_argument(
        "--drawn-only",
        action="store_true",
        help="render only the live Teach step with a drawn stroke (app-teach-drawn*.png), then stop",
    )
    p.add_argument(
        "--live-only",
        action="store_true",
        help="render only the Calibrate step and the live Teach step (app-teach-live.png, the thermal "
        "ranges, app-teach-3d-*.png), then stop",
    )
    args = p.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="thermoteach-shots-"))
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    os.environ["XDG_CONFIG_HOME"] = str(tmp / "config")
    os.environ["XDG_DATA_HOME"] = str(tmp / "data")

    from PySide6.QtCore import QCoreApplication, QEventLoop, QSettings
    from PySide6.QtWidgets import QApplication

    from thermoteach_app.core.session import LiveSession
    from thermoteach_app.ui.app import make_cell_status
    from thermoteach_app.ui.cloud_view import LiveCloudView
    from thermoteach_app.ui.main_window import MainWindow
    from thermoteach_app.ui.path_view import PathView3D
    from thermoteach_app.ui.settings import configure_application
    from thermoteach_app.ui.sources import open_simulated_cell
    from thermoteach_app.ui.theme import apply_theme

    app = QApplication([sys.argv[0]])
    configure_application(app)
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(tmp / "settings"))
    apply_theme(app)

    def wait(cond, timeout_s: float, what: str) -> None:
        end = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > end:
                raise SystemExit(f"screenshots: timed out waiting for {what}")
            QCoreApplication.processEvents(QEventLoop.ProcessEventsFlag.AllEvents, 50)
            time.sleep(0.01)

    def pause(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            QCoreApplication.processEvents(QEventLoop.ProcessEventsFlag.AllEvents, 50)
            time.sleep(0.01)

    args.out.mkdir(parents=True, exist_ok=True)

    def shot(widget, name: str) -> None:
        pause(0.3)
        path = args.out / name
        if not widget.grab().save(str(path), "PNG"):
            raise SystemExit(f"screenshots: cannot write {path}")
        print(f"wrote {path}")

    session = LiveSession(None)
    ns = argparse.Namespace(calibration=None, config=None)
    window = MainWindow(
        session,
        status=make_cell_status(ns),
        sessions_root=tmp / "sessions",
        show_dialogs=False,
        view_factory=PathView3D,
        cloud_view_factory=LiveCloudView,
    )
    window.resize(1560, 900)
    window.show()
    opened = []
    window.source_opened.connect(opened.append)
    window.open_source(lambda: open_simulated_cell(stroke="line", scale=args.scale), "simulated cell")
    wait(lambda: opened, 120, "the simulated cell")

    if args.session is not None:
        results = []
        window.take_processed.connect(results.append)
        if not window.open_session(args.session):
            raise SystemExit(f"screenshots: cannot open {args.session}: {window.last_error}")
        wait(lambda: results, 300, "the session")
        return edit_screens(window, shot, pause, wait, session)

    if args.drawn_only:
        wait(lambda: session.frame is not None and session.frame.index >= 30, 180, "the live view")
        draw_screens(window, shot, pause, wait, session)
        # a live estimate stopped while numba compiles (its first frame) may outlast its stop
        # timeout: give its thread time to end before the application goes
        pause(5.0)
        window.close()
        session.close()
        return 0

    # 1. Calibrate
    window.tabs.setCurrentWidget(window.calibrate_page)
    shot(window, "app-calibrate.png")
    window.tabs.setCurrentWidget(window.teach_page)

    # 2. live preview, late in the looping stroke: the trace behind the finger
    def in_stroke_late() -> bool:
        t = session.truth
        f = session.frame
        return t is not None and t.contact_point_sensor is not None and f is not None and f.index >= 35

    wait(in_stroke_late, 180, "the finger on the object")
    window.play_action.setChecked(False)
    pause(0.5)
    shot(window, "app-teach-live.png")
    thermal = window.views.thermal_view
    shot(thermal, "thermal-trace-range.png")
    window.thermal_display.update(mode="frame")
    shot(thermal, "thermal-frame-range.png")
    window.thermal_display.update(mode="object")
    window.play_action.setChecked(True)
    wait(lambda: session.object_range_c is not None, 60, "the object's range")
    window.play_action.setChecked(False)
    shot(thermal, "thermal-object-range.png")
    window.thermal_display.update(mode="trace")
    cloud_screens(window, shot, pause, wait, session)
    if args.live_only:
        window.close()
        session.close()
        return 0
    window.play_action.setChecked(True)
    draw_screens(window, shot, pause, wait, session)

    # 3. a take: the simulated finger performs the preset while Record captures it
    c = window.controls
    c.stroke_box.setCurrentIndex(c.stroke_box.findData(args.stroke))
    c.speed_box.setValue(40.0)
    results = []
    window.take_processed.connect(results.append)
    window.start_recording()
    wait(lambda: session.recorded_frames >= 45, 300, "the recording")
    shot(window, "app-teach-recording.png")
    wait(lambda: window.is_processing, 600, "the processing")
    pause(2.0)
    shot(window, "app-teach-processing.png")
    wait(lambda: results, 900, "the processed take")
    if results[0] is None:
        raise SystemExit(f"screenshots: processing failed: {window.last_error}")
    pause(1.0)
    return edit_screens(window, shot, pause, wait, session)


def cloud_screens(window, shot, pause, wait, session) -> None:
    """The live 3D pane late in the stroke, coloured by RGB, temperature and surface Laplacian."""
    view = window.cloud_view
    for mode in ("rgb", "temperature", "laplacian"):
        view.set_mode(mode)
        window.play_action.setChecked(True)
        seen = session.frame.index if session.frame is not None else -1

        def fresh(mode=mode, seen=seen) -> bool:
            s = view.snapshot
            return (
                s is not None
                and s.frame_index > seen
                and (mode != "laplacian" or s.laplacian_k_per_m2 is not None)
            )

        wait(fresh, 120, f"the 3D cloud ({mode})")
        window.play_action.setChecked(False)
        pause(0.5)
        if mode == "rgb":
            shot(window, "app-teach-3d.png")
        shot(view, f"app-teach-3d-{mode}.png")
    view.set_mode("rgb")


def draw_screens(window, shot, pause, wait, session) -> None:
    """A stroke drawn with the mouse over the RGB pane (a wave across the plate), then the finger performing it.

    The mouse goes through the pixels where the wave's points appear (the core's own mapping
    back), as a technician's drag would; the take is cancelled once the finger is half-way.
    """
    import numpy as np
    from PySide6.QtCore import QPoint, QPointF, Qt
    from PySide6.QtTest import QTest

    from thermoteach_app.core.sensors.simulated.drawn import DrawingTarget

    window.play_action.setChecked(False)
    pause(0.5)
    view = window.views.rgb_view.image_view
    target = DrawingTarget.from_config(window._spec.simulation)
    x = np.linspace(-0.10, 0.10, 40)
    wave = np.column_stack([x, 0.035 * np.sin(np.pi * x / 0.08), np.full(x.size, 0.01)])
    uv, _ = target.camera.project(target.T_world_rgb.inverse().apply(wave))
    rect, image = view.image_rect(), view.image()
    sx, sy = rect.width() / image.width(), rect.height() / image.height()
    pts = [QPointF(rect.x() + (u + 0.5) * sx, rect.y() + (v + 0.5) * sy).toPoint() for u, v in uv]
    left, none = Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier
    QTest.mousePress(view, left, none, pts[0])
    for q in pts[1:]:
        QTest.mouseMove(view, q)
    QTest.mouseRelease(view, left, none, pts[-1])
    if window.controls.stroke != "polyline":
        raise SystemExit(f"screenshots: the drawing was refused: {window.last_error}")
    QTest.mouseMove(view, QPoint(pts[-1].x(), pts[-1].y()))
    shot(window, "app-teach-drawn.png")

    # the finger performs it (the thermal range follows the trace), then the take is dropped
    window.controls.speed_box.setValue(40.0)
    window.start_recording()
    wait(lambda: session.is_recording and session.recorded_frames >= 55, 300, "the drawn take")
    shot(window, "app-teach-drawn-recording.png")
    window.stop_recording()
    wait(lambda: window.is_processing, 60, "the processing")
    window.cancel_processing()
    wait(lambda: not window.is_processing and not window.is_opening, 300, "the cancelled processing")
    window.clear_drawing()
    window.play_action.setChecked(True)


def edit_screens(window, shot, pause, wait, session) -> int:
    """The Edit step with a failing waypoint selected, the playback, the export dialog, the Run step."""
    page, edit = window.edit_page, window.path_edit
    lifted = False
    if edit is not None and edit.report.ok:
        # every waypoint passes: the technician lifts one mid-path waypoint 5 mm out of the part
        # (PageUp held, 10 steps of 0.5 mm), which fails the surface check, to show a failure
        import numpy as np

        from thermoteach_app.core.robot.path import CONTACT

        contact = np.flatnonzero(np.asarray(edit.path.kinds) == CONTACT)
        edit.select([int(contact[len(contact) // 2])])
        for k in range(10):
            page.nudge("normal", 1, repeat=k > 0)
        lifted = not edit.report.ok
    if edit is not None and page.failure_list.count():
        # the editor with a failing waypoint selected: its reason in the list, the marker in 3D
        page.failure_list.setCurrentRow(0)
        pause(0.5)
    shot(window, "app-edit.png")

    # robot playback: the arm from its DH parameters, posed along the timed trajectory
    if edit is not None:
        page.playback.seek(0.55 * page.playback.duration_s)
        pause(0.5)
        shot(window, "app-playback.png")
        page.view.set_layer("robot", False)
        page.view.reset_camera()

    # export: the dialog for the path as it is (refused while waypoints fail), then repaired
    window.set_robot_settings(
        window.robot_settings.__class__(tcp=(0.0, 0.0, 0.12, 0.0, 0.0, 0.0), contact_speed_mm_s=40.0)
    )

    def export_shot(refused_name: str = "app-export.png") -> bool:
        """The export dialog for the path as it is, shot (``refused_name`` while it refuses)."""
        dialog = window.open_export_dialog()
        if dialog is None:
            return False
        dialog.name_edit.setText("glue pass 1")
        shot(dialog, "app-export.png" if dialog.save_button.isEnabled() else refused_name)
        dialog.reject()
        return True

    if export_shot("app-export-refused.png"):
        if edit is not None and lifted:
            # the lift undone (Ctrl+Z: the held key was one step), the path passes again
            page.undo_stack.undo()
            pause(0.3)
            if edit.report.ok:
                export_shot()
        elif edit is not None and not edit.report.ok:
            # the technician splits each failing turn in two: a waypoint inserted before each
            # failing one (halfway, its orientation slerped) halves the turn between them
            for i in sorted(edit.report.failing_indices.tolist(), reverse=True):
                if i > 0:
                    edit.select([i - 1])
                    page.run_tool("insert")
            pause(0.3)
            if edit.report.ok:
                export_shot()
            else:
                print(f"screenshots: after the inserts the path still fails: {edit.report.summary()}")
    window.tabs.setCurrentWidget(window.run_page)
    pause(0.5)
    if window.run_page.run_button.isEnabled():
        # the simulated UR runs the path (first run at 25 %); the shot is taken mid-run
        window.run_page.start_run()
        wait(lambda: window.run_page.state == "moving" and window.run_page._last_state is not None, 60, "the run")
        pause(3.0)
        shot(window, "app-run.png")
        window.run_page.stop()
        wait(lambda: not window.run_page.is_running, 30, "the stop")
    else:
        shot(window, "app-run.png")
    window.close()
    session.close()
    print(f"session folder: {window.teach_session.folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
