import numpy as np
import pytest

from thermoteach_app.core.frames import FusedCloud, Label
from thermoteach_app.core.segmentation import (
    ClassicalSegmenter,
    segment,
    skin_colour_mask,
    truth_labels,
)

H, W, F = 120, 160, 1000.0  # a small pinhole depth camera: 1 mm per pixel at 1 m
GREY = (205, 203, 191)  # ABS under the cell's light
SKIN = (124, 96, 78)  # the simulated finger's colour


def scene(finger=None, *, phantom=None, outlier=None, trace=None):
    """A plate z = 1 m seen by a camera at the origin; optional finger 20 mm in front of it.

    finger / phantom / trace: (row, col, radius_px) discs; the finger is raised, skin-coloured
    and 33 C; a phantom is skin-coloured and 33 C but lies in the plate (no depth change); a
    trace is 29 C on the plate. outlier: (row, col) of a single pixel 30 mm in front.
    """
    r, c = np.mgrid[0:H, 0:W]
    ray = np.stack([(c - W / 2) / F, (r - H / 2) / F, np.ones((H, W))], axis=-1)
    depth = np.ones((H, W))
    rgb = np.broadcast_to(np.array(GREY, np.uint8), (H, W, 3)).copy()
    temp = np.full((H, W), 22.0, np.float32)
    truth = np.full((H, W), int(Label.OBJECT), np.int8)

    def disc(spec):
        rr, cc, rad = spec
        return (r - rr) ** 2 + (c - cc) ** 2 <= rad**2

    if trace is not None:
        temp[disc(trace)] = 29.0
    if phantom is not None:
        m = disc(phantom)
        rgb[m] = SKIN
        temp[m] = 33.0
    if finger is not None:
        m = disc(finger)
        depth[m] = 0.98
        rgb[m] = SKIN
        temp[m] = 33.0
        truth[m] = int(Label.HAND)
    if outlier is not None:
        depth[outlier] = 0.97
    xyz = (ray * depth[..., None]).reshape(-1, 3)
    n = H * W
    cloud = FusedCloud(
        xyz=xyz,
        rgb=rgb.reshape(-1, 3),
        temperature_c=temp.reshape(-1),
        rgb_valid=np.ones(n, bool),
        thermal_valid=np.ones(n, bool),
        pixel_index=np.arange(n, dtype=np.int64),
    )
    return cloud, truth


def test_skin_colour_box():
    colours = np.array([SKIN, GREY, (101, 104, 109), (222, 171, 140), (20, 15, 12), (0, 0, 255)], np.uint8)
    assert skin_colour_mask(colours).tolist() == [True, False, False, True, False, False]


def test_truth_labels_follow_pixel_index():
    cloud, truth = scene(finger=(60, 80, 10))
    sub = cloud.subset(np.arange(0, H * W, 7))
    lab = truth_labels(sub, truth)
    assert np.array_equal(lab, truth.reshape(-1)[sub.pixel_index])
    assert np.array_equal(segment(sub, "truth", truth_pixel_labels=truth), lab)
    with pytest.raises(ValueError, match="outside"):
        truth_labels(cloud, truth[:10])
    with pytest.raises(ValueError, match="ground-truth labels"):
        segment(cloud, "truth")
    with pytest.raises(ValueError, match="unknown segmentation"):
        segment(cloud, "magic")


def test_classical_finds_the_raised_finger_once_the_plate_is_known():
    seg = ClassicalSegmenter()
    empty, _ = scene(trace=(60, 40, 12))
    assert not np.any(seg(empty) == Label.HAND)  # a warm trace on the plate is object
    cloud, truth = scene(finger=(60, 80, 10), trace=(60, 40, 12))
    lab = seg(cloud)
    hand = truth == Label.HAND
    assert np.array_equal(lab.reshape(H, W) == Label.HAND, hand)


def test_phantoms_and_outliers_are_not_hands():
    seg = ClassicalSegmenter()
    seg(scene()[0])
    # a skin-coloured warm patch lying in the plate, and a single depth outlier
    cloud, _ = scene(phantom=(30, 30, 6), outlier=(100, 140))
    assert not np.any(seg(cloud) == Label.HAND)


def two_part_hand(frame):
    """A finger that covers the same pixels from the first frame on, and from frame 1 a palm
    (another disc, 20 mm in front of the plate it hid, not linked to the finger)."""
    finger, truth = scene(finger=(60, 80, 10), trace=(60, 40, 12))
    if frame == 0:
        return finger, truth
    both, palm_truth = scene(finger=(60, 120, 12))
    xyz, rgb = finger.xyz.copy(), finger.rgb.copy()
    m = palm_truth.reshape(-1) == Label.HAND
    xyz[m], rgb[m] = both.xyz[m], both.rgb[m]
    temp = finger.temperature_c.copy()
    temp[m] = 33.0
    cloud = FusedCloud(xyz, rgb, temp, finger.rgb_valid, finger.thermal_valid, finger.pixel_index)
    return cloud, np.where(palm_truth == Label.HAND, palm_truth, truth)


def test_a_finger_whose_pixels_never_showed_the_plate_is_found_by_the_plate_around_it():
    # the finger's pixels have the finger itself as their background (the farthest range seen),
    # nothing is in front of it; the palm is in front of the plate it hid. Once the palm is
    # seen, the plate around the finger shows it 20 mm in front of the surface
    seg = ClassicalSegmenter()
    cloud, truth = two_part_hand(0)
    assert not np.any(seg(cloud) == Label.HAND)  # the first frame: no background, no hand
    for k in (1, 2):
        cloud, truth = two_part_hand(k)
        lab = seg(cloud)
        finger = scene(finger=(60, 80, 10))[1].reshape(-1) == Label.HAND
        np.testing.assert_array_equal(seg.background.height(cloud)[finger], 0.0)
        assert np.array_equal(lab.reshape(H, W) == Label.HAND, truth == Label.HAND)
    # without the surface test (the segmentation before it) the finger was lost
    from thermoteach_app.core.segmentation.classical import _grow

    hand = finger.copy()
    assert not _grow(cloud.xyz, hand, hand, 0.003, np.zeros(H * W, bool))[0].any()


def test_a_phantom_from_the_first_frame_stays_object():
    # skin-coloured and warm in the plate from the first frame on: it stands out of nothing
    seg = ClassicalSegmenter()
    for _ in range(2):
        cloud, _ = scene(phantom=(30, 30, 6))
        assert not np.any(seg(cloud) == Label.HAND)


def test_a_finger_on_a_tilted_plate_stands_out_of_its_plane():
    # the plate tilted 30 degrees about x, a patch 12 mm in front of it along the plate's
    # normal: heights against the tilted plate, not against the sensor's image plane
    from thermoteach_app.core.segmentation.classical import surface_heights

    rng = np.random.default_rng(3)
    u, v = rng.uniform(-0.05, 0.05, (2, 4000))
    t = np.radians(30.0)
    normal = np.array([0.0, np.sin(t), -np.cos(t)])  # toward the sensor at the origin
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, np.cos(t), np.sin(t)])
    plate = np.array([0.0, 0.0, 1.0]) + u[:, None] * e1 + v[:, None] * e2
    patch = np.array([0.0, 0.0, 1.0]) + 0.004 * rng.standard_normal((60, 1)) * e1 + 0.012 * normal
    xyz = np.vstack([plate, patch])
    members = np.arange(len(plate), len(xyz))
    candidates = np.zeros(len(xyz), bool)
    candidates[members] = True
    np.testing.assert_allclose(surface_heights(xyz, members, candidates, 0.015), 0.012, atol=1e-9)
    # nothing around: no surface
    assert surface_heights(patch, np.arange(60), np.ones(60, bool), 0.015) is None


def test_a_finger_in_pieces_is_grouped_before_the_surface_test():
    # a sparse finger (points 4 mm apart: pieces of one point at the growth's 3 mm) whose
    # pixels never showed the plate, 5 to 20 mm in front of it; and a phantom patch in the plate
    from thermoteach_app.core.segmentation.classical import ClassicalSegmentationConfig, _standing_out

    g = np.arange(-0.06, 0.06, 0.002)
    px, py = (a.ravel() for a in np.meshgrid(g, g))
    plate = np.c_[px, py, np.full(px.size, 1.0)]
    s = np.arange(0.0, 0.04, 0.004)
    finger = np.c_[0.01 + 0 * s, s, 1.0 - 0.005 - 0.4 * s]  # rising 5 -> 20 mm toward the sensor
    phantom = np.c_[-0.03 + 0.004 * np.arange(12) % 0.012, -0.03 + 0.004 * (np.arange(12) // 3), np.ones(12)]
    xyz = np.vstack([plate, finger, phantom])
    pending = np.zeros(len(xyz), bool)
    pending[len(plate) :] = True
    hand = _standing_out(xyz, pending, pending, ClassicalSegmentationConfig())
    assert hand[len(plate) : len(plate) + len(finger)].all()
    assert not hand[: len(plate)].any() and not hand[len(plate) + len(finger) :].any()
