"""Fusion (paper module 1) against analytic geometry and OpenCV.

Every scene here is rendered in the test itself, independently of the fusion's code path:
depth by intersecting the depth camera's rays (closed form, or cv2.undistortPoints with
distortion) with planes; RGB and thermal images as analytic functions of THOSE cameras' pixel
coordinates, ray-cast through cv2.undistortPoints; expected values by projecting the fused
points with cv2.projectPoints.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from thermoteach_app.core.frames import Frame, Rig
from thermoteach_app.core.fusion import (
    Fuser,
    FusionConfig,
    PixelBox,
    depth_to_points_sensor,
    fuse_frame,
    project_to_camera,
    sample_bilinear,
    visible_mask_zbuffer,
)
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.core.sensors.simulated.rig import default_rig

# ---------------------------------------------------------------- analytic scene helpers


class Surface:
    """A plane ``n . p = c`` (sensor frame, metres), optionally bounded to a box of sensor x/y."""

    def __init__(self, normal, offset, xlim=None, ylim=None):
        self.n = np.asarray(normal, float)
        self.c = float(offset)
        self.xlim = xlim
        self.ylim = ylim

    def hit(self, origin, dirs):
        """Ray parameter t (N,) of origin + t * dirs on the surface; inf where missed."""
        denom = dirs @ self.n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.c - origin @ self.n) / denom
        t = np.where(np.isfinite(t) & (t > 1e-9), t, np.inf)
        p = origin + t[:, None] * dirs
        ok = np.ones(t.shape, bool)
        if self.xlim is not None:
            ok &= (p[:, 0] >= self.xlim[0]) & (p[:, 0] <= self.xlim[1])
        if self.ylim is not None:
            ok &= (p[:, 1] >= self.ylim[0]) & (p[:, 1] <= self.ylim[1])
        return np.where(ok, t, np.inf)


def pixel_grid(cam: CameraModel):
    u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
    return u.ravel(), v.ravel()


def cam_rays_cv(cam: CameraModel):
    """Unit-depth rays (H*W, 3) of every pixel, via cv2.undistortPoints (or closed form without distortion)."""
    u, v = pixel_grid(cam)
    if not cam.has_distortion:
        x, y = (u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy
    else:
        pts = np.stack([u, v], 1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-14)
        xy = cv2.undistortPoints(pts, cam.K, cam.dist_array, R=None, P=None, criteria=crit).reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
    return np.stack([x, y, np.ones_like(x)], 1)


def render_depth(cam: CameraModel, surfaces) -> np.ndarray:
    """z-depth image (H, W) float32 of the nearest surface along each depth-camera ray."""
    rays = cam_rays_cv(cam)
    t = np.min([s.hit(np.zeros(3), rays) for s in surfaces], axis=0)
    return np.where(np.isfinite(t), t, np.nan).reshape(cam.height, cam.width).astype(np.float32)


def render_camera(cam: CameraModel, T_sensor_cam: Transform, surfaces, shaders):
    """Ray-cast a camera: per pixel, the shader (u, v) -> value of the nearest surface hit."""
    rays = cam_rays_cv(cam)
    origin = T_sensor_cam.translation
    dirs = rays @ T_sensor_cam.rotation.T
    ts = np.array([s.hit(origin, dirs) for s in surfaces])
    which = np.argmin(ts, axis=0)
    u, v = pixel_grid(cam)
    out = None
    for k, shade in enumerate(shaders):
        val = np.asarray(shade(u, v), float)
        if out is None:
            out = np.full(val.shape, np.nan)
        hit = (which == k) & np.isfinite(ts[k])
        out = np.where(hit if val.ndim == 1 else hit[:, None], val, out)
    return out.reshape((cam.height, cam.width) + out.shape[1:])


def cv_project(points_sensor, T_cam_sensor: Transform, cam: CameraModel):
    """Pixels (N, 2) of sensor-frame points in a camera, by cv2.projectPoints (independent reference)."""
    rvec, _ = cv2.Rodrigues(T_cam_sensor.rotation)
    uv, _ = cv2.projectPoints(
        points_sensor.reshape(-1, 1, 3), rvec, T_cam_sensor.translation, cam.K, cam.dist_array
    )
    return uv.reshape(-1, 2)


def inside(uv, cam: CameraModel, margin=0.0):
    u, v = uv[:, 0], uv[:, 1]
    return (
        (u >= -0.5 + margin)
        & (u < cam.width - 0.5 - margin)
        & (v >= -0.5 + margin)
        & (v < cam.height - 0.5 - margin)
    )


def thermal_field(u, v):
    return 20.0 + 0.04 * u + 0.03 * v + 1.5 * np.sin(u / 9.0) * np.cos(v / 11.0)


def rgb_field(u, v):
    return np.stack([40 + 0.6 * u, 30 + 0.7 * v, 128 + 60 * np.sin(u / 13.0)], axis=1)


def make_frame(rig: Rig, surfaces, thermal_shaders, rgb_shaders) -> Frame:
    depth = render_depth(rig.depth_camera, surfaces)
    thermal = render_camera(rig.thermal_camera, rig.T_sensor_thermal, surfaces, thermal_shaders).astype(
        np.float32
    )
    rgb = (
        np.rint(render_camera(rig.rgb_camera, rig.T_sensor_rgb, surfaces, rgb_shaders))
        .clip(0, 255)
        .astype(np.uint8)
    )
    return Frame(0, depth, rgb, thermal, {"depth": 0.0, "rgb": 0.0, "thermal": 0.25})


# A plane 1 m in front of the sensor, seen at about 40 degrees (like the table in the cell).
PLANE_N = np.array([0.1, -0.6, -0.8]) / np.linalg.norm([0.1, -0.6, -0.8])
PLANE = Surface(PLANE_N, PLANE_N @ [0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def rig_small() -> Rig:
    return default_rig(depth_scale=0.25, rgb_scale=0.25)


@pytest.fixture(scope="module")
def plane_case(rig_small):
    frame = make_frame(rig_small, [PLANE], [thermal_field], [rgb_field])
    cloud = fuse_frame(frame, rig_small)
    return rig_small, frame, cloud


# ---------------------------------------------------------------- plane at a known pose


def test_plane_points_match_analytic_backprojection(plane_case):
    rig, frame, cloud = plane_case
    cam = rig.depth_camera
    finite = np.isfinite(frame.depth_m.ravel())
    assert len(cloud) == finite.sum() > 0.5 * cam.width * cam.height
    np.testing.assert_array_equal(cloud.pixel_index, np.flatnonzero(finite))
    # Each point on the plane, on its pixel's ray (closed-form pinhole: the depth camera is undistorted).
    np.testing.assert_allclose(cloud.xyz @ PLANE_N, PLANE.c, atol=1e-6)
    r, c = np.divmod(cloud.pixel_index, cam.width)
    np.testing.assert_allclose(cloud.xyz[:, 0] / cloud.xyz[:, 2], (c - cam.cx) / cam.fx, atol=1e-7)
    np.testing.assert_allclose(cloud.xyz[:, 1] / cloud.xyz[:, 2], (r - cam.cy) / cam.fy, atol=1e-7)
    assert cloud.labels is None and cloud.time_s == 0.25


def test_plane_temperature_equals_analytic_field(plane_case):
    rig, frame, cloud = plane_case
    cam = rig.thermal_camera
    uv = cv_project(cloud.xyz, rig.T_thermal_sensor, cam)
    # On an unoccluded plane, every point that falls inside the thermal image is visible.
    ins = inside(uv, cam, margin=1e-6)
    assert ins.sum() > 10000
    assert cloud.thermal_valid[ins].all()
    core = (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 1)
    expected = thermal_field(uv[core, 0], uv[core, 1])
    # Bilinear interpolation error of this field is below 0.005 K.
    np.testing.assert_allclose(cloud.temperature_c[core], expected, atol=0.01)


def test_points_outside_the_thermal_image_are_invalid(plane_case):
    rig, frame, cloud = plane_case
    uv = cv_project(cloud.xyz, rig.T_thermal_sensor, rig.thermal_camera)
    outside = ~inside(uv, rig.thermal_camera, margin=-1e-6)
    # The depth camera's 40 degree field of view is much wider than the thermal camera's 24.
    assert outside.sum() > 10000
    assert not cloud.thermal_valid[outside].any()
    assert np.isnan(cloud.temperature_c[outside]).all()
    assert np.isnan(cloud.temperature_c[~cloud.thermal_valid]).all()


def test_plane_colour_equals_analytic_field(plane_case):
    rig, frame, cloud = plane_case
    cam = rig.rgb_camera
    uv = cv_project(cloud.xyz, rig.T_rgb_sensor, cam)
    ins = inside(uv, cam, margin=1e-6)
    assert ins.sum() > 10000
    assert cloud.rgb_valid[ins].all() and not cloud.rgb_valid[~inside(uv, cam, margin=-1e-6)].any()
    core = (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 1)
    expected = rgb_field(uv[core, 0], uv[core, 1])
    # uint8 image (0.5) + uint8 output (0.5) + interpolation (0.05).
    assert np.abs(cloud.rgb[core].astype(float) - expected).max() <= 1.1
    assert (cloud.rgb[~cloud.rgb_valid] == 0).all()


# ---------------------------------------------------------------- hot spot at a known 3D point


def test_hot_spot_lands_on_the_right_points():
    rig = default_rig(depth_scale=0.5, rgb_scale=0.25)
    dc = rig.depth_camera
    ray = np.array([(301.37 - dc.cx) / dc.fx, (222.81 - dc.cy) / dc.fy, 1.0])
    hot = ray * (PLANE.c / (PLANE_N @ ray))  # a point on the plane between depth pixels
    u0, v0 = cv_project(hot[None], rig.T_thermal_sensor, rig.thermal_camera)[0]

    def hot_field(u, v):
        return 22.0 + 8.0 * np.exp(-((u - u0) ** 2 + (v - v0) ** 2) / (2 * 1.2**2))

    frame = make_frame(rig, [PLANE], [hot_field], [rgb_field])
    cloud = fuse_frame(frame, rig)
    t = np.where(cloud.thermal_valid, cloud.temperature_c, -np.inf)
    hottest = np.argsort(t)[::-1][:3]
    dist = np.linalg.norm(cloud.xyz[hottest] - hot, axis=1)
    # Points lie 1.1 to 1.6 mm apart on this plane: the hottest is the one next to the spot.
    assert dist[0] < 1.0e-3 and dist.max() < 1.5e-3, dist
    warm = t > 22.0 + 0.5 * 8.0
    centroid = np.average(cloud.xyz[warm], axis=0, weights=t[warm] - 22.0)
    assert np.linalg.norm(centroid - hot) < 0.5e-3
    assert t.max() > 29.0


# ---------------------------------------------------------------- occlusion


# A background plane 1 m away and a small plate 0.1 m in front of it: the thermal camera, 0.1 m to
# the left of the depth camera, sees the plate's shadow on the background shifted to the right.
BACKGROUND = Surface([0.05, 0.0, 1.0], 1.0)
PLATE = Surface([0.0, 0.0, 1.0], 0.9, xlim=(0.0, 0.03), ylim=(-0.02, 0.02))
PLATE_C = 60.0


def background_t(u, v):
    return 20.0 + 0.02 * u + 0.01 * v


def hidden_from(point, origin, shrink):
    """Whether the segment origin -> point crosses the plate shrunk by ``shrink`` (m) on every side."""
    s = (0.9 - origin[2]) / (point[:, 2] - origin[2])
    q = origin + s[:, None] * (point - origin)
    on_plate = (
        (q[:, 0] > shrink)
        & (q[:, 0] < 0.03 - shrink)
        & (q[:, 1] > -0.02 + shrink)
        & (q[:, 1] < 0.02 - shrink)
    )
    return on_plate & (s > 0) & (s < 1) & (point[:, 2] > 0.9 + 1e-6)


@pytest.fixture(scope="module")
def occlusion_case():
    rig = default_rig(depth_scale=0.5, rgb_scale=0.25)
    red = lambda u, v: np.tile([255.0, 0.0, 0.0], (u.size, 1))  # noqa: E731
    frame = make_frame(
        rig, [BACKGROUND, PLATE], [background_t, lambda u, v: np.full(u.size, PLATE_C)], [rgb_field, red]
    )
    return rig, frame


@pytest.mark.parametrize("radius", [None, 0], ids=["auto-footprint", "no-footprint"])
def test_points_hidden_from_the_thermal_camera_get_no_temperature(occlusion_case, radius):
    # Without the footprint (radius 0) only the per-tap depth test keeps the plate's 60 C out of
    # the background points next to its silhouette.
    rig, frame = occlusion_case
    cloud = fuse_frame(frame, rig, config=FusionConfig(splat_radius_px=radius))
    on_bg = np.abs(cloud.xyz @ BACKGROUND.n - BACKGROUND.c) < 1e-6
    on_plate = np.abs(cloud.xyz[:, 2] - 0.9) < 1e-6
    assert (on_bg | on_plate).all() and on_plate.sum() > 500
    origin = rig.T_sensor_thermal.translation
    # Seen by the depth sensor (they are in the cloud) but hidden from the thermal camera: by more than
    # one depth-point spacing (1 mm at this resolution) from the plate's edge, which the depth image
    # cannot place more finely.
    hidden = on_bg & hidden_from(cloud.xyz, origin, shrink=1.2e-3)
    assert hidden.sum() > 300
    assert not cloud.thermal_valid[hidden].any()
    assert np.isnan(cloud.temperature_c[hidden]).all()
    # Never the occluder's temperature: every valid background point has the background's field,
    # also next to the plate's silhouette (taps on the plate are left out of the interpolation).
    uv = cv_project(cloud.xyz, rig.T_thermal_sensor, rig.thermal_camera)
    valid_bg = on_bg & cloud.thermal_valid
    assert valid_bg.sum() > 20000
    np.testing.assert_allclose(
        cloud.temperature_c[valid_bg], background_t(uv[valid_bg, 0], uv[valid_bg, 1]), atol=0.02
    )
    truly_visible = (
        on_bg & ~hidden_from(cloud.xyz, origin, shrink=-3e-3) & inside(uv, rig.thermal_camera, 1.0)
    )
    assert cloud.thermal_valid[truly_visible].mean() == 1.0
    # The plate's points see the plate: exactly its temperature where all taps fall on it, and a
    # mixture with the background at its silhouette (the plate is visible there; so is what is behind).
    vp = on_plate & cloud.thermal_valid
    assert vp.sum() > 500
    r, c = np.rint(uv[vp, 1]).astype(int), np.rint(uv[vp, 0]).astype(int)
    th = np.pad(frame.thermal_c, 2, mode="edge")
    interior = np.all(
        [th[r + 2 + dr, c + 2 + dc] == PLATE_C for dr in (-1, 0, 1) for dc in (-1, 0, 1)], axis=0
    )
    assert interior.sum() > 300
    np.testing.assert_allclose(cloud.temperature_c[vp][interior], PLATE_C, atol=1e-4)
    assert (cloud.temperature_c[vp] > background_t(0, 0) - 0.1).all() and (
        cloud.temperature_c[vp] <= PLATE_C + 1e-4
    ).all()


def test_region_keeps_occluders_outside_it(occlusion_case):
    rig, frame = occlusion_case
    full = fuse_frame(frame, rig)
    w = rig.depth_camera.width
    origin = rig.T_sensor_thermal.translation
    hidden_pix = full.pixel_index[hidden_from(full.xyz, origin, shrink=1.2e-3)]
    rows, cols = np.divmod(hidden_pix, w)
    # A box around the hidden background strip that leaves the plate's own pixels out.
    plate_cols = np.divmod(full.pixel_index[np.abs(full.xyz[:, 2] - 0.9) < 1e-6], w)[1]
    box = PixelBox(int(rows.min()), int(rows.max()) + 1, int(plate_cols.max()) + 2, int(cols.max()) + 1)
    cloud = fuse_frame(frame, rig, region=box)
    r, c = np.divmod(cloud.pixel_index, w)
    assert ((r >= box.row0) & (r < box.row1) & (c >= box.col0) & (c < box.col1)).all()
    hidden = hidden_from(cloud.xyz, origin, shrink=1.2e-3)
    assert hidden.sum() > 100 and not cloud.thermal_valid[hidden].any()
    # Same result as the full frame at the same pixels.
    lookup = np.searchsorted(full.pixel_index, cloud.pixel_index)
    np.testing.assert_array_equal(full.thermal_valid[lookup], cloud.thermal_valid)
    np.testing.assert_array_equal(full.temperature_c[lookup], cloud.temperature_c)
    # Without the occluder margin the plate is not in the z-buffer and the strip is wrongly visible.
    blind = fuse_frame(frame, rig, region=box, config=FusionConfig(occluder_margin_px=0))
    assert blind.thermal_valid[hidden].mean() > 0.9


def test_mask_region_equals_subset_of_full_cloud(plane_case):
    rig, frame, full = plane_case
    rng = np.random.default_rng(3)
    mask = rng.random(frame.depth_m.shape) < 0.3
    cloud = fuse_frame(frame, rig, region=mask)
    expected = np.flatnonzero(mask.ravel() & np.isfinite(frame.depth_m.ravel()))
    np.testing.assert_array_equal(cloud.pixel_index, expected)
    lookup = np.searchsorted(full.pixel_index, cloud.pixel_index)
    np.testing.assert_array_equal(full.xyz[lookup], cloud.xyz)
    np.testing.assert_array_equal(full.thermal_valid[lookup], cloud.thermal_valid)
    np.testing.assert_allclose(full.temperature_c[lookup], cloud.temperature_c, equal_nan=True)
    np.testing.assert_array_equal(full.rgb[lookup], cloud.rgb)


# ---------------------------------------------------------------- missing depth, distortion


def test_missing_depth_gives_no_points(rig_small):
    frame = make_frame(rig_small, [PLANE], [thermal_field], [rgb_field])
    depth = frame.depth_m.copy()
    depth[100:140, 50:200] = np.nan
    depth[10, :] = 0.0
    depth[20, 5:9] = -1.0
    depth[30, 7] = np.inf
    cloud = fuse_frame(dataclasses.replace(frame, depth_m=depth), rig_small)
    good = np.isfinite(depth) & (depth > 0)
    np.testing.assert_array_equal(cloud.pixel_index, np.flatnonzero(good.ravel()))
    assert np.isfinite(cloud.xyz).all()


def test_distorted_depth_camera_backprojects_onto_the_plane(rig_small):
    dc = dataclasses.replace(rig_small.depth_camera, dist=(-0.2, 0.08, 0.001, -0.0005, 0.0))
    depth = render_depth(dc, [PLANE])
    xyz, pix = depth_to_points_sensor(depth, dc)
    np.testing.assert_allclose(xyz @ PLANE_N, PLANE.c, atol=1e-6)
    # Re-projecting through OpenCV lands on the pixel each point came from.
    uv = cv_project(xyz, Transform.identity("sensor", "sensor"), dc)
    r, c = np.divmod(pix, dc.width)
    assert np.abs(uv - np.stack([c, r], 1)).max() < 1e-3


# ---------------------------------------------------------------- building blocks


def test_project_to_camera_matches_opencv(rig_small):
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.4], (2000, 3))
    for cam, T in (
        (rig_small.thermal_camera, rig_small.T_thermal_sensor),
        (rig_small.rgb_camera, rig_small.T_rgb_sensor),
    ):
        uv, z = project_to_camera(pts, T, cam)
        np.testing.assert_allclose(uv, cv_project(pts, T, cam), atol=1e-6)
        np.testing.assert_allclose(z, T.apply(pts)[:, 2], atol=1e-12)
    rational = CameraModel(
        200, 100, 150.0, 140.0, 99.5, 49.5, (-0.1, 0.02, 0.001, 0.002, 0.0, 0.05, 0.01, 0.0), "cam"
    )
    ident = Transform.identity("cam", "cam")
    uv, _ = project_to_camera(pts, ident, rational)
    np.testing.assert_allclose(uv, cv_project(pts, ident, rational), atol=1e-6)
    behind = np.array([[0.0, 0.0, -1.0]])
    assert np.isnan(project_to_camera(behind, ident, rational)[0]).all()
    with pytest.raises(ValueError, match="camera frame"):
        project_to_camera(pts, rig_small.T_rgb_sensor, rig_small.thermal_camera)


def test_sample_bilinear_matches_scipy_and_is_nan_outside():
    rng = np.random.default_rng(1)
    img = rng.normal(size=(40, 60)).astype(np.float32)
    uv = rng.uniform([0, 0], [59, 39], (500, 2))
    ref = map_coordinates(img.astype(float), [uv[:, 1], uv[:, 0]], order=1)
    np.testing.assert_allclose(sample_bilinear(img, uv), ref, atol=1e-5)
    outside = np.array([[-0.6, 5.0], [59.5, 5.0], [5.0, 39.5], [5.0, -0.51], [np.nan, 1.0]])
    assert np.isnan(sample_bilinear(img, outside)).all()
    # Half a pixel past the border centres: the edge pixel is repeated.
    np.testing.assert_allclose(
        sample_bilinear(img, np.array([[-0.4, 7.0], [59.4, 0.0]])), [img[7, 0], img[0, 59]]
    )
    colour = rng.integers(0, 255, (40, 60, 3)).astype(np.uint8)
    ref3 = np.stack(
        [map_coordinates(colour[..., k].astype(float), [uv[:, 1], uv[:, 0]], order=1) for k in range(3)], 1
    )
    np.testing.assert_allclose(sample_bilinear(colour, uv), ref3, atol=1e-9)
    img[10, 10] = np.nan
    assert np.isnan(sample_bilinear(img, np.array([[10.5, 10.5]])))[0]
    assert np.isfinite(sample_bilinear(img, np.array([[11.0, 10.0]])))[0]


def test_visible_mask_zbuffer_two_layers():
    cam = CameraModel(160, 120, 200.0, 200.0, 79.5, 59.5, (-0.1, 0.01, 0.0, 0.0, 0.0), "cam")
    # Far layer: a dense grid at z = 1 m; near layer: a square patch at z = 0.5 m.
    g = np.linspace(-0.35, 0.35, 400)
    x, y = np.meshgrid(g, g)
    far = np.stack([x.ravel(), y.ravel(), np.ones(x.size)], 1)
    h = np.linspace(-0.05, 0.05, 120)
    x, y = np.meshgrid(h, h)
    near = np.stack([x.ravel(), y.ravel(), np.full(x.size, 0.5)], 1)
    pts = np.concatenate([far, near])
    vis = visible_mask_zbuffer(pts, cam, 0.003)
    behind = (np.abs(far[:, 0]) < 0.1 - 0.004) & (np.abs(far[:, 1]) < 0.1 - 0.004)  # the patch's shadow
    # The footprint (radius 1 px + rounding) erodes the visible area by up to 2 px (10 mm) around the patch.
    clear = (np.abs(far[:, 0]) > 0.1 + 0.011) | (np.abs(far[:, 1]) > 0.1 + 0.011)
    uv = cv_project(far, Transform.identity("cam", "cam"), cam)
    ins = inside(uv, cam, 1e-6)
    assert behind.sum() > 1000 and not vis[: len(far)][behind].any()
    assert vis[: len(far)][clear & ins].all()
    assert not vis[: len(far)][~inside(uv, cam, -1e-6)].any()
    assert vis[len(far) :].all()


# ---------------------------------------------------------------- bad input


def test_bad_input_raises_clear_errors(plane_case):
    rig, frame, _ = plane_case
    small = dataclasses.replace(frame, thermal_c=frame.thermal_c[:100])
    with pytest.raises(ValueError, match="thermal_c"):
        fuse_frame(small, rig)
    with pytest.raises(ValueError, match="rgb"):
        fuse_frame(dataclasses.replace(frame, rgb=frame.rgb[:, :50]), rig)
    with pytest.raises(ValueError, match="region must be a PixelBox or a"):
        fuse_frame(frame, rig, region=np.ones((3, 3), bool))
    with pytest.raises(ValueError, match="region must be a PixelBox or a"):
        fuse_frame(frame, rig, region=(0, 10, 0, 10))  # a plain tuple is not a box
    with pytest.raises(ValueError, match="region box"):
        fuse_frame(frame, rig, region=PixelBox(0, 10, 5, 5000))
    with pytest.raises(ValueError, match="depth_tolerance_abs_m"):
        FusionConfig(depth_tolerance_abs_m=-1.0)
    empty = fuse_frame(frame, rig, region=np.zeros(frame.depth_m.shape, bool))
    assert len(empty) == 0


def test_fuser_splat_radius_follows_resolution():
    small = Fuser(default_rig(depth_scale=0.25, rgb_scale=0.25))
    full = Fuser(default_rig())
    # 0.25 scale: 1.7 thermal px between depth points -> radius 1; full resolution 0.43 px -> radius 1 (minimum).
    assert small.splat_radius_px("thermal") == 1 and full.splat_radius_px("thermal") == 1
    tiny = Fuser(default_rig(depth_scale=0.1, rgb_scale=0.1))
    assert tiny.splat_radius_px("thermal") == 3


def test_fuser_reuses_its_zbuffers_without_stale_occluders(occlusion_case):
    rig, frame = occlusion_case
    plain = make_frame(rig, [BACKGROUND], [background_t], [rgb_field])
    fuser = Fuser(rig)
    fuser.fuse(frame)  # the plate fills the z-buffers ...
    again = fuser.fuse(plain)  # ... and must be gone from them in the next frame
    fresh = Fuser(rig).fuse(plain)
    np.testing.assert_array_equal(again.thermal_valid, fresh.thermal_valid)
    np.testing.assert_array_equal(again.rgb_valid, fresh.rgb_valid)
    np.testing.assert_array_equal(again.rgb, fresh.rgb)
    np.testing.assert_allclose(again.temperature_c, fresh.temperature_c, equal_nan=True)
    uv = cv_project(again.xyz, rig.T_thermal_sensor, rig.thermal_camera)
    assert again.thermal_valid[inside(uv, rig.thermal_camera, 1e-6)].all()
    # All cores (numba's default) give the same cloud as the default single thread.
    multi = Fuser(rig, FusionConfig(num_threads=None)).fuse(plain)
    np.testing.assert_array_equal(multi.thermal_valid, fresh.thermal_valid)
    np.testing.assert_array_equal(multi.temperature_c, fresh.temperature_c)
    np.testing.assert_array_equal(multi.rgb, fresh.rgb)


def test_dead_thermal_pixels_give_no_temperature(plane_case):
    rig, frame, _ = plane_case
    thermal = frame.thermal_c.copy()
    thermal[100:106, 150:156] = np.nan
    cloud = fuse_frame(dataclasses.replace(frame, thermal_c=thermal), rig)
    uv = cv_project(cloud.xyz, rig.T_thermal_sensor, rig.thermal_camera)
    on_dead = (uv[:, 0] > 149.5) & (uv[:, 0] < 155.5) & (uv[:, 1] > 99.5) & (uv[:, 1] < 105.5)
    assert on_dead.sum() > 6
    assert not cloud.thermal_valid[on_dead].any() and np.isnan(cloud.temperature_c[on_dead]).all()
    away = inside(uv, rig.thermal_camera, 1.0) & (
        (np.abs(uv[:, 0] - 152.5) > 4.5) | (np.abs(uv[:, 1] - 102.5) > 4.5)
    )
    assert cloud.thermal_valid[away].all()
