import numpy as np
import pytest
from estimator_scenes import R_F, Z0, finger_points, plane_points, visible

from thermoteach_app.core.estimator.anchors import find_anchor


def test_ring_centroid_is_the_touch_point():
    touch = (0.0123, -0.0071)
    obj = visible(plane_points(0.05, 0.0005, jitter_m=0.0001, seed=3), touch)
    hand = finger_points(touch)
    a = find_anchor(obj, hand)
    assert a is not None
    assert np.linalg.norm(a.position - [touch[0], touch[1], Z0]) < 1e-3
    # ring = annulus r in [R_F + d1, R_F + d2): its area over the point density
    expected = np.pi * ((R_F + 0.010) ** 2 - (R_F + 0.003) ** 2) / 0.0005**2
    assert a.ring_size == pytest.approx(expected, rel=0.05)
    assert a.touch_distance_m < 0.001


def test_occlusion_shadow_biases_the_anchor_by_the_half_annulus_centroid():
    # the finger hides the far side (y > 0) of the ring: the centroid is that of a half annulus
    obj = visible(plane_points(0.05, 0.0004), (0.0, 0.0))
    obj = obj[(obj[:, 1] <= 0) | (np.hypot(obj[:, 0], obj[:, 1]) > R_F + 0.012)]
    a = find_anchor(obj, finger_points((0.0, 0.0)))
    r1, r2 = R_F + 0.003, R_F + 0.010
    expected_y = -4 * (r2**3 - r1**3) / (3 * np.pi * (r2**2 - r1**2))
    assert a is not None
    assert a.position[0] == pytest.approx(0.0, abs=2e-4)
    assert a.position[1] == pytest.approx(expected_y, abs=3e-4)


def test_hovering_finger_gives_no_anchor():
    obj = plane_points(0.05, 0.0005)
    hand = finger_points((0.0, 0.0), gap_m=0.008)
    assert find_anchor(obj, hand) is None
    # the same finger within the touch threshold is a contact
    assert find_anchor(visible(obj, (0.0, 0.0)), finger_points((0.0, 0.0), gap_m=0.002)) is not None


def test_no_hand_no_object_or_no_ring():
    obj = plane_points(0.02, 0.0005)
    assert find_anchor(obj, np.empty((0, 3))) is None
    assert find_anchor(np.empty((0, 3)), finger_points((0, 0))) is None
    # a finger touching but with only a couple of object points around it: no ring
    few = np.array([[R_F + 0.004, 0.0, Z0], [-(R_F + 0.004), 0.0, Z0]])
    hand = np.r_[finger_points((0.0, 0.0)), [[R_F + 0.004, 0.0, Z0 - 0.001]]]
    assert find_anchor(few, hand, min_ring_points=10) is None


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="object_points"):
        find_anchor(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="hand_points has non-finite"):
        find_anchor(np.zeros((3, 3)), np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="ring_inner_m"):
        find_anchor(np.zeros((3, 3)), np.zeros((3, 3)), ring_inner_m=0.02, ring_outer_m=0.01)


def test_search_near_the_last_anchor_gives_the_same_anchor():
    touch = (0.004, 0.002)
    obj = visible(plane_points(0.05, 0.0005, jitter_m=0.0001, seed=5), touch)
    hand = finger_points(touch)
    full = find_anchor(obj, hand)
    near = find_anchor(obj, hand, near=np.array([0.0, 0.0, Z0]), near_radius_m=0.04)
    assert np.allclose(full.position, near.position) and full.ring_size == near.ring_size
    # searching far from the finger finds nothing (the caller then searches the whole cloud)
    assert find_anchor(obj, hand, near=np.array([0.1, 0.1, Z0]), near_radius_m=0.02) is None


def test_a_second_small_ring_does_not_move_the_anchor():
    # a knuckle hovering 4 mm over the plate 40 mm away makes a small ring of its own
    touch = (0.0, 0.0)
    obj = visible(plane_points(0.06, 0.0005), touch)
    knuckle = finger_points((0.04, 0.0), radius_m=0.002, gap_m=0.004, length_m=0.01)
    a = find_anchor(obj, np.r_[finger_points(touch), knuckle])
    assert np.linalg.norm(a.position[:2] - touch) < 5e-4
