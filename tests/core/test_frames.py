import numpy as np
import pytest

from thermoteach_app.core.frames import Frame, FusedCloud, Rig
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.sensors.simulated.rig import CellLayout, default_rig


def test_rig_dict_round_trip():
    rig = default_rig(depth_scale=0.25)
    back = Rig.from_dict(rig.to_dict())
    assert back.depth_camera == rig.depth_camera and back.thermal_camera == rig.thermal_camera
    np.testing.assert_allclose(back.T_base_sensor.matrix, rig.T_base_sensor.matrix)


def test_rig_checks_frames():
    rig = default_rig(depth_scale=0.1)
    with pytest.raises(ValueError, match="T_sensor_rgb must map rgb -> sensor"):
        Rig(
            rig.depth_camera,
            rig.rgb_camera,
            rig.thermal_camera,
            Transform.identity("sensor", "rgb"),
            rig.T_sensor_thermal,
            rig.T_base_sensor,
        )


def test_cell_layout_matches_paper_scale():
    lay = CellLayout()
    rig = default_rig()
    assert lay.object_distance_m == pytest.approx(1.0, abs=0.02)
    # the object centre projects to the centre of every camera
    centre = np.array([[0.0, 0.0, lay.object_distance_m]])
    for cam, T in ((rig.rgb_camera, rig.T_rgb_sensor), (rig.thermal_camera, rig.T_thermal_sensor)):
        uv, _ = cam.project(T.apply(centre))
        np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-6)
    # robot base lies between the sensor and the object
    base_in_sensor = rig.T_base_sensor.inverse().translation
    assert 0.3 < base_in_sensor[2] < lay.object_distance_m
    # thermal camera: 1.3 mm per pixel at 1 m (FLIR A35 with the 19 mm lens)
    assert 1.0 / rig.thermal_camera.fx == pytest.approx(1.3e-3, rel=0.05)


def test_frame_validates():
    ok = dict(
        index=0,
        depth_m=np.zeros((4, 5), np.float32),
        rgb=np.zeros((4, 5, 3), np.uint8),
        thermal_c=np.zeros((2, 3), np.float32),
        timestamps={"depth": 0, "rgb": 0, "thermal": 0},
    )
    Frame(**ok)
    with pytest.raises(ValueError, match="rgb must be"):
        Frame(**{**ok, "rgb": np.zeros((4, 5), np.uint8)})
    with pytest.raises(ValueError, match="timestamps missing"):
        Frame(**{**ok, "timestamps": {"depth": 0}})


def test_fused_cloud_subset():
    n = 6
    c = FusedCloud(
        np.random.rand(n, 3),
        np.zeros((n, 3), np.uint8),
        np.arange(n, dtype=np.float32),
        np.ones(n, bool),
        np.ones(n, bool),
        np.arange(n),
    )
    s = c.subset(c.temperature_c > 2)
    assert len(s) == 3 and list(s.pixel_index) == [3, 4, 5]
    with pytest.raises(ValueError, match="rows"):
        FusedCloud(
            np.zeros((3, 3)),
            np.zeros((2, 3), np.uint8),
            np.zeros(3, np.float32),
            np.ones(3, bool),
            np.ones(3, bool),
            np.arange(3),
        )
