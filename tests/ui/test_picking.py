"""Screen-space picking against a pinhole camera written out by hand (no display needed)."""

import numpy as np

from thermoteach_app.ui import picking


def pinhole_world_to_ndc(f_px, width, height, near=0.1, far=10.0):
    """An OpenGL projection of a camera at the origin looking down -z (x right, y up)."""
    sx, sy = 2 * f_px / width, 2 * f_px / height
    a, b = (far + near) / (near - far), 2 * far * near / (near - far)
    return np.array([[sx, 0, 0, 0], [0, sy, 0, 0], [0, 0, a, b], [0, 0, -1, 0]], dtype=float)


def test_surface_point_is_the_nearest_of_the_points_under_the_pointer():
    w, h, f = 640.0, 480.0, 500.0
    m = pinhole_world_to_ndc(f, w, h)
    # two points on the same ray through pixel (400, 300), 1 m and 2 m away; one beside it
    ray = np.array([(400 - w / 2) / f, -(300 - h / 2) / f, -1.0])
    pts = np.array([2.0 * ray, 1.0 * ray, 1.0 * ray + [0.05, 0.0, 0.0]])
    np.testing.assert_allclose(picking.project(pts[:2], m, w, h), [[400, 300], [400, 300]], atol=1e-9)
    assert picking.surface_point(pts, m, w, h, 400, 300) == 1  # the one in front
    assert picking.surface_point(pts, m, w, h, 403, 302) == 1  # within the radius
    # the third point is 25 px to the right of the pointer (0.05 m at 1 m, f = 500 px)
    assert picking.surface_point(pts, m, w, h, 425, 300) == 2
    assert picking.surface_point(pts, m, w, h, 100, 100) == -1
    assert picking.surface_point(np.empty((0, 3)), m, w, h, 400, 300) == -1
    # a point behind the camera is never picked
    assert picking.surface_point(-pts[:1], m, w, h, 400, 300) == -1


def test_on_a_slanted_surface_the_point_under_the_pointer_is_picked_not_the_nearest():
    w, h, f = 640.0, 480.0, 500.0
    m = pinhole_world_to_ndc(f, w, h)
    # a plane slanted 60 degrees, 1 m in front, sampled every 0.5 mm; a pointer at the centre
    s = np.arange(-0.02, 0.02, 0.0005)
    u, v = (a.ravel() for a in np.meshgrid(s, s))
    t = np.radians(60.0)
    pts = np.c_[u, v * np.cos(t), -1.0 + v * np.sin(t)]
    i = picking.surface_point(pts, m, w, h, 320, 240)
    xy = picking.project(pts, m, w, h)
    d_px = np.hypot(xy[:, 0] - 320, xy[:, 1] - 240)
    assert d_px[i] <= 1.0  # drawn at the pointer (to a pixel)
    # the point seen at the pointer is the plane's point on the central ray, (0, 0, -1), to
    # within a pixel's footprint on the slant (2 mm at 1 m, f = 500 px)
    np.testing.assert_allclose(pts[i], [0.0, 0.0, -1.0], atol=2e-3)
    # the nearest to the camera within the pick radius lies 6 px off, toward the camera
    ring = d_px <= picking.SURFACE_RADIUS_PX
    nearest = np.flatnonzero(ring)[np.argmax(pts[ring, 2])]
    assert d_px[nearest] > 5.0
