import numpy as np
import pytest

from thermoteach_app.core.calibration.calibration_file import (
    CalibrationRecord,
    load_rig,
    read_calibration,
    write_calibration,
)
from thermoteach_app.core.calibration.session import CalibrationSession
from thermoteach_app.errors import InputFileError


def test_save_resume_delete_recompute(computed_session, tmp_path):
    session, res, rig = computed_session
    session.save(tmp_path / "s")
    again = CalibrationSession.load(tmp_path / "s")
    assert list(again.views) == list(session.views)
    v0, v1 = session.views["view_005"], again.views["view_005"]
    np.testing.assert_array_equal(v0.rgb, v1.rgb)
    np.testing.assert_array_equal(v0.thermal_c, v1.thermal_c)
    assert again.touch_points == session.touch_points
    # Deleting views and recomputing gives a new, still good, calibration without them.
    again = session.copy()  # same views with their detections cached: recomputing skips detection
    for vid in ["view_010", "view_011", "view_012", "view_013"]:
        again.delete_view(vid)
    res2 = again.compute()
    assert "view_010" not in res2.intrinsics["thermal"].per_view_rms_px
    assert len(res2.intrinsics["thermal"].per_view_rms_px) == 20
    assert res2.camera("thermal").fx != res.camera("thermal").fx
    assert abs(res2.camera("thermal").fx / rig.thermal_camera.fx - 1) < 0.005
    assert "view_010" in session.views  # the original is untouched
    with pytest.raises(KeyError):
        again.delete_view("view_010")


def test_yaml_round_trip_gives_the_rig(computed_session, tmp_path):
    session, res, _ = computed_session
    path = write_calibration(tmp_path / "cal.yaml", session.record(res))
    text = path.read_text()
    for key in ("camera_matrix", "distortion_coefficients", "image_width", "image_height", "T_base_sensor"):
        assert key in text
    rig = load_rig(path)
    want = session.rig(res)
    np.testing.assert_allclose(rig.thermal_camera.K, want.thermal_camera.K, rtol=1e-12)
    np.testing.assert_allclose(rig.rgb_camera.dist, want.rgb_camera.dist, atol=1e-12)
    np.testing.assert_allclose(rig.T_sensor_thermal.matrix, want.T_sensor_thermal.matrix, atol=1e-12)
    np.testing.assert_allclose(rig.T_base_sensor.matrix, want.T_base_sensor.matrix, atol=1e-12)
    rec = read_calibration(path)
    assert rec.board == session.board
    assert rec.camera_rms_px["thermal"] == pytest.approx(res.refined["thermal"].rms_cam_px)
    assert rec.quality["robot_rms_mm"] == pytest.approx(res.robot.rms_mm)


def test_bad_files_name_the_problem(tmp_path):
    with pytest.raises(InputFileError, match="no session.json"):
        CalibrationSession.load(tmp_path)
    (tmp_path / "session.json").write_text("{not json")
    with pytest.raises(InputFileError, match="not valid JSON"):
        CalibrationSession.load(tmp_path)
    with pytest.raises(InputFileError, match="not found"):
        read_calibration(tmp_path / "missing.yaml")
    partial = write_calibration(tmp_path / "partial.yaml", CalibrationRecord())
    with pytest.raises(InputFileError, match="camera 'sensor' is missing"):
        load_rig(partial)
    with pytest.raises(InputFileError, match=".yaml"):
        write_calibration(tmp_path / "cal.txt", CalibrationRecord())


def _pose_error(got, want):
    """Translation (mm) and rotation (degrees) between two transforms."""
    from scipy.spatial.transform import Rotation

    d = got.inverse() @ want
    return 1000 * float(np.linalg.norm(d.translation)), float(
        np.degrees(Rotation.from_matrix(d.rotation).magnitude())
    )


def test_loaded_intrinsics_are_kept_and_a_few_views_place_the_cameras(computed_session):
    """Intrinsics loaded from an earlier calibration (here the true ones) with six views: the
    cameras keep them exactly, and the extrinsics come within 1 mm and 0.1 degrees of the truth,
    where six views alone leave the intrinsics (and so the poses) loose."""
    session, _, rig = computed_session
    few = session.copy()
    for vid in list(few.views)[6:]:
        few.delete_view(vid)
    fixed = {"rgb": rig.rgb_camera, "thermal": rig.thermal_camera}
    res = few.compute(fixed=fixed)
    assert set(res.intrinsics) == set()  # nothing calibrated for the loaded cameras
    for name in ("rgb", "thermal"):
        cam = res.camera(name)
        np.testing.assert_array_equal(cam.K, fixed[name].K)
        np.testing.assert_array_equal(cam.dist, fixed[name].dist)
        mm, deg = _pose_error(res.refined[name].T_ref_cam, getattr(rig, f"T_sensor_{name}"))
        assert mm < 1.0 and deg < 0.1, (name, mm, deg)
    rec = few.record(res)
    assert (
        "rms_px_intrinsics_rgb" not in rec.quality
        and rec.cameras["rgb"].K.tolist() == fixed["rgb"].K.tolist()
    )
    # the same six views calibrating their own intrinsics: the model moves away from the truth
    own = few.compute()
    assert not np.allclose(own.camera("thermal").K, rig.thermal_camera.K, rtol=1e-4)


def test_loaded_intrinsics_of_another_image_size_are_refused(computed_session):
    from thermoteach_app.core.calibration import CalibrationError
    from thermoteach_app.core.geometry import CameraModel

    session, _, rig = computed_session
    c = rig.thermal_camera
    small = CameraModel(
        c.width // 2, c.height // 2, c.fx / 2, c.fy / 2, c.cx / 2, c.cy / 2, tuple(c.dist), c.name
    )
    with pytest.raises(
        CalibrationError, match=r"thermal intrinsics are for 160x128 images, the views are 320x256"
    ):
        session.copy().compute(fixed={"thermal": small})
