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


def test_first_frame_reports_no_hand_without_a_background():
    # the background is unknown in the first frame: no point is raised, nothing is a hand
    cloud, _ = scene(finger=(60, 80, 10))
    assert not np.any(ClassicalSegmenter()(cloud) == Label.HAND)
