"""Rendering of the simulated cell against analytic geometry, projection of the truth and the Sensor protocol."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sim_support import FAST

from thermoteach_app.core.frames import Label
from thermoteach_app.core.sensors.base import Sensor
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.rig import CellLayout

PLATE_TOP_Z = 0.01  # the plate is 0.3 x 0.2 x 0.01 m, centred on the table origin


def _frame_at(cell: SimulatedCell, t: float) -> int:
    return int(round(t * cell.frame_rate_hz))


def _contact_frame(cell: SimulatedCell) -> int:
    truth = cell.stroke_truth()
    return _frame_at(cell, 0.5 * (truth.extra["t_touch_s"] + truth.extra["t_lift_s"]))


def test_is_a_sensor_with_json_metadata(plate_cell):
    assert isinstance(plate_cell, Sensor)
    meta = json.loads(json.dumps(plate_cell.metadata()))
    assert meta["config"]["material"] == "abs"
    assert meta["rig"]["thermal_camera"]["width"] == 320
    assert meta["n_frames"] == plate_cell.n_frames


def test_frame_shapes_units_and_read_to_the_end():
    cell = SimulatedCell(SimulationConfig(seconds=0.35, **FAST))
    frames = []
    while (f := cell.read()) is not None:
        frames.append(f)
    assert len(frames) == cell.n_frames == 4  # 0, 0.1, 0.2, 0.3 s
    f = frames[-1]
    rig = cell.rig
    assert f.depth_m.shape == (rig.depth_camera.height, rig.depth_camera.width)
    assert f.depth_m.dtype == np.float32
    assert f.rgb.shape == (rig.rgb_camera.height, rig.rgb_camera.width, 3)
    assert f.thermal_c.shape == (256, 320) and f.thermal_c.dtype == np.float32
    assert f.timestamps["thermal"] == pytest.approx(0.3)
    # 14-bit TemperatureLinear at 0.04 K per count.
    counts = (f.thermal_c.astype(np.float64) + 273.15) / 0.04
    np.testing.assert_allclose(counts, np.rint(counts), atol=2e-3)
    assert cell.truth() is not None and cell.truth().contact_point_sensor is None  # still hovering
    cell.reset()
    assert cell.read().index == 0


def test_depth_agrees_with_the_plate_plane(plate_cell_half):
    cell = plate_cell_half
    frame, truth = cell.render_with_truth(_contact_frame(cell))
    pts = cell.rig.depth_camera.backproject(frame.depth_m).reshape(-1, 3)
    labels = truth.labels.ravel()
    ok = np.isfinite(pts[:, 2]) & (labels == Label.OBJECT)
    # The base frame shares the table's z axis (z up, origin on the table top).
    world_z = cell.rig.T_base_sensor.apply(pts[ok])[:, 2]
    xy = CellLayout().T_world_sensor.apply(pts[ok])[:, :2]
    top = (np.abs(xy[:, 0]) < 0.14) & (np.abs(xy[:, 1]) < 0.09)
    dev = world_z[top] - PLATE_TOP_Z
    assert top.sum() > 5000
    assert abs(dev.mean()) < 3e-5
    assert 0.05e-3 < dev.std() < 0.4e-3  # noise of about 0.15 mm along the ray
    assert np.abs(dev).max() < 2.5e-3


def test_finger_occludes_the_contact_point(plate_cell_half):
    cell = plate_cell_half
    cam = cell.rig.depth_camera
    truth = cell.stroke_truth()
    t0, t1 = truth.extra["t_touch_s"], truth.extra["t_lift_s"]
    checked = 0
    for i in range(_frame_at(cell, t0) + 1, _frame_at(cell, t1), 9):
        frame, ft = cell.render_with_truth(i)
        assert ft.contact_point_sensor is not None and ft.pressure > 0
        uv, z = cam.project(ft.contact_point_sensor[None])
        u, v = np.rint(uv[0]).astype(int)
        d = frame.depth_m[v, u]
        assert np.isnan(d) or ft.labels[v, u] == Label.HAND
        if np.isfinite(d):
            assert d < z[0] - 1e-3  # the finger is in front of the contact point
        checked += 1
    assert checked >= 4


def test_labels_consistent_with_geometry(plate_cell_half):
    cell = plate_cell_half
    frame, ft = cell.render_with_truth(_contact_frame(cell))
    pts = cell.rig.depth_camera.backproject(frame.depth_m).reshape(-1, 3)
    ok = np.isfinite(pts[:, 2])
    world = CellLayout().T_world_sensor.apply(np.where(ok[:, None], pts, 0.0))
    lab = ft.labels.ravel()
    assert set(np.unique(lab)) <= {Label.BACKGROUND, Label.OBJECT, Label.HAND}
    obj = ok & (lab == Label.OBJECT)
    assert np.all(np.abs(world[obj, 0]) < 0.152) and np.all(np.abs(world[obj, 1]) < 0.102)
    assert np.all((world[obj, 2] > -2e-3) & (world[obj, 2] < PLATE_TOP_Z + 2e-3))
    hand = ok & (lab == Label.HAND)
    tip = CellLayout().T_world_sensor.apply(ft.contact_point_sensor[None])[0]
    assert hand.sum() > 500
    assert np.all(world[hand, 2] > PLATE_TOP_Z - 3e-3)  # the pressed fingertip dips < 2 mm
    assert np.all(np.linalg.norm(world[hand] - tip, axis=1) < 0.40)
    bg = ok & (lab == Label.BACKGROUND)
    on_table = np.abs(world[bg, 2]) < 2e-3
    on_base = np.linalg.norm(world[bg, :2] - [0.0, -0.45], axis=1) < 0.077
    assert np.all(on_table | on_base)
    # Pixels inside the plate's footprint far from the hand show the object.
    inside = (
        ok
        & (np.abs(world[:, 0]) < 0.12)
        & (np.abs(world[:, 1]) < 0.08)
        & (np.abs(world[:, 2] - PLATE_TOP_Z) < 1e-3)
    )
    far = np.linalg.norm(world[:, :2] - tip[:2], axis=1) > 0.1
    assert np.all(lab[inside & far] == Label.OBJECT)


def test_thermal_trace_lies_on_the_true_stroke(plate_cell):
    cell = plate_cell
    truth = cell.stroke_truth()
    frame = cell.render(cell.n_frames - 1)  # after lift-off, the hand has retreated
    assert cell.render_with_truth(cell.n_frames - 1)[1].contact_point_sensor is None
    rig = cell.rig
    img = frame.thermal_c
    uv, _ = rig.thermal_camera.project(rig.T_thermal_sensor.apply(truth.polyline_sensor))
    px = np.rint(uv).astype(int)
    on_stroke = img[px[20:-20, 1], px[20:-20, 0]]
    ambient = cell.config.ambient_c
    # Ages 2.6 to 7.6 s at 0.33 s dwell: about 1 K left (emissivity 0.92, 1 px blur).
    assert np.median(on_stroke) > ambient + 0.6
    assert np.all(on_stroke > ambient + 0.3)
    # Elsewhere on the plate (>= 30 mm from the stroke, left of the retreated hand): ambient.
    gx, gy = np.meshgrid(np.linspace(-0.13, 0.05, 30), np.linspace(-0.09, 0.09, 30))
    plate = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, PLATE_TOP_Z)], axis=1)
    plate = plate[np.abs(plate[:, 1]) > 0.03]
    p_sensor = CellLayout().T_world_sensor.inverse().apply(plate)
    uv2, _ = rig.thermal_camera.project(rig.T_thermal_sensor.apply(p_sensor))
    px2 = np.rint(uv2).astype(int)
    away = img[px2[:, 1], px2[:, 0]]
    assert np.abs(away - ambient).max() < 0.25  # NETD 50 mK, 0.04 K counts


def test_thermal_sees_the_hand_at_skin_temperature(plate_cell):
    frame, ft = plate_cell.render_with_truth(_contact_frame(plate_cell))
    assert 32.0 < float(frame.thermal_c.max()) < 35.0
    rig = plate_cell.rig
    _, _, tip, _ = plate_cell.plan.state(frame.time_s)
    tip_sensor = plate_cell.T_sensor_world.apply(tip[None])
    uv, _ = rig.rgb_camera.project(rig.T_rgb_sensor.apply(tip_sensor))
    u, v = np.rint(uv[0]).astype(int)
    r, g, b = frame.rgb[v, u].astype(int)
    assert r > g > b  # skin, not the grey plate


def test_deterministic_for_a_seed():
    cfg = SimulationConfig(seed=11, seconds=2.0, **FAST)
    a, b = SimulatedCell(cfg), SimulatedCell(cfg)
    for i in (0, 15):
        fa, fb = a.render(i), b.render(i)
        np.testing.assert_array_equal(fa.depth_m, fb.depth_m)
        np.testing.assert_array_equal(fa.rgb, fb.rgb)
        np.testing.assert_array_equal(fa.thermal_c, fb.thermal_c)
    # Reading in order gives the same frames as random access.
    for _ in range(16):
        last = a.read()
    np.testing.assert_array_equal(last.rgb, b.render(15).rgb)
    c = SimulatedCell(SimulationConfig(seed=12, seconds=2.0, **FAST))
    assert not np.array_equal(c.render(15).rgb, b.render(15).rgb)
    assert not np.array_equal(c.stroke_truth().extra["pressure"], b.stroke_truth().extra["pressure"])


def test_looping_cell_never_ends():
    cell = SimulatedCell(SimulationConfig(seconds=0.5, **FAST), looping=True)
    n = cell.n_frames
    frames = [cell.read() for _ in range(2 * n + 1)]
    assert all(f is not None for f in frames)
    stamps = [f.timestamps["thermal"] for f in frames]
    assert np.all(np.diff(stamps) > 0)
    assert frames[n].index == n
    # The stroke starts again: frame n shows the scene of frame 0 (fresh noise, cool object).
    _, t0 = cell.render_with_truth(0)
    _, tn = cell.render_with_truth(n)
    np.testing.assert_array_equal(t0.labels, tn.labels)
    assert not np.array_equal(frames[0].rgb, frames[n].rgb)


@pytest.mark.parametrize("obj", ["cylinder", "freeform"])
def test_curved_objects_carry_the_stroke_on_their_surface(obj):
    from thermoteach_app.core.sensors.simulated.scene import CYLINDER_RADIUS_M, freeform_height

    cell = SimulatedCell(SimulationConfig(object=obj, stroke="arc", seconds=1.0, **FAST))
    world = CellLayout().T_world_sensor.apply(cell.stroke_truth().polyline_sensor)
    x, y = world[:, 0], world[:, 1]
    if obj == "cylinder":
        r = CYLINDER_RADIUS_M
        expected = 0.01 + np.sqrt(r**2 - y**2) - np.sqrt(r**2 - 0.1**2)
    else:
        expected = freeform_height(x, y)
    np.testing.assert_allclose(world[:, 2], expected, atol=3e-4)
    seg = np.linalg.norm(np.diff(world, axis=0), axis=1)
    assert seg.sum() == pytest.approx(0.15, rel=0.01)  # length along the surface
    frame = cell.render(5)
    assert np.isfinite(frame.depth_m).mean() > 0.3


def test_loads_a_user_mesh(tmp_path):
    import open3d as o3d

    box = o3d.geometry.TriangleMesh.create_box(200.0, 150.0, 30.0)  # millimetres
    path = tmp_path / "part.stl"
    box.compute_triangle_normals()
    assert o3d.io.write_triangle_mesh(str(path), box)
    with pytest.raises(ValueError, match="mesh_scale"):
        SimulatedCell(SimulationConfig(object=str(path), **FAST))
    cell = SimulatedCell(
        SimulationConfig(object=str(path), mesh_scale=0.001, length_m=0.1, seconds=1.0, **FAST)
    )
    world = CellLayout().T_world_sensor.apply(cell.stroke_truth().polyline_sensor)
    np.testing.assert_allclose(world[:, 2], 0.03, atol=1e-6)


def test_second_view_shadow_of_the_hand_has_no_depth():
    # An active stereo sensor reconstructs only what both of its views see: beside the finger,
    # where the hand hides the surface from the second view, depth is missing. With a 1 mm
    # baseline the shadow all but vanishes and only the random dropouts remain.
    def missing_object_pixels(baseline: float) -> tuple[int, int]:
        cell = SimulatedCell(SimulationConfig(stereo_baseline_m=baseline, seed=2, depth_dropout=0.0, **FAST))
        frame, ft = cell.render_with_truth(_contact_frame(cell))
        seen_statically = cell.depth_stream.valid.reshape(frame.depth_m.shape)
        obj = (ft.labels == Label.OBJECT) & seen_statically
        return int(np.sum(obj & np.isnan(frame.depth_m))), int(obj.sum())

    wide, n_wide = missing_object_pixels(0.15)
    narrow, _ = missing_object_pixels(0.001)
    assert n_wide > 1000
    assert wide > 30 and wide > 10 * max(narrow, 1)


def test_only_the_fingertip_touches_a_curved_object():
    import open3d as o3d

    cell = SimulatedCell(SimulationConfig(object="cylinder", stroke="zigzag", depth_scale=0.1, rgb_scale=0.1))
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(cell.meshes[0].to_o3d())
    verts = cell.hand_mesh.vertices
    dist = np.linalg.norm(verts, axis=1)  # from the fingertip sphere's centre
    tip, rest = dist <= cell.config.finger_width_m / 2 + 1e-6, dist > 0.015
    for t in np.linspace(cell.plan.t_touch_s, cell.plan.t_lift_s, 8):
        hand = cell.hand_state(float(t))
        sd = scene.compute_signed_distance(o3d.core.Tensor(hand.vertices_world.astype(np.float32))).numpy()
        assert sd[rest].min() > 0.005  # the hand beyond the distal phalanx stays clear
        assert -0.003 < sd[tip].min() < 0.0  # the fingertip presses in by the contact's indentation
