"""The guided calibration wizard driven end to end on the simulated cell (offscreen Qt).

A technician's session: the heating check (no-go on a cold board, go once heated), views taken
at the suggested poses in the RGB, thermal and extrinsics steps, a refused view with its reason,
a view deleted, the wizard closed and resumed, touch points with the simulated UR, the results
computed and saved; the saved YAML is checked against the simulator's true rig.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from thermoteach_app.core.calibration.coverage import CoverageConfig
from thermoteach_app.core.calibration.wizard import (
    BOARD,
    EXTRINSICS,
    RESULTS,
    RGB_STEP,
    ROBOT,
    THERMAL_STEP,
    WizardConfig,
)

#: Smaller targets than the wizard's defaults, to keep the test short; the figures still meet issue 11's.
CFG = WizardConfig(
    coverage=CoverageConfig(grid=(4, 3), min_views=7, tilt_target_deg=22.0, distance_span_m=0.15),
    extrinsics_views=4,
    min_touch_points=8,
)
TIMEOUT_MS = 120_000


@pytest.fixture
def frames(qtbot):
    """Counts live frames applied by the wizard under test."""
    return {"n": 0}


def _make(qtbot, folder, frames, heated=True):
    from thermoteach_app.core.cell_status import CellStatus
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard

    wizard, cell = simulated_wizard(folder, scale=0.4, seed=5, heated=heated, cfg=CFG)
    status = CellStatus()
    w = CalibrationWizardWidget(wizard, cell, status)
    wizard.live_changed.connect(lambda: frames.__setitem__("n", frames["n"] + 1))
    qtbot.addWidget(w)
    w.resize(1400, 800)
    w.show()
    qtbot.waitExposed(w)
    return w, wizard, cell, status


def _settle(qtbot, frames, n=2):
    """Wait for ``n`` live frames rendered after now (the board has stopped moving)."""
    start = frames["n"]
    qtbot.waitUntil(lambda: frames["n"] >= start + n, timeout=TIMEOUT_MS)


def _fill_step(qtbot, w, wizard, frames, max_views=16):
    for _ in range(max_views):
        if wizard.coverage().complete:
            return
        assert w.go_to_suggestion()
        _settle(qtbot, frames)
        if wizard.live.verdict.accepted:
            w.capture()
    assert wizard.coverage().complete, wizard.coverage().missing


@pytest.mark.slow
@pytest.mark.timeout(2400)  # about 40 views rendered and detected: 22 min at load 16 on 2 cores
def test_wizard_end_to_end_on_the_simulated_cell(qtbot, tmp_path, frames):
    from thermoteach_app.core.calibration.calibration_file import load_rig, read_calibration
    from thermoteach_app.core.calibration.evaluate import rig_error

    folder = tmp_path / "calib"
    w, wizard, cell, status = _make(qtbot, folder, frames, heated=False)
    # heating check: a cold board is a no-go, Next disabled with the reason
    _settle(qtbot, frames, 1)
    assert wizard.step == BOARD and not w.next_button.isEnabled()
    assert "heating check" in w.blocker_label.text() and "NO-GO" in w.board_page.contrast_label.text()
    cell.heated = True
    _settle(qtbot, frames)
    assert "GO" in w.board_page.contrast_label.text() and w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == RGB_STEP

    # RGB: Next waits for coverage; a repeated pose is refused as too similar
    assert not w.next_button.isEnabled() and "coverage" in w.blocker_label.text()
    assert w.go_to_suggestion()
    _settle(qtbot, frames)
    w.capture()
    assert len(wizard.views_of(RGB_STEP)) == 1
    _settle(qtbot, frames)
    page = w.capture_pages[RGB_STEP]
    assert wizard.live.verdict.code == "too_similar"
    assert "too similar" in page.verdict_label.text() and not page.capture_button.isEnabled()
    _fill_step(qtbot, w, wizard, frames)
    n_rgb = len(wizard.views_of(RGB_STEP))
    # delete a view: its coverage goes, the file goes, the list follows
    counts = wizard.coverage().counts.sum()
    page.view_list.setCurrentRow(0)
    vid = page.view_list.currentItem().text().split()[0]
    w.capture_pages[RGB_STEP].delete_button.click()
    assert len(wizard.views_of(RGB_STEP)) == n_rgb - 1 and vid not in wizard.session.views
    assert wizard.coverage().counts.sum() < counts and not (folder / f"{vid}.npz").exists()
    assert page.view_list.count() == n_rgb - 1
    _fill_step(qtbot, w, wizard, frames)
    qtbot.waitUntil(lambda: len(page.errors) == len(wizard.views_of(RGB_STEP)), timeout=TIMEOUT_MS)
    assert all(e < 0.5 for e in page.errors.values())
    w.next_button.click()
    assert wizard.step == THERMAL_STEP
    _fill_step(qtbot, w, wizard, frames)

    # the wizard closes (or crashes) and is resumed from its folder
    w.close()
    views_before = set(wizard.session.views)
    w, wizard, cell, status = _make(qtbot, folder, frames)
    assert wizard.step == THERMAL_STEP and set(wizard.session.views) == views_before
    assert wizard.coverage().complete and w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == EXTRINSICS
    _fill_step(qtbot, w, wizard, frames)
    w.next_button.click()
    assert wizard.step == ROBOT and not w.next_button.isEnabled()

    # touch points: jog the simulated UR onto four corners of two extrinsics views
    rp = w.robot_page
    b = wizard.board
    for vid in wizard.views_of(EXTRINSICS)[:2]:
        rp.view_combo.setCurrentText(vid)
        for corner in (0, b.cols - 1, b.n_corners - b.cols, b.n_corners - 1):
            rp.corner_spin.setValue(corner)
            rp.to_corner_button.click()
            rp.capture_button.click()
    assert len(wizard.session.touch_points) == 8 and rp.table.rowCount() == 8
    assert w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == RESULTS
    qtbot.waitUntil(lambda: wizard.result is not None or bool(wizard.result_error), timeout=TIMEOUT_MS)
    assert not wizard.result_error
    checks = {c.name: c for c in wizard.checks()}
    assert checks["robot residual"].ok and checks["rgb RMS"].ok and checks["thermal RMS"].ok
    assert w.results_page.table.rowCount() == len(checks)

    out = w.save_calibration()
    assert out is not None and out.is_file()
    assert status.calibration.file == out
    assert json.loads((folder / "wizard.json").read_text())["saved_to"] == str(out)
    rec = read_calibration(out)
    assert "T_base_sensor" in rec.transforms and rec.board == wizard.board
    err = rig_error(cell.rig, load_rig(out))
    for name in ("rgb", "thermal"):
        assert err.field[name].max_px <= 0.5, (name, err.field[name])
        assert err.translation_mm[name] <= 1.0 and err.rotation_deg[name] <= 0.1
    assert err.robot_mm <= 0.5
    w.close()


def test_expert_override_and_refusals_without_a_live_source(qtbot, tmp_path):
    from thermoteach_app.core.calibration.board import ChessboardModel
    from thermoteach_app.core.calibration.coverage import nominal_camera
    from thermoteach_app.core.calibration.wizard import CalibrationWizard
    from thermoteach_app.core.sensors.simulated.rig import default_rig
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget

    rig = default_rig(depth_scale=0.2, rgb_scale=0.2)
    nominal = {"rgb": nominal_camera(256, 205, 42, "rgb"), "thermal": nominal_camera(320, 256, 24, "thermal")}
    wizard = CalibrationWizard(tmp_path / "s", ChessboardModel(), rig.depth_camera, nominal, CFG)
    w = CalibrationWizardWidget(wizard)
    qtbot.addWidget(w)
    w.show()
    assert not w.next_button.isEnabled() and "thermal frame" in w.blocker_label.text()
    assert wizard.capture().code == "wrong_step"
    w.override_check.setChecked(True)
    assert w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == RGB_STEP and wizard.capture().code == "no_frame"
    with pytest.raises(ValueError, match="coverage"):
        wizard.next()
    w.close()
    assert np.isfinite(CFG.max_rms_px)


def test_calibrate_page_holds_the_wizard_in_its_guided_tab(qtbot, tmp_path):
    from thermoteach_app.core.cell_status import CellStatus
    from thermoteach_app.ui.calibrate_page import CALIBRATION_SESSION, CalibratePage

    page = CalibratePage(CellStatus(sessions_root=tmp_path))
    qtbot.addWidget(page)
    page.show()
    assert page.tabs.count() == 2 and page.wizard_widget is None
    w = page.start_wizard()
    assert page.start_wizard() is w and page.tabs.currentWidget() is page.guided
    assert w.wizard.folder == tmp_path / CALIBRATION_SESSION
    qtbot.waitUntil(lambda: w.wizard.live is not None, timeout=TIMEOUT_MS)
    assert "GO" in w.board_page.contrast_label.text()
    page.tabs.setCurrentIndex(0)  # hidden: the live loop stops
    assert w._live_job is None and not w._timer.isActive()
    w.close_workers()


def test_robot_registration_with_a_real_ur_in_freedrive(qtbot, tmp_path):
    """A UR over RTDE (faked at the ur_rtde boundary): connect, the TCP checked, freedrive, capture."""
    from tests.support.rtde_fake import FakeRtde
    from thermoteach_app.core.calibration.touch_probe import RobotTouchProbe
    from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard

    wizard, cell = simulated_wizard(tmp_path / "s", scale=0.3, seed=5, cfg=CFG)
    wizard.go_to(EXTRINSICS, override=True)
    log: list = []
    fake = FakeRtde(log)
    probe = RobotTouchProbe(
        URRtdeRobot(
            "10.0.0.7", control_factory=fake.control, receive_factory=fake.receive, sleep=lambda s: None
        )
    )
    tool = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    w = CalibrationWizardWidget(wizard, cell, live=False, probe=probe, stated_tcp=tool)
    qtbot.addWidget(w)
    w.show()
    for _ in range(4):  # one extrinsics view: the board where the touch points are taken
        assert w.go_to_suggestion()
        w.analyse_now()
        w.analyse_now()
        w.capture()
        if wizard.views_of(EXTRINSICS):
            break
    assert wizard.views_of(EXTRINSICS)
    wizard.go_to(ROBOT, override=True)
    rp = w.robot_page
    assert rp.robot_label.text() == "UR at 10.0.0.7"
    assert all(b.isHidden() for b in rp.jog_buttons.values()) and rp.to_corner_button.isHidden()
    assert not rp.connect_button.isHidden() and not rp.freedrive_button.isHidden()
    assert not rp.capture_button.isEnabled() and "not connected" in rp.tool_label.text()
    rp.connect_button.click()
    qtbot.waitUntil(lambda: rp.connect_button.text() == "Disconnect", timeout=10_000)
    assert probe.is_connected and w._tcp_timer.isActive()
    # the pendant left the TCP at the flange: shown, and no touch point is taken
    assert "flange" in rp.tool_label.text() and not rp.capture_button.isEnabled()
    w.capture_tcp()
    assert wizard.session.touch_points == [] and "not taken" in rp.status_label.text()
    # the probe tip's TCP set on the pendant
    fake.tcp_offset = list(tool)
    fake.tcp_pose = [0.412, -0.105, 0.031, 3.14, 0.0, 0.0]
    assert w.update_tool() == "" and "150.0 mm" in rp.tool_label.text()
    qtbot.waitUntil(lambda: rp.tcp_label.text() == "412.00, -105.00, 31.00 mm", timeout=5_000)
    rp.freedrive_button.click()
    assert ("freedriveMode",) in log and rp.freedrive_button.isChecked()
    assert rp.capture_button.isEnabled()
    w.capture_tcp()
    (tp,) = wizard.session.touch_points
    assert (
        tp.p_base_m == pytest.approx((0.412, -0.105, 0.031)) and tp.view_id == wizard.views_of(EXTRINSICS)[0]
    )
    wizard.back()  # leaving the step ends freedrive and the polling
    assert log.count(("endFreedriveMode",)) == 1 and not rp.freedrive_button.isChecked()
    assert not w._tcp_timer.isActive()
    w.close_workers()
    assert ("disconnect",) in log and not probe.is_connected
    w.close()


def test_calibrate_page_connects_the_wizard_to_the_ur_of_the_robot_settings(qtbot, tmp_path):
    from thermoteach_app.core.calibration.touch_probe import RobotTouchProbe
    from thermoteach_app.core.cell_status import CellStatus
    from thermoteach_app.ui.calibrate_page import CalibratePage, touch_probe
    from thermoteach_app.ui.settings import RobotSettings, save_robot_settings

    assert touch_probe() == (None, None)  # the default: the simulated UR
    save_robot_settings(RobotSettings(backend="ur-rtde", host="192.168.1.20", tcp=(0, 0, 0.12, 0, 0, 0)))
    probe, tcp = touch_probe()
    assert isinstance(probe, RobotTouchProbe) and probe.robot.host == "192.168.1.20"
    assert tcp == (0, 0, 0.12, 0, 0, 0) and not probe.is_connected  # never connected on its own
    page = CalibratePage(CellStatus(sessions_root=tmp_path))
    qtbot.addWidget(page)
    w = page.start_wizard()
    assert w.probe.description == "UR at 192.168.1.20" and w.stated_tcp == tcp
    w.close_workers()


def test_loading_intrinsics_lets_the_technician_skip_their_steps(qtbot, tmp_path):
    from PySide6.QtWidgets import QMessageBox

    from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, write_calibration
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard

    wizard, cell = simulated_wizard(tmp_path / "s", scale=0.3, seed=5, cfg=CFG)
    w = CalibrationWizardWidget(wizard, cell, live=False)
    qtbot.addWidget(w)
    w.show()
    assert w.board_page.loaded_label.text() == "none: every step calibrates"
    # a file of another cell: a dialog names it and the problem, nothing changes
    other = cell.rig.rgb_camera
    from thermoteach_app.core.geometry import CameraModel

    wrong = CameraModel(
        other.width * 2, other.height * 2, other.fx, other.fy, other.cx, other.cy, tuple(other.dist), "rgb"
    )
    bad = write_calibration(tmp_path / "other.yaml", CalibrationRecord(cameras={"rgb": wrong}))
    assert not w.load_calibration(bad)
    box = w.findChild(QMessageBox, "loadCalibrationError")
    assert box is not None and "other.yaml" in box.text() and "this cell's is" in box.text()
    box.close()
    assert wizard.loaded == {}
    good = write_calibration(
        tmp_path / "earlier.yaml",
        CalibrationRecord(cameras={"rgb": cell.rig.rgb_camera, "thermal": cell.rig.thermal_camera}),
    )
    assert w.load_calibration(good)
    assert "rgb intrinsics, thermal intrinsics loaded from" in w.board_page.loaded_label.text()
    wizard.go_to(RGB_STEP, override=True)  # past the heating check (no live frames here)
    assert w.next_button.isEnabled() and w.blocker_label.text() == ""
    assert "Next skips this step" in w.capture_pages[RGB_STEP].loaded_label.text()
    w.next_button.click()
    assert wizard.step == THERMAL_STEP and w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == EXTRINSICS and not w.next_button.isEnabled()  # the poses still to take
    w.close_workers()


def test_hand_eye_with_the_board_on_the_simulated_flange(qtbot, tmp_path):
    """The robot step's hand-eye method: the board mounted on the simulated UR's flange, taken
    to new poses, each captured with the 3D sensor's view; a pose deleted; the registration
    computed in the results against the simulator's true T_base_sensor."""
    from thermoteach_app.core.calibration.extrinsics import rotation_angle_deg
    from thermoteach_app.core.calibration.wizard import HAND_EYE, TOUCH_POINTS
    from thermoteach_app.ui.calibration_wizard import CalibrationWizardWidget, simulated_wizard

    wizard, cell = simulated_wizard(tmp_path / "s", scale=0.4, seed=7, cfg=CFG)
    wizard.go_to(ROBOT, override=True)
    w = CalibrationWizardWidget(wizard, cell, live=False)
    qtbot.addWidget(w)
    w.show()
    rp = w.robot_page
    assert rp.hand_eye_box.isHidden() and not rp.touch_box.isHidden()
    rp.method_combo.setCurrentIndex(1)
    assert wizard.robot_method == HAND_EYE and cell.T_flange_board is not None
    assert rp.touch_box.isHidden() and not rp.hand_eye_box.isHidden()
    assert rp.robot_label.text() == "simulated UR5e, the board on the flange"
    assert w.blocker_label.text() == "Next is disabled: 0 of 8 flange poses"
    for _ in range(20):
        if len(wizard.flange_poses()) == 9:
            break
        assert w.next_robot_pose()
        w.analyse_now()
        if rp.capture_pose_button.isEnabled():
            rp.capture_pose_button.click()
    assert len(wizard.flange_poses()) == 9 and rp.pose_table.rowCount() == 9
    assert rp.pose_table.item(0, 2).text() == "0.0"
    assert "9 of 8 poses" in rp.spread_label.text()
    # a captured pose is the robot's: the flange the simulated UR reports
    last = list(wizard.flange_poses().values())[-1]
    assert rotation_angle_deg(last, cell.T_base_flange) < 1e-9
    # the same pose again is refused, with the reason
    w.capture_pose()
    assert "refused: too close to view" in rp.status_label.text()
    rp.pose_table.selectRow(0)
    rp.delete_pose_button.click()
    assert len(wizard.flange_poses()) == 8 and w.next_button.isEnabled()
    w.next_button.click()
    assert wizard.step == RESULTS
    qtbot.waitUntil(lambda: wizard.result is not None or bool(wizard.result_error), timeout=TIMEOUT_MS)
    res = wizard.result
    assert res is not None and res.robot.method == "hand_eye", wizard.result_error
    err_mm = 1000 * np.linalg.norm(res.robot.T_base_sensor.translation - cell.rig.T_base_sensor.translation)
    assert err_mm < 0.5 and rotation_angle_deg(res.robot.T_base_sensor, cell.rig.T_base_sensor) < 0.1
    robot = [c for c in wizard.checks() if c.name == "robot residual"]
    assert robot and robot[0].ok and robot[0].value < 0.1
    # back to touch points: the board comes off the flange, the flange poses are kept
    wizard.back()
    w.set_robot_method(TOUCH_POINTS)
    assert cell.T_flange_board is None and len(wizard.flange_poses()) == 8
    assert rp.robot_label.text() == "simulated UR5e, touch probe tip"
    assert (
        rp.method_combo.currentIndex() == 0
        and w.blocker_label.text() == "Next is disabled: 0 of 8 touch points"
    )
    w.close_workers()


def test_the_calibrate_page_runs_the_wizard_on_the_real_head(qtbot, tmp_path):
    """With a real head configured: the live view lets go of the cameras, the head connects off
    the GUI thread, the wizard takes its cameras' sizes and the 3D sensor's factory model, and
    its live frames are the head's (SDKs faked: a uniform scene, so the heating check says
    NO-GO); closing the wizard closes the cameras. A head that does not connect is a dialog."""
    from PySide6.QtWidgets import QMessageBox

    from tests.core.sensors.real_fakes import (
        COLOUR_WH,
        DEPTH_WH,
        THERMAL_WH,
        FakeClock,
        FakeHarvester,
        FakeRealSense,
    )
    from thermoteach_app.core.calibration.real_source import RealCalibrationSource
    from thermoteach_app.core.cell_status import CellStatus
    from thermoteach_app.core.sensors.real import GigEThermalCamera, RealSenseCamera
    from thermoteach_app.ui.calibrate_page import CalibratePage

    log: list = []

    def factory():
        rs = FakeRealSense(lambda k: 1000.0 + k * 1000 / 30, log=log)
        harv = FakeHarvester(
            range(10_000), lambda j: 1.0 + j / 60, lambda j: 1.0 + j / 60, FakeClock(), log=log
        )
        cam = RealSenseCamera(depth_size=DEPTH_WH, colour_size=COLOUR_WH, rs_module=rs, infrared=True)
        return RealCalibrationSource(cam, GigEThermalCamera("p.cti", harvester_factory=harv))

    released = []
    page = CalibratePage(
        CellStatus(),
        wizard_folder=tmp_path / "calib",
        release_sensor=lambda: released.append(1),
        calibration_source_factory=factory,
    )
    qtbot.addWidget(page)
    page.show()
    assert page.start_button.text().endswith("(real sensor head)")
    assert page.start_wizard() is None and released == [1]
    qtbot.waitUntil(lambda: page.wizard_widget is not None, timeout=20_000)
    w = page.wizard_widget
    wizard = w.wizard
    assert w.cell is None and isinstance(w.source, RealCalibrationSource)
    assert (wizard.session.depth_camera.width, wizard.session.depth_camera.height) == DEPTH_WH
    assert (wizard.nominal["rgb"].width, wizard.nominal["thermal"].width) == (COLOUR_WH[0], THERMAL_WH[0])
    assert not w.capture_pages[RGB_STEP].suggest_button.isEnabled()  # nothing to move the board
    qtbot.waitUntil(lambda: wizard.live is not None, timeout=20_000)
    assert wizard.live.frame.intensity.shape == DEPTH_WH[::-1]
    assert w.board_page.contrast_label.text().startswith("NO-GO")
    w.close_workers()
    assert ("stop",) in log and not w.source.connected

    def broken():
        cam = RealSenseCamera(rs_module=FakeRealSense(lambda k: 0.0), infrared=True)

        class Dead:
            def connect(self):
                raise OSError("no thermal camera on the network")

            def close(self):
                pass

        return RealCalibrationSource(cam, Dead())

    restored = []
    other = CalibratePage(
        CellStatus(),
        wizard_folder=tmp_path / "c2",
        release_sensor=lambda: released.append(2),
        restore_sensor=lambda: restored.append(1),
        calibration_source_factory=broken,
    )
    qtbot.addWidget(other)
    other.show()
    assert other.start_wizard() is None
    qtbot.waitUntil(lambda: other.findChild(QMessageBox, "wizardSourceError") is not None, timeout=20_000)
    box = other.findChild(QMessageBox, "wizardSourceError")
    assert "no thermal camera on the network" in box.text() and other.wizard_widget is None
    assert other.start_button.isEnabled()
    assert released == [1, 2] and restored == [1]  # the live view has its cameras back
    box.close()
