"""A configurable cell: the 3D sensor's placement, the cameras on the bar, image sizes, against closed forms."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sim_support import FAST

from thermoteach_app.core.frames import Label
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import DEFAULT_VIEW_ANGLE_DEG, SimulationConfig
from thermoteach_app.core.sensors.simulated.rig import UR5E_REACH_M, CellLayout, SensorModels
from thermoteach_app.core.sensors.simulated.scene import PLATE_SIZE_M

PLATE_TOP_Z = 0.01
TARGET_Z = 0.02  # the sensor looks at the object's centre, 2 cm above the table


def _plane_fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit normal (pointing at the origin's side) and distance from the origin of a least-squares plane."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    if normal @ centre > 0:
        normal = -normal
    return normal, float(-normal @ centre)


def test_default_placement_is_the_historical_cell():
    cfg = SimulationConfig()
    assert cfg.sensor_view_angle_deg == pytest.approx(53.1301, abs=1e-4)
    layout = CellLayout.from_config(cfg)
    assert layout == CellLayout()  # exactly the literal eye (0, -0.8, 0.62)
    np.testing.assert_array_equal(layout.T_world_sensor.matrix, CellLayout().T_world_sensor.matrix)
    assert layout.view_angle_deg == pytest.approx(DEFAULT_VIEW_ANGLE_DEG, abs=1e-9)
    assert layout.azimuth_deg == pytest.approx(-90.0, abs=1e-9)
    assert SensorModels.from_config(cfg) == SensorModels()


def test_default_config_renders_what_the_explicit_historical_cell_renders():
    cfg = SimulationConfig(seed=7, seconds=1.5, **FAST)
    new = SimulatedCell(cfg)
    old = SimulatedCell(cfg, layout=CellLayout(), models=SensorModels())
    for i in (0, 14):
        a, b = new.render(i), old.render(i)
        np.testing.assert_array_equal(a.depth_m, b.depth_m)
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.thermal_c, b.thermal_c)
        assert a.timestamps == b.timestamps


@pytest.mark.parametrize(
    ("view_deg", "azimuth_deg", "distance_m"),
    [(0.0, -90.0, 0.8), (30.0, 0.0, 1.2), (60.0, -135.0, 1.0), (70.0, -90.0, 1.0)],
)
def test_sensor_sees_the_plate_at_the_configured_angle_and_distance(view_deg, azimuth_deg, distance_m):
    cfg = SimulationConfig(
        sensor_view_angle_deg=view_deg,
        sensor_azimuth_deg=azimuth_deg,
        sensor_distance_m=distance_m,
        depth_dropout=0.0,
        **FAST,
    )
    cell = SimulatedCell(cfg)
    # The plate's top seen by the 3D sensor alone (static cast, no noise), in the sensor frame.
    stream = cell.depth_stream
    z = stream.z.astype(np.float64).reshape(cell.rig.depth_camera.height, -1)
    pts = cell.rig.depth_camera.backproject(z).reshape(-1, 3)
    ok = np.isfinite(pts[:, 2]) & (stream.view.labels == Label.OBJECT)
    pts = pts[ok]
    normal, offset = _plane_fit(pts)
    for tol in (3e-3, 3e-4, 3e-5):  # drop the plate's side walls
        inliers = np.abs(pts @ normal + offset) < tol
        normal, offset = _plane_fit(pts[inliers])
    assert inliers.mean() > 0.75  # at 70 degrees the front wall fills 15 % of the object pixels
    # Closed form: the optical axis (sensor z) makes the view angle with the plate's normal, the
    # image x axis is horizontal, and the sensor is d cos(theta) + 1 cm above the plate's top.
    angle = np.degrees(np.arccos(min(abs(normal[2]), 1.0)))  # a unit normal's |z| can round above 1
    assert angle == pytest.approx(view_deg, abs=0.05)
    assert abs(normal[0]) < 1e-3
    assert offset == pytest.approx(
        distance_m * np.cos(np.radians(view_deg)) + TARGET_Z - PLATE_TOP_Z, abs=1e-4
    )
    # The sensor looks at the object's centre from the configured distance and side.
    T = cell.T_world_sensor
    eye = T.translation
    assert np.linalg.norm(eye - [0.0, 0.0, TARGET_Z]) == pytest.approx(distance_m, abs=1e-9)
    np.testing.assert_allclose(
        T.apply(np.array([[0.0, 0.0, distance_m]]))[0], [0.0, 0.0, TARGET_Z], atol=1e-9
    )
    if view_deg > 0:
        assert np.degrees(np.arctan2(eye[1], eye[0])) == pytest.approx(azimuth_deg, abs=1e-6)
    meta = json.loads(json.dumps(cell.metadata()))
    assert meta["config"]["sensor_view_angle_deg"] == view_deg
    assert meta["layout"]["sensor_distance_m"] == pytest.approx(distance_m, abs=1e-9)
    assert meta["layout"]["sensor_view_angle_deg"] == pytest.approx(view_deg, abs=1e-6)


def test_straight_down_depth_is_flat_over_the_plate():
    # Looking along the plate's normal every plate pixel has the same z-depth: d + 1 cm.
    cell = SimulatedCell(
        SimulationConfig(sensor_view_angle_deg=0.0, sensor_distance_m=0.9, seconds=1.0, **FAST)
    )
    frame, truth = cell.render_with_truth(0)
    world = cell.T_world_sensor.apply(
        cell.rig.depth_camera.backproject(frame.depth_m.astype(np.float64)).reshape(-1, 3)
    )
    lx, ly, _ = PLATE_SIZE_M
    inner = (np.abs(world[:, 0]) < lx / 2 - 0.01) & (np.abs(world[:, 1]) < ly / 2 - 0.01)
    on_plate = inner & (truth.labels.ravel() == Label.OBJECT) & np.isfinite(frame.depth_m.ravel())
    assert on_plate.sum() > 5000
    z = frame.depth_m.ravel()[on_plate]
    assert np.median(z) == pytest.approx(0.9 + TARGET_Z - PLATE_TOP_Z, abs=5e-5)
    assert np.std(z) < 4 * 0.15e-3 * 0.91**2  # noise only: 0.15 mm at 1 m, facing the sensor
    # Image x runs along the table's x (azimuth -90: the sensor's bottom edge faces the robot).
    np.testing.assert_allclose(cell.T_world_sensor.rotation[:, 0], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cell.T_world_sensor.rotation[:, 2], [0.0, 0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("view_deg", [0.0, 30.0, DEFAULT_VIEW_ANGLE_DEG, 70.0, 80.0])
@pytest.mark.parametrize("azimuth_deg", [-180.0, -90.0, 0.0, 45.0, 90.0])
def test_robot_base_stays_within_reach_of_the_object_whatever_the_sensor(view_deg, azimuth_deg):
    layout = CellLayout.from_placement(view_deg, azimuth_deg, 2.5)
    np.testing.assert_array_equal(layout.T_world_base.matrix, CellLayout().T_world_base.matrix)
    lx, ly, _ = PLATE_SIZE_M
    # Every point of the built-in objects' footprints up to the cylinder's 48 mm crown.
    corners = np.array(
        [[sx * lx / 2, sy * ly / 2, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, 0.05)]
    )
    reach = np.linalg.norm(corners - layout.T_world_base.translation, axis=1)
    assert reach.max() < UR5E_REACH_M
    # The sensor head stays clear of the robot base (75 mm radius, 100 mm high).
    eye = np.asarray(layout.sensor_eye_world_m)
    base = layout.T_world_base.translation
    assert np.linalg.norm(eye[:2] - base[:2]) > 0.075 or eye[2] > 0.1


def test_camera_offsets_on_the_bar_look_at_the_object():
    cfg = SimulationConfig(
        rgb_offset_sensor_m=(0.2, -0.05, 0.0), thermal_offset_sensor_m=(-0.05, 0.03, 0.01), **FAST
    )
    cell = SimulatedCell(cfg)
    target = np.array([0.0, 0.0, cfg.sensor_distance_m])
    for T, off in (
        (cell.rig.T_sensor_rgb, cfg.rgb_offset_sensor_m),
        (cell.rig.T_sensor_thermal, cfg.thermal_offset_sensor_m),
    ):
        np.testing.assert_allclose(T.translation, off, atol=1e-12)
        axis = T.rotation[:, 2]
        to_target = (target - T.translation) / np.linalg.norm(target - T.translation)
        np.testing.assert_allclose(axis, to_target, atol=1e-12)


def test_image_sizes_per_stream():
    cfg = SimulationConfig(
        depth_size=(1024, 768),
        rgb_size=(1920, 1080),
        thermal_size=(640, 512),
        depth_scale=0.25,
        rgb_scale=0.125,
        seconds=0.5,
    )
    cell = SimulatedCell(cfg)
    frame = cell.render(2)
    assert frame.depth_m.shape == (192, 256)
    assert frame.rgb.shape == (135, 240, 3)
    assert frame.thermal_c.shape == (512, 640)
    th = cell.rig.thermal_camera
    # Same 24 degree lens: twice the pixels, twice the focal length of the 320 x 256 camera.
    assert th.fx == pytest.approx(0.5 * 640 / np.tan(np.radians(12.0)), rel=1e-12)
    assert th.fy == th.fx
    meta = cell.metadata()
    assert meta["config"]["thermal_size"] == [640, 512]
    assert "640 x 512" in meta["sensors"]["thermal"]
    # The hand is seen at skin temperature and the plate at ambient.
    assert 32.0 < float(frame.thermal_c.max()) < 35.0
    assert float(np.median(frame.thermal_c)) == pytest.approx(cfg.ambient_c, abs=0.5)
