"""Saddle-point corner refinement against analytic corners and the renderer's true projections."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from thermoteach_app.core.calibration.detect import DetectionConfig, detect_rgb, detect_thermal
from thermoteach_app.core.calibration.subpixel import SaddleConfig, refine_saddle


def _analytic_board(cols=7, rows=5, square=14.0, angle_deg=12.0, origin=(40.3, 37.7), blur=0.8, ss=8):
    """Grey image (H, W) of a rotated chessboard with exactly known inner corners (N, 2) px.

    Each pixel is the mean over ``ss x ss`` sub-samples around its centre (pixel centres at
    integer coordinates, as in OpenCV), then blurred by a Gaussian of ``blur`` px.
    """
    h, w = 150, 180
    a = np.deg2rad(angle_deg)
    e1, e2 = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    off = (np.arange(ss) + 0.5) / ss - 0.5
    v, u = np.mgrid[0:h, 0:w].astype(float)
    acc = np.zeros((h, w))
    for dv in off:
        for du in off:
            p = np.stack([u + du - origin[0], v + dv - origin[1]], axis=-1)
            bx, by = p @ e1 / square, p @ e2 / square
            inside = (bx > -1) & (bx < cols) & (by > -1) & (by < rows)
            dark = (np.floor(bx) + np.floor(by)) % 2 == 0
            acc += np.where(inside, np.where(dark, 40.0, 200.0), 200.0)
    img = gaussian_filter(acc / ss**2, blur)
    i, j = np.meshgrid(np.arange(cols), np.arange(rows))
    corners = np.asarray(origin) + square * (i.ravel()[:, None] * e1 + j.ravel()[:, None] * e2)
    return img, corners


def test_analytic_corners_are_recovered_from_a_pixel_away():
    img, truth = _analytic_board()
    start = truth + np.random.default_rng(0).uniform(-0.7, 0.7, truth.shape)
    out = refine_saddle(img, start, 7, 5)
    err = np.linalg.norm(out - truth, axis=1)
    assert err.max() < 0.02, err.max()
    # Noise of 2 grey values (contrast 160) keeps the corners within a few hundredths of a pixel.
    noisy = img + np.random.default_rng(1).normal(0.0, 2.0, img.shape)
    err = np.linalg.norm(refine_saddle(noisy, start, 7, 5) - truth, axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.03


def test_flat_field_removes_the_pull_of_a_brightness_gradient():
    """A panel light falling off by 20 % towards the sides moved the plain fit by up to 0.07 px."""
    img, truth = _analytic_board()
    u = np.arange(img.shape[1], dtype=float)[None, :]
    lit = img * (1.0 - 0.2 * ((u - 90.0) / 90.0) ** 2)
    err = np.linalg.norm(refine_saddle(lit, truth, 7, 5) - truth, axis=1)
    assert err.max() < 0.02, err.max()
    plain = np.linalg.norm(refine_saddle(lit, truth, 7, 5, SaddleConfig(flat_field=False)) - truth, axis=1)
    assert plain.max() > 3 * err.max()  # the gradient is strong enough to matter


def test_corners_near_the_border_or_without_a_saddle_keep_their_value():
    img, truth = _analytic_board()
    flat = np.full_like(img, 100.0)
    np.testing.assert_array_equal(refine_saddle(flat, truth, 7, 5), truth)
    shifted = truth - truth[0] + [1.0, 1.0]  # first corner at the image corner: window outside
    assert np.array_equal(refine_saddle(img, shifted, 7, 5)[0], shifted[0])
    with pytest.raises(ValueError, match="corners for a 7x5 board"):
        refine_saddle(img, truth[:-1], 7, 5)
    with pytest.raises(ValueError, match="refine"):
        DetectionConfig(refine="cornersubpix")


def _scale(err, truth):
    """Scale of the error field about the board's centroid (dimensionless)."""
    a = truth - truth.mean(axis=0)
    return float(np.sum(err * a) / np.sum(a * a))


def test_rendered_views_have_no_scale_bias(small_rig, board, few_views):
    """The corners that set the focal length and distance: no scale error, small RMS, vs the truth."""
    obj = board.object_points()
    cams = [
        ("sensor", small_rig.depth_camera, None, detect_rgb),
        ("thermal", small_rig.thermal_camera, small_rig.T_thermal_sensor, detect_thermal),
    ]
    for name, cam, t_cs, detect in cams:
        for v in few_views:
            pose = v.T_sensor_board if t_cs is None else t_cs @ v.T_sensor_board
            truth, _ = cam.project(pose.apply(obj))
            img = v.intensity if name == "sensor" else v.thermal_c
            det = detect(img, board)
            assert det.found and det.method.endswith("+saddle")
            err = det.corners - truth
            assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.05, name  # SB alone: up to 0.10
            assert abs(_scale(err, truth)) < 2.5e-4, (name, _scale(err, truth))  # SB alone: 2.9e-4
