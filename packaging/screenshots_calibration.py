"""Render the guided calibration wizard's steps into docs/images/ (run under Xvfb).

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python packaging/screenshots_calibration.py [--out docs/images]

Drives the wizard on the simulated cell as a technician would, one frame at a time in the GUI
thread (no live loop, so the pictures are reproducible): the heating check, the RGB step part
way (hint, coverage map, a refused view), the thermal and extrinsics steps, the robot step with
touch points and the results, each with the 3D view of the board poses and camera pyramids
beside it. The session goes to a temporary folder.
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
    """Render every step; returns the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=REPO / "docs" / "images")
    p.add_argument(
        "--resume", type=Path, default=None, help="a finished session folder: shoot only its results"
    )
    args = p.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="thermoteach-calib-shots-"))
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    from PySide6.QtCore import QCoreApplication, QEventLoop
    from PySide6.QtWidgets import QApplication

    from thermoteach_app.core.calibration.wizard import CAPTURE, EXTRINSICS, HAND_EYE, RESULTS, TOUCH_POINTS
    from thermoteach_app.core.cell_status import CellStatus
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard
    from thermoteach_app.ui.calibration_wizard.pose_view import PoseView3D
    from thermoteach_app.ui.theme import apply_theme

    app = QApplication([sys.argv[0]])
    apply_theme(app)

    def pause(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            QCoreApplication.processEvents(QEventLoop.ProcessEventsFlag.AllEvents, 50)
            time.sleep(0.01)

    args.out.mkdir(parents=True, exist_ok=True)
    wizard, cell = simulated_wizard(args.resume or tmp / "session", heated=False)
    w = CalibrationWizardWidget(wizard, cell, CellStatus(), live=False, pose_view_factory=PoseView3D)
    w.resize(1700, 860)
    w.show()

    def shot(name: str) -> None:
        pause(0.4)
        path = args.out / name
        if not w.grab().save(str(path), "PNG"):
            raise SystemExit(f"screenshots: cannot write {path}")
        print(f"wrote {path}", flush=True)

    def errors_shown(limit_s: float = 120.0) -> None:
        page = w.capture_pages.get(wizard.step)
        end = time.monotonic() + limit_s
        while (
            page is not None
            and len(page.errors) < len(wizard.views_of(wizard.step))
            and time.monotonic() < end
        ):
            pause(0.2)

    def frames(n: int = 2) -> None:
        for _ in range(n):
            w.analyse_now()
        pause(0.1)

    def fill(limit: int, stop_before: int | None = None) -> None:
        for _ in range(limit):
            if wizard.coverage().complete or (
                stop_before is not None and len(wizard.views_of(wizard.step)) >= stop_before
            ):
                return
            w.go_to_suggestion()
            frames()
            if wizard.live.verdict.accepted:
                w.capture()

    if args.resume is not None:
        end = time.monotonic() + 600
        while wizard.result is None and not wizard.result_error and time.monotonic() < end:
            pause(0.2)
        w.results_page.refresh()
        shot("calibration-results.png")
        w.close_workers()
        return 0
    frames(1)
    shot("calibration-board-cold.png")
    cell.heated = True
    frames(1)
    shot("calibration-board.png")
    w.next_button.click()
    fill(20, stop_before=5)
    frames(2)  # the same pose again: refused as too similar
    errors_shown()
    shot("calibration-rgb.png")
    fill(30)
    w.next_button.click()
    fill(30)
    errors_shown()
    shot("calibration-thermal.png")
    w.next_button.click()
    fill(20)
    errors_shown()
    shot("calibration-extrinsics.png")
    w.next_button.click()
    rp, b = w.robot_page, wizard.board
    for vid in wizard.views_of(EXTRINSICS)[:2]:
        rp.view_combo.setCurrentText(vid)
        for corner in (0, b.cols - 1, b.n_corners - b.cols, b.n_corners - 1):
            rp.corner_spin.setValue(corner)
            rp.to_corner_button.click()
            rp.capture_button.click()
    shot("calibration-robot.png")
    # the other method: hand-eye with the board on the flange (shown, then back to touch points)
    w.set_robot_method(HAND_EYE)
    for _ in range(12):
        if len(wizard.flange_poses()) >= 5:
            break
        w.next_robot_pose()
        frames(1)
        if rp.capture_pose_button.isEnabled():
            w.capture_pose()
    w.next_robot_pose()
    frames(1)
    shot("calibration-robot-hand-eye.png")
    w.set_robot_method(TOUCH_POINTS)
    w.next_button.click()
    end = time.monotonic() + 600
    while wizard.result is None and not wizard.result_error and time.monotonic() < end:
        pause(0.2)
    w.save_calibration()
    assert wizard.step == RESULTS and CAPTURE
    shot("calibration-results.png")
    w.close_workers()
    w.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
