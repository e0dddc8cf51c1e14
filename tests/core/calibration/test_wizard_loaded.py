"""The guided calibration with intrinsics loaded from an earlier calibration file: their steps may be skipped."""

import numpy as np
import pytest

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.calibration_file import CalibrationRecord, write_calibration
from thermoteach_app.core.calibration.coverage import nominal_camera
from thermoteach_app.core.calibration.wizard import (
    EXTRINSICS,
    RGB_STEP,
    THERMAL_STEP,
    CalibrationWizard,
)
from thermoteach_app.core.geometry import CameraModel
from thermoteach_app.core.sensors.simulated.rig import default_rig
from thermoteach_app.errors import InputFileError


@pytest.fixture
def wizard(tmp_path):
    rig = default_rig(depth_scale=0.25, rgb_scale=0.25)
    nominal = {
        "rgb": nominal_camera(rig.rgb_camera.width, rig.rgb_camera.height, 42, "rgb"),
        "thermal": nominal_camera(rig.thermal_camera.width, rig.thermal_camera.height, 24, "thermal"),
    }
    return CalibrationWizard(tmp_path / "s", ChessboardModel(), rig.depth_camera, nominal), rig


def _file(tmp_path, cameras, rms=None):
    rec = CalibrationRecord(cameras=dict(cameras), camera_rms_px=dict(rms or {}))
    return write_calibration(tmp_path / "earlier.yaml", rec)


def test_loaded_intrinsics_open_their_steps_and_stand_in_for_views(wizard, tmp_path):
    w, rig = wizard
    assert w.blocker(RGB_STEP).startswith("coverage not reached")
    path = _file(
        tmp_path, {"rgb": rig.rgb_camera, "thermal": rig.thermal_camera}, {"rgb": 0.21, "thermal": 0.17}
    )
    assert w.load_calibration(path) == ["rgb", "thermal"]
    assert w.blocker(RGB_STEP) == "" and w.blocker(THERMAL_STEP) == ""
    assert w.blocker(EXTRINSICS).startswith("coverage not reached")  # the poses are still to take
    fixed = w.fixed_cameras()
    np.testing.assert_array_equal(fixed["rgb"].K, rig.rgb_camera.K)
    np.testing.assert_array_equal(fixed["thermal"].dist, rig.thermal_camera.dist)
    assert "RMS 0.210 px" in w.loaded_note(RGB_STEP) and "Next skips this step" in w.loaded_note(RGB_STEP)
    assert w.loaded_note(EXTRINSICS) == ""
    # an RGB view taken in its step: the RGB intrinsics are calibrated again, the thermal stay loaded
    w.view_steps["v1"] = RGB_STEP
    w.session.views["v1"] = None  # only its step matters here
    assert set(w.fixed_cameras()) == {"thermal"} and "replace them" in w.loaded_note(RGB_STEP)
    assert w.blocker(RGB_STEP).startswith("coverage not reached")
    del w.session.views["v1"], w.view_steps["v1"]
    # resumed: the loaded intrinsics come back with the session
    w.save()
    again = CalibrationWizard.open(w.folder, w.board, w.session.depth_camera, w.nominal)
    assert again.loaded_from == path and again.blocker(THERMAL_STEP) == ""
    np.testing.assert_array_equal(again.loaded["rgb"].K, rig.rgb_camera.K)


def test_a_file_of_another_cell_or_without_cameras_is_refused(wizard, tmp_path):
    w, rig = wizard
    c = rig.thermal_camera
    half = CameraModel(
        c.width // 2, c.height // 2, c.fx / 2, c.fy / 2, c.cx / 2, c.cy / 2, tuple(c.dist), "thermal"
    )
    path = _file(tmp_path, {"thermal": half})
    with pytest.raises(
        InputFileError, match=r"earlier.yaml.*thermal camera is 160x128, this cell's is 320x256"
    ):
        w.load_calibration(path)
    with pytest.raises(InputFileError, match="no rgb or thermal camera intrinsics and no robot registration"):
        w.load_calibration(_file(tmp_path, {"sensor": rig.depth_camera}))
    with pytest.raises(InputFileError):
        w.load_calibration(tmp_path / "missing.yaml")
    assert w.loaded == {} and w.blocker(THERMAL_STEP).startswith("coverage not reached")


def test_a_loaded_robot_registration_stands_in_for_the_robot_step(wizard, tmp_path, monkeypatch):
    from thermoteach_app.core.calibration.session import CalibrationSession, SessionResult
    from thermoteach_app.core.calibration.wizard import ROBOT
    from thermoteach_app.core.geometry import Transform

    w, rig = wizard
    assert w.blocker(ROBOT) == "0 of 6 touch points"
    t = Transform.from_rotvec([0.1, -0.2, 0.3], [0.4, -0.5, 0.6], "sensor", "base")
    rec = CalibrationRecord(
        transforms={"T_base_sensor": t}, quality={"robot_rms_mm": 0.31, "robot_max_mm": 0.62}
    )
    path = write_calibration(tmp_path / "robot.yaml", rec)
    assert w.load_calibration(path) == ["robot"]
    assert w.blocker(ROBOT) == "" and "residual 0.31 mm: Next skips this step" in w.loaded_note(ROBOT)
    # the session registers no robot (no touch points): the loaded registration goes into the result
    monkeypatch.setattr(CalibrationSession, "compute", lambda self, fixed=None: SessionResult())
    res = w.computation()()
    assert res.robot is not None and res.robot.method == "loaded"
    np.testing.assert_allclose(res.robot.T_base_sensor.matrix, t.matrix)
    assert (res.robot.rms_mm, res.robot.max_mm) == (0.31, 0.62)
    w.result = res
    robot = [c for c in w.checks() if c.name.startswith("robot")]
    assert robot[0].name == "robot residual (loaded)" and robot[0].ok
    written = w.session.record(res)
    np.testing.assert_allclose(written.transforms["T_base_sensor"].matrix, t.matrix)
    assert written.quality["robot_rms_mm"] == 0.31 and written.quality["robot_max_mm"] == 0.62
    # a touch point taken here: the step's own registration replaces the loaded one
    w.session.touch_points.append(None)
    assert w.blocker(ROBOT) == "1 of 6 touch points" and "replaces it" in w.loaded_note(ROBOT)
    w.session.touch_points.clear()
    again = CalibrationWizard.open(w.folder, w.board, w.session.depth_camera, w.nominal)
    np.testing.assert_allclose(again.loaded_robot.matrix, t.matrix)
    assert again.loaded_robot_mm == (0.31, 0.62) and again.blocker(ROBOT) == ""
