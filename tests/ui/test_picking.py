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
