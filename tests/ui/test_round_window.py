"""The main window organised by the round: Calibrate, Teach, Edit, Run, and the status strip."""

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from tests.support.fakes import FakeSensor
from tests.support.sim import fake_recording_spec
from thermoteach_app.core.calibration import CalibrationRecord, write_calibration
from thermoteach_app.core.cell_status import CellStatus, RobotInfo, calibration_info
from thermoteach_app.core.sensors.simulated.rig import default_rig
from thermoteach_app.core.session import LiveSession
from thermoteach_app.ui.sources import SIMULATED, SourceSpec


def open_spec(qtbot, window, spec):
    with qtbot.waitSignal(window.source_opened, timeout=10000) as blocker:
        window.open_source(lambda: spec, spec.description)
    assert blocker.args == [True]


def write_rig_calibration(path, date):
    rig = default_rig(depth_scale=0.1, rgb_scale=0.1)
    rec = CalibrationRecord(
        cameras={"sensor": rig.depth_camera, "rgb": rig.rgb_camera, "thermal": rig.thermal_camera},
        camera_rms_px={"rgb": 0.21, "thermal": 0.34},
        transforms={"T_sensor_rgb": rig.T_sensor_rgb, "T_base_sensor": rig.T_base_sensor},
        quality={"robot_rms_mm": 0.8},
        date=date,
    )
    return write_calibration(path, rec)


def test_the_round_is_four_steps_with_teach_first(make_window):
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False)
    tabs = [window.tabs.tabText(i) for i in range(window.tabs.count())]
    assert tabs == ["1  Calibrate", "2  Teach", "3  Edit", "4  Run"]
    assert window.tabs.currentWidget() is window.teach_page
    assert window.status_strip.isVisible()
    window.tabs.setCurrentWidget(window.edit_page)
    assert window.status_strip.isVisible()  # always visible, whatever the step
    assert "No path yet" in window.edit_page.summary_label.text()
    assert window.run_page.path_label.text() == "No robot path yet."


def test_status_strip_shows_source_robot_and_missing_calibration(qtbot, make_window, tmp_path):
    status = CellStatus(
        robot=RobotInfo(model="ur10e", backend="ur-rtde", host="192.168.1.10", tcp=(0, 0, 0.15, 0, 0, 0))
    )
    window = make_window(LiveSession(None), autostart=False, status=status, sessions_root=tmp_path / "s")
    spec = SourceSpec(FakeSensor(), "fake cell", FakeSensor, SIMULATED, object())
    open_spec(qtbot, window, spec)
    strip = window.status_strip
    assert strip.source_field.value.text() == "simulated cell"
    assert strip.source_field.toolTip() == "fake cell"
    assert strip.robot_field.value.text() == "UR10E (ur-rtde 192.168.1.10), TCP 0, 0, 150 mm"
    # no calibration file: says so, and what stands in for it, as a warning
    assert (
        strip.calibration_field.value.text()
        == "\N{WARNING SIGN} none (the simulated cell uses its exact rig)"
    )
    assert strip.calibration_field.property("warn") is True
    assert strip.session_field.value.text() == "none yet (Record starts one)"
    assert str(tmp_path / "s") in strip.session_field.toolTip()
    page = window.calibrate_page
    assert page.file_label.text() == "none: the simulated cell uses its exact rig"
    # the page points to the guided calibration (issue 11) that its second tab holds
    notes = [n.text() for n in page.findChildren(type(page.file_label), "pageNote")]
    assert any("<b>Guided calibration</b> tab" in n for n in notes)
    assert page.tabs.tabText(1) == "Guided calibration"


def test_calibration_file_date_and_rms_are_read_from_the_file(make_window, tmp_path):
    date = (datetime.now(UTC) - timedelta(days=3)).strftime("%Y-%m-%dT%H:%M:%SZ")
    path = write_rig_calibration(tmp_path / "rig.yaml", date)
    status = CellStatus(calibration=calibration_info(path))
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False, status=status)
    strip = window.status_strip.calibration_field
    assert strip.value.text() == f"rig.yaml, {date[:10]}, RMS 0.34 px"
    assert strip.property("warn") is False
    page = window.calibrate_page
    assert page.file_label.text() == str(path)
    assert page.date_label.text() == f"{date}  (3 days ago)"
    assert page.rms_label.text() == "rgb 0.210 px, thermal 0.340 px"
    assert "T_base_sensor" in page.content_label.text() and "thermal" in page.content_label.text()
    assert page.quality_label.text() == "robot_rms_mm 0.8"
    assert not page.warning_label.isVisibleTo(page)


def test_old_or_unreadable_calibration_is_a_warning(make_window, tmp_path):
    date = (datetime.now(UTC) - timedelta(days=90)).strftime("%Y-%m-%dT%H:%M:%SZ")
    path = write_rig_calibration(tmp_path / "old.yaml", date)
    status = CellStatus(calibration=calibration_info(path))
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False, status=status)
    assert window.status_strip.calibration_field.property("warn") is True
    assert window.calibrate_page.warning_label.text().startswith(
        "\N{WARNING SIGN} calibration is 90 days old"
    )
    status.update(calibration=calibration_info(tmp_path / "missing.yaml"))
    assert window.status_strip.calibration_field.value.text() == "\N{WARNING SIGN} missing.yaml: unreadable"
    assert "calibration file not found" in window.calibrate_page.warning_label.text()


def test_recording_source_says_recording(qtbot, make_window):
    window = make_window(LiveSession(None))
    open_spec(qtbot, window, fake_recording_spec())
    assert window.status_strip.source_field.value.text() == "recording"
    assert window.calibrate_page.file_label.text() == "none: the rig stored in the recording is used"
    assert not window.controls.sim_box.isVisibleTo(window)  # no simulated finger on a recording
    qtbot.waitUntil(lambda: window.session.frames_published >= 2, timeout=5000)
    assert np.isfinite(window.views.thermal_view.colorbar.value_range[0])


@pytest.mark.parametrize("days,warn", [(1.0, False), (45.0, True)])
def test_calibration_age_limit_is_a_setting(make_window, tmp_path, days, warn):
    from PySide6.QtCore import QSettings

    from thermoteach_app.ui.settings import CALIBRATION_MAX_AGE

    QSettings().setValue(CALIBRATION_MAX_AGE, 40)
    date = (datetime.now(UTC) - timedelta(days=days)).strftime("%Y-%m-%dT%H:%M:%SZ")
    status = CellStatus(calibration=calibration_info(write_rig_calibration(tmp_path / "c.yaml", date)))
    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False, status=status)
    assert window.status_model.max_calibration_age_days == 40
    assert window.status_strip.calibration_field.property("warn") is warn
