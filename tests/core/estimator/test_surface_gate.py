"""Object points off the surface, and heat away from the finger, do not move the contact point.

References: an analytic cylinder for the surface test; the analytic stroke of
``estimator_scenes`` (the trace's centre line is y = 0 on the plane z = Z0) for the pipeline.
"""

import numpy as np
import pytest
from estimator_scenes import Z0, stroke_frames

from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator
from thermoteach_app.core.estimator.surface_gate import (
    PixelDepths,
    depth_test,
    off_surface,
    reference_surface,
)


def run(frames, cfg, pixels=False):
    """Contact points of the frames; ``pixels``: pass each object point's depth pixel."""
    est = ContactEstimator(cfg)
    pts = []
    for f in frames:
        pts += est.step(*f, grid_pixels(f[2]) if pixels else None)
    return pts + est.finish()


def grid_pixels(points, half=0.07, spacing=0.0007):
    """The depth pixel of a point of the analytic scene: its cell of ``plane_points``'s grid.

    The scene's sensor looks along +z over a grid jittered by 0.15 spacings, so rounding gives
    the cell back; a point in front of the plane is seen by the cell under it.
    """
    n = int(round(2 * half / spacing)) + 1
    ij = np.clip(np.round((points[:, :2] + half) / spacing).astype(np.int64), 0, n - 1)
    return ij[:, 0] * n + ij[:, 1]


def cylinder_points(radius_m, n, rng, offset_m=0.0, noise_m=0.0):
    """Points on (or ``offset_m`` outside) a cylinder of axis y through (0, 0, Z0 + radius)."""
    ang = rng.uniform(-0.35, 0.35, n)  # within 18 mm of the top at R = 50 mm
    y = rng.uniform(-0.018, 0.018, n)
    r = radius_m + offset_m + rng.normal(0.0, noise_m, n) if noise_m else radius_m + offset_m
    return np.c_[r * np.sin(ang), y, Z0 + radius_m - r * np.cos(ang)]


def test_off_surface_on_an_analytic_cylinder():
    rng = np.random.default_rng(3)
    ref = cylinder_points(0.05, 800, rng, noise_m=2e-4)
    s = reference_surface(ref)
    assert s is not None
    on = cylinder_points(0.05, 300, rng, noise_m=2e-4)
    off = cylinder_points(0.05, 300, rng, offset_m=0.004)  # a finger 4 mm in front
    assert off_surface(on, s, 0.0015).mean() < 0.01
    assert off_surface(off, s, 0.0015).all()
    # without a surface, or with the gate off, every point is kept
    assert not off_surface(off, None, 0.0015).any()
    assert not off_surface(off, s, 0.0).any()
    assert reference_surface(ref[:5]) is None


def test_depth_test_along_the_pixels_rays():
    # a pinhole sensor at the origin: a pixel's points lie on one ray; the reference frame saw
    # the surface at range 1 m on pixels 0..99, the current frame sees some of them nearer
    rng = np.random.default_rng(4)
    rays = rng.normal(size=(100, 3)) * [0.1, 0.1, 0.0] + [0.0, 0.0, 1.0]
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    ref = PixelDepths.of(rays * 1.0, np.arange(100))
    now_range = np.r_[np.full(50, 1.0005), np.full(50, 0.995)]  # noise, then 5 mm in front
    pix = np.r_[np.arange(100), 100]  # pixel 100: not seen as object in the reference
    pts = np.r_[rays * now_range[:, None], [[0.0, 0.0, 0.9]]]
    front, tested = depth_test(pts, pix, ref, 0.0015)
    assert front.tolist() == [False] * 50 + [True] * 50 + [False]
    assert tested.tolist() == [True] * 100 + [False]
    assert not depth_test(pts, None, ref, 0.0015)[0].any()
    with pytest.raises(ValueError):
        PixelDepths.of(rays, np.arange(3))


def _with_finger_labelled_object(frames):
    """The frames with the fingertip labelled object (32 C) in every third frame.

    As the classical segmentation does where it loses the finger (its component cut from the
    hand's at a depth hole): the hand's points within 12 mm of the plane move from the hand to
    the object, standing in front of the surface.
    """
    out = []
    for i, t, obj, temp, hand in frames:
        tip = hand[:, 2] > Z0 - 0.012 if i % 3 == 2 else np.zeros(len(hand), dtype=bool)
        out.append((i, t, np.r_[obj, hand[tip]], np.r_[temp, np.full(int(tip.sum()), 32.0)], hand[~tip]))
    return out


@pytest.mark.parametrize("pixels", [True, False], ids=["depth pixels", "surface fit"])
def test_hand_points_labelled_object_do_not_draw_the_contact_point(pixels):
    frames = _with_finger_labelled_object(stroke_frames(n=24, noise_k=0.03))
    pts = run(frames, EstimatorConfig(), pixels)
    assert len(pts) >= 20
    lateral = np.abs(np.array([p.position[1] for p in pts]))
    # 1.5 mm without the gate (``surface_tolerance_m=0``), under 1 mm with it
    assert lateral.max() < 0.0012


def test_heat_beyond_the_contact_patch_leaves_the_anchor():
    # a faint trace (a light touch: 0.07 K at most, 0.03 K noise): the likelihood is mostly
    # noise, and Eq. 1's additive mixture lets it win where the prior is nil
    rng = np.random.default_rng(5)
    frames = [
        (i, t, obj, 22.0 + 0.01 * (temp - 22.0) + rng.normal(0.0, 0.03, len(temp)), hand)
        for i, t, obj, temp, hand in stroke_frames(n=24)
    ]
    cfg = EstimatorConfig()
    pts = run(frames, cfg, pixels=True)
    assert len(pts) >= 20
    lateral = np.abs(np.array([p.position[1] for p in pts]))
    # the fingertip anchor is over the true contact (y = 0): never beyond the contact patch
    assert lateral.max() <= cfg.heat_max_offset_m + 1e-9
