"""A stroke drawn on the RGB image, mapped onto the object: against points projected by OpenCV."""

from __future__ import annotations

import numpy as np
import pytest

from tests.support.drawing import LX, LZ, project_cv2, surface_points, top_z
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.drawn import (
    DRAWN_SPACING_M,
    DrawingError,
    DrawingTarget,
    cast_pixels,
    drawing_key,
    drawn_stroke,
    drawn_stroke_for_config,
)
from thermoteach_app.core.sensors.simulated.scene import make_object
from thermoteach_app.core.sensors.simulated.stroke import plan_stroke

#: The live view's resolution (640 x 512 RGB).
LIVE = {"depth_scale": 0.5, "rgb_scale": 0.5}


@pytest.fixture(scope="module", params=["plate", "cylinder"])
def drawing(request):
    config = SimulationConfig(object=request.param, **LIVE)
    return request.param, config, DrawingTarget.from_config(config)


def test_rgb_camera_is_distorted():
    """The check below is only worth something if the lens model is not a pinhole."""
    assert DrawingTarget.from_config(SimulationConfig(**LIVE)).camera.has_distortion


def test_pixels_of_known_points_cast_back_onto_them(drawing):
    kind, config, target = drawing
    rng = np.random.default_rng(4)
    xy = np.column_stack([rng.uniform(-0.13, 0.13, 60), rng.uniform(-0.085, 0.085, 60)])
    uv = project_cv2(surface_points(kind, xy), config)
    points, on = cast_pixels(uv, target.camera, target.T_world_rgb, target.meshes)
    assert on.all()
    err = np.linalg.norm(points[:, :2] - xy, axis=1)
    assert err.max() < 5e-4, err.max()
    np.testing.assert_allclose(points[:, 2], top_z(kind, xy[:, 1]), atol=5e-4)


def test_drawn_curve_is_recovered_and_evenly_spaced(drawing):
    kind, config, target = drawing
    # a quarter circle of 60 mm radius about (-0.04, -0.05), known in the object frame
    th = np.linspace(0.0, np.pi / 2, 300)
    xy_true = np.column_stack([-0.04 + 0.06 * np.cos(th), -0.05 + 0.06 * np.sin(th)])
    uv = project_cv2(surface_points(kind, xy_true), config)
    stroke = drawn_stroke_for_config(uv, config, image_size=(target.camera.width, target.camera.height))
    xy = stroke.polyline_object_m
    # every resampled point on the true curve, the ends at the curve's ends
    dist = np.abs(np.linalg.norm(xy - [-0.04, -0.05], axis=1) - 0.06)
    assert dist.max() < 5e-4, dist.max()
    np.testing.assert_allclose(xy[0], xy_true[0], atol=5e-4)
    np.testing.assert_allclose(xy[-1], xy_true[-1], atol=5e-4)
    steps = np.linalg.norm(np.diff(stroke.points_world_m, axis=0), axis=1)
    np.testing.assert_allclose(steps, steps.mean(), rtol=0.02)
    assert abs(steps.mean() - DRAWN_SPACING_M) < 0.2 * DRAWN_SPACING_M
    # the length on the surface: closed form on the plate, the 3D polyline of the truth on the cylinder
    truth3 = surface_points(kind, xy_true)
    true_len = np.sum(np.linalg.norm(np.diff(truth3, axis=0), axis=1))
    assert abs(stroke.length_m - true_len) < 1e-3
    # the overlay's pixels are the resampled points as the camera sees them
    np.testing.assert_allclose(stroke.pixels_rgb, project_cv2(stroke.points_world_m, config), atol=1e-6)
    # the simulator performs it: its dense path follows the drawn polyline on the surface
    cfg = SimulationConfig(
        object=kind, stroke="polyline", polyline_object_m=stroke.as_config_polyline(), **LIVE
    )
    plan = plan_stroke(cfg, make_object(kind), np.random.default_rng(0))
    dist_plan = np.abs(np.linalg.norm(plan.points[:, :2] - [-0.04, -0.05], axis=1) - 0.06)
    assert dist_plan.max() < 5e-4
    np.testing.assert_allclose(plan.points[:, 2], top_z(kind, plan.points[:, 1]), atol=5e-4)


def test_pixels_of_a_smaller_image_are_scaled_to_the_camera():
    config = SimulationConfig(**LIVE)
    target = DrawingTarget.from_config(config)
    xy_true = np.column_stack([np.linspace(-0.08, 0.08, 100), np.full(100, 0.02)])
    uv = project_cv2(surface_points("plate", xy_true), config)
    w, h = target.camera.width, target.camera.height
    half = (uv + 0.5) / 2 - 0.5  # the same drawing on an image of half the size
    stroke = drawn_stroke_for_config(half, config, image_size=(w // 2, h // 2), target=target)
    assert np.abs(stroke.polyline_object_m[:, 1] - 0.02).max() < 5e-4
    np.testing.assert_allclose(stroke.polyline_object_m[[0, -1], 0], [-0.08, 0.08], atol=5e-4)
    # the overlay's pixels are in the drawn image's coordinates
    full = project_cv2(stroke.points_world_m, config)
    np.testing.assert_allclose(stroke.pixels_rgb, (full + 0.5) / 2 - 0.5, atol=1e-6)


def test_ends_beside_the_object_are_dropped():
    config = SimulationConfig(**LIVE)
    target = DrawingTarget.from_config(config)
    # from the table beside the plate (x = -0.20) across the plate's left edge to x = 0.05
    xy = np.column_stack([np.linspace(-0.20, 0.05, 200), np.zeros(200)])
    z = np.where(np.abs(xy[:, 0]) <= LX / 2, LZ, 0.0)
    uv = project_cv2(np.column_stack([xy, z]), config)
    stroke = drawn_stroke(uv, target.camera, target.T_world_rgb, target.meshes)
    # the first kept point lies on the plate's edge, within a pixel (about 1.3 mm here)
    assert -LX / 2 - 1e-6 <= stroke.polyline_object_m[0, 0] < -LX / 2 + 2e-3
    np.testing.assert_allclose(stroke.polyline_object_m[-1], [0.05, 0.0], atol=5e-4)


def _uv(config, kind, xy):
    return project_cv2(surface_points(kind, np.asarray(xy, dtype=np.float64)), config)


def test_rejects_too_short_off_object_and_too_few_points():
    config = SimulationConfig(**LIVE)
    target = DrawingTarget.from_config(config)

    def draw(uv):
        return drawn_stroke(uv, target.camera, target.T_world_rgb, target.meshes)

    with pytest.raises(DrawingError, match="12 mm long on the object; draw at least 20 mm"):
        draw(_uv(config, "plate", [[0.0, 0.0], [0.012, 0.0]]))
    with pytest.raises(DrawingError, match="too few points"):
        draw(_uv(config, "plate", [[0.0, 0.0]]))
    with pytest.raises(DrawingError, match="too few points"):
        draw(_uv(config, "plate", [[0.0, 0.0], [0.0, 0.0]]))
    # out over the table beyond the plate's right edge and back onto it: leaves the object
    u_turn = [[0.10, 0.05], [0.20, 0.05], [0.20, -0.05], [0.10, -0.05]]
    z = [LZ, 0.0, 0.0, LZ]
    uv = project_cv2(np.column_stack([np.asarray(u_turn), z]), config)
    with pytest.raises(DrawingError, match="leaves the work object near pixel"):
        draw(uv)
    # all on the table
    uv = project_cv2(np.array([[0.25, 0.0, 0.0], [0.3, 0.1, 0.0]]), config)
    with pytest.raises(DrawingError, match="does not touch the work object"):
        draw(uv)
    with pytest.raises(DrawingError, match=r"\(N, 2\)"):
        draw(np.zeros((3, 3)))
    # a DrawingError is both the app's error (shown in a dialog) and a ValueError
    assert issubclass(DrawingError, ValueError)


def test_drawing_key_ignores_the_stroke_and_speed():
    base = SimulationConfig(**LIVE)
    take = SimulationConfig(stroke="polyline", polyline_object_m=((0, 0), (0.05, 0)), speed_m_s=0.05, **LIVE)
    assert drawing_key(base) == drawing_key(take)
    assert drawing_key(base) != drawing_key(SimulationConfig(object="cylinder", **LIVE))
