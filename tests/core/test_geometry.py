import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from thermoteach_app.core.geometry import CameraModel, Transform, look_at


@pytest.fixture
def cam():
    return CameraModel(640, 480, 600.0, 610.0, 322.5, 241.0, (-0.21, 0.09, 0.0012, -0.0008, -0.01), "rgb")


def test_projection_matches_opencv(cam):
    rng = np.random.default_rng(1)
    p = np.column_stack(
        [rng.uniform(-0.3, 0.3, 500), rng.uniform(-0.2, 0.2, 500), rng.uniform(0.5, 2.0, 500)]
    )
    uv, z = cam.project(p)
    ref, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), cam.K, cam.dist_array)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-9)
    np.testing.assert_allclose(z, p[:, 2])


def test_points_behind_camera_are_nan(cam):
    uv, _ = cam.project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]))
    assert np.all(np.isnan(uv[0])) and np.all(np.isfinite(uv[1]))


def test_backproject_inverts_project(cam):
    depth = np.full((cam.height, cam.width), 1.3)
    depth[0, 0] = np.nan
    pts = cam.backproject(depth)
    assert np.all(np.isnan(pts[0, 0]))
    uv, z = cam.project(pts.reshape(-1, 3)[1:])
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    np.testing.assert_allclose(uv, np.column_stack([u.ravel(), v.ravel()])[1:], atol=1e-6)
    np.testing.assert_allclose(z, 1.3)


def test_backproject_shape_error(cam):
    with pytest.raises(ValueError, match="depth image shape"):
        cam.backproject(np.ones((10, 10)))


def test_transform_compose_inverse_apply():
    r = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix()
    T_b_a = Transform.from_rt(r, [0.1, 0.2, 0.3], "a", "b")
    T_c_b = Transform.from_rotvec([0.0, 0.0, np.pi / 2], [1.0, 0.0, 0.0], "b", "c")
    T_c_a = T_c_b @ T_b_a
    p = np.array([[0.5, -0.2, 1.0]])
    np.testing.assert_allclose(T_c_a.apply(p), T_c_b.apply(T_b_a.apply(p)))
    np.testing.assert_allclose((T_b_a.inverse() @ T_b_a).matrix, np.eye(4), atol=1e-12)
    # independent reference: homogeneous matrix product
    ph = np.append(p[0], 1.0)
    np.testing.assert_allclose(T_c_a.apply(p)[0], (T_c_b.matrix @ T_b_a.matrix @ ph)[:3])
    with pytest.raises(ValueError, match="cannot compose"):
        T_b_a @ T_c_b


def test_transform_rejects_non_rigid():
    with pytest.raises(ValueError, match="not orthonormal"):
        Transform(np.diag([2.0, 1.0, 1.0, 1.0]), "a", "b")
    with pytest.raises(ValueError, match="non-finite"):
        Transform(np.full((4, 4), np.nan), "a", "b")


def test_look_at_points_z_at_target():
    T = look_at([0, -1, 1], [0, 0, 0], [0, 0, 1], "cam", "world")
    target_cam = T.inverse().apply([[0.0, 0.0, 0.0]])[0]
    np.testing.assert_allclose(target_cam[:2], 0, atol=1e-12)
    assert target_cam[2] == pytest.approx(np.sqrt(2))
    # image "down" (camera +y) points toward world -z
    assert T.apply_vectors([[0.0, 1.0, 0.0]])[0, 2] < 0


def test_camera_dict_round_trip(cam):
    assert CameraModel.from_dict(cam.to_dict()) == cam


def test_pca_normals_on_a_sphere_point_to_the_viewpoint():
    from thermoteach_app.core.geometry import pca_normals

    rng = np.random.default_rng(4)
    d = rng.normal(size=(80000, 3))  # about 200 points per 10 mm neighbourhood
    centre = np.array([0.0, 0.0, 1.0])
    sphere = centre + 0.1 * d / np.linalg.norm(d, axis=1, keepdims=True)
    # queries on the half facing the origin (the sensor): analytic normal = radial, outward
    q = sphere[sphere[:, 2] < 0.95][:50]
    n = pca_normals(sphere, q, 0.01)
    radial = (q - centre) / 0.1
    np.testing.assert_allclose(n, radial, atol=0.01)
    # too few neighbours gives NaN, never a guess
    assert np.all(np.isnan(pca_normals(sphere[:2], q[:1], 0.01)))
