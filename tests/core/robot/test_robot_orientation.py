import numpy as np
import pytest
from robot_support import T_BASE_SENSOR, plan, stroke_sensor

from thermoteach_app.core.robot.orientation import estimate_normals, tool_rotations


def sphere_points(radius=0.1, n=20000, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    return radius * v / np.linalg.norm(v, axis=1, keepdims=True)


def test_normals_of_a_sphere_point_outward_toward_the_viewpoint():
    centre = np.array([0.0, 0.0, 1.0])
    pts = centre + sphere_points()
    # queries on the half of the sphere that faces the sensor at the origin
    dirs = np.array([[0, 0, -1.0], [0.3, 0.1, -1.0], [-0.4, 0.2, -0.9]])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    queries = centre + 0.1 * dirs
    n = estimate_normals(pts, queries, radius_m=0.015)
    # analytic normal of a sphere: radial, outward (here also toward the sensor)
    assert np.all(np.einsum("ij,ij->i", n, dirs) > np.cos(np.radians(2)))


def test_plane_normal_is_flipped_toward_the_viewpoint_and_sparse_gives_nan():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.05, 0.05, (3000, 2))
    pts = np.column_stack([xy, np.full(3000, 0.8)])
    n = estimate_normals(pts, [[0.0, 0.0, 0.8], [1.0, 1.0, 0.8]], radius_m=0.01, viewpoint=(0, 0, 0))
    np.testing.assert_allclose(n[0], [0, 0, -1], atol=1e-9)
    assert np.all(np.isnan(n[1]))


def test_tool_z_is_into_the_surface_and_x_follows_travel():
    t = np.linspace(0, np.pi, 50)
    pos = np.column_stack([np.cos(t), np.sin(t), np.zeros_like(t)]) * 0.1
    normals = np.tile([0.0, 0.0, 1.0], (50, 1))
    r = tool_rotations(normals, pos, "path")
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(r), 1.0)
    np.testing.assert_allclose(r[:, :, 2], -normals)
    tangent = np.column_stack([-np.sin(t), np.cos(t), np.zeros_like(t)])
    assert np.all(np.einsum("ij,ij->i", r[:, :, 0], tangent) > 0.999)


def test_fixed_roll_keeps_reference_heading_on_a_tilted_surface():
    nrm = np.array([[0.0, -np.sin(0.3), np.cos(0.3)]] * 5)
    pos = np.cumsum(np.tile([0.0, 0.01, 0.0], (5, 1)), axis=0)
    r = tool_rotations(nrm, pos, "fixed", reference_x=(1, 0, 0))
    np.testing.assert_allclose(r[:, :, 0], np.tile([1.0, 0, 0], (5, 1)), atol=1e-12)


def test_degenerate_travel_along_normal_carries_heading_over():
    pos = np.array([[0, 0, 0], [0.01, 0, 0], [0.01, 0, 0.0], [0.02, 0, 0]])
    pos[2] = pos[1]  # a repeated point: no travel direction there
    nrm = np.tile([0.0, 0.0, 1.0], (4, 1))
    r = tool_rotations(nrm, pos, "path")
    assert np.all(r[:, 0, 0] > 0.99)
    with pytest.raises(ValueError, match="roll mode"):
        tool_rotations(nrm, pos, "spin")


def test_roll_changes_smoothly_along_a_jittery_stroke():
    """Contact points with 1 mm estimator jitter: the tool's roll follows the stroke, not the noise."""
    p, n = stroke_sensor()
    base = T_BASE_SENSOR.apply(p)
    rng = np.random.default_rng(5)
    jitter = base + np.column_stack([rng.normal(0, 0.001, (len(p), 2)), np.zeros(len(p))])
    path = plan(T_BASE_SENSOR.inverse().apply(jitter), n)
    assert path.check().ok
    contact = path.kinds == 1
    x = path.rotations[contact][:, :, 0]
    roll = np.unwrap(np.arctan2(x[:, 1], x[:, 0]))
    # neighbouring waypoints turn the tool by at most the resampling's 0.05 rad
    assert np.abs(np.diff(roll)).max() <= 0.05 + 1e-6
    # and the roll's total variation stays close to that of the noise-free stroke's heading
    t = np.linspace(0, 1, 2001)
    heading = np.unwrap(np.arctan2(0.02 * 2 * np.pi * np.cos(2 * np.pi * t), 0.15 * np.ones_like(t)))
    true_tv = np.abs(np.diff(heading)).sum()
    assert np.abs(np.diff(roll)).sum() < 1.5 * true_tv
