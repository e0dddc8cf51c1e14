"""The coarse-to-fine hand/object search gives exactly what one k-d tree over all points gives."""

import numpy as np
import pytest
from estimator_scenes import Z0, finger_points, plane_points, visible
from scipy.spatial import cKDTree

from thermoteach_app.core.estimator import anchors
from thermoteach_app.core.estimator._select import bounds, near_candidates, nearest_distances
from thermoteach_app.core.estimator.candidates import voxel_subsample


def _plain_distances(obj, hand, reach):
    """Reference: every object point against a k-d tree of every hand point (no box, no grid)."""
    d, _ = cKDTree(hand).query(obj, k=1, distance_upper_bound=reach)
    idx = np.flatnonzero(np.isfinite(d))
    return idx, d[idx]


def _scenes():
    """(object points, hand points) of analytic scenes: touching, hovering, a knuckle, a tilted plate."""
    obj = plane_points(0.05, 0.0005, jitter_m=0.0001, seed=3)
    yield visible(obj, (0.0123, -0.0071)), finger_points((0.0123, -0.0071))
    yield obj, finger_points((0.0, 0.0), gap_m=0.008)  # hovering 8 mm: only part of the ring reach
    yield obj, finger_points((0.0, 0.0), gap_m=0.03)  # far away: nothing
    knuckle = finger_points((0.03, 0.0), radius_m=0.002, gap_m=0.004, length_m=0.01)
    yield visible(obj, (0.0, 0.0)), np.r_[finger_points((0.0, 0.0)), knuckle]
    # a plate tilted 30 degrees about x, a finger on it, and a far stray hand point
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    centre = np.array([0.0, 0.0, Z0])
    tilted_obj = (visible(obj, (0.002, 0.0)) - centre) @ rot.T + centre
    tilted_hand = (finger_points((0.002, 0.0)) - centre) @ rot.T + centre
    yield tilted_obj, np.r_[tilted_hand, [[0.4, -0.3, 0.2]]]


@pytest.mark.parametrize("reach", [0.010, 0.005, 0.0011])
def test_distances_equal_the_plain_search_on_analytic_scenes(reach):
    hits = 0
    for obj, hand in _scenes():
        idx, dist = anchors.hand_object_distances(obj, hand, reach)
        ref_idx, ref_dist = _plain_distances(obj, hand, reach)
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(dist, ref_dist)
        hits += len(idx)
    assert hits > 500  # the scenes do have points within reach


def test_near_candidates_never_drop_a_close_pair():
    rng = np.random.default_rng(11)
    reach = 0.004
    for trial in range(20):
        # clustered points, with pairs just under reach placed across cell boundaries
        a = rng.uniform(-0.02, 0.02, (300, 3)) * (1 + trial % 3)
        b = rng.uniform(-0.02, 0.02, (200, 3)) * (1 + trial % 3)
        u = rng.normal(size=(50, 3))
        b[:50] = a[:50] + u / np.linalg.norm(u, axis=1, keepdims=True) * reach * (1 - 1e-9)
        if trial % 5 == 0:
            b[-1] = [1.5, -2.0, 3.0]  # a far outlier widens the grid past its cell limit
        ai = np.flatnonzero(rng.random(len(a)) < 0.9)
        bi = np.flatnonzero(rng.random(len(b)) < 0.9)
        keep_a, keep_b = near_candidates(a, ai, b, bi, reach)
        d = np.linalg.norm(a[ai][:, None] - b[bi][None], axis=2)
        close_a, close_b = np.nonzero(d < reach)
        assert np.all(np.isin(ai[close_a], keep_a)) and np.all(np.isin(bi[close_b], keep_b))
        assert np.all(np.diff(keep_a) > 0) and np.all(np.isin(keep_a, ai)) and np.all(np.isin(keep_b, bi))
        # the grid does prune: most points of the spread-out sets are dropped
        if trial % 3 == 2 and trial % 5 != 0:
            assert len(keep_a) < 0.8 * len(ai)


def test_find_anchor_equals_the_plain_search(monkeypatch):
    fast = []
    for obj, hand in _scenes():
        fast.append(anchors.find_anchor(obj, hand))
    monkeypatch.setattr(anchors, "hand_object_distances", anchors.hand_object_distances_plain)
    monkeypatch.setattr(anchors, "largest_cluster", anchors.largest_cluster_plain)
    plain = [anchors.find_anchor(obj, hand) for obj, hand in _scenes()]
    assert sum(a is not None for a in plain) >= 3
    for f, p in zip(fast, plain, strict=True):
        assert (f is None) == (p is None)
        if p is not None:
            np.testing.assert_allclose(f.position, p.position, rtol=0, atol=1e-12)
            assert f.ring_size == p.ring_size
            assert f.touch_distance_m == p.touch_distance_m


@pytest.fixture(scope="module")
def simulated_frames():
    from thermoteach_app.core.estimator.source import split_cloud
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import segment
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    cfg = SimulationConfig(length_m=0.02, depth_scale=0.5, rgb_scale=0.25, hover_s=0.2, tail_s=0.3, seed=3)
    cell = SimulatedCell(cfg)
    frames = []
    while (frame := cell.read()) is not None:
        cloud = fuse_frame(frame, cell.rig)
        labels = segment(cloud, "truth", truth_pixel_labels=cell.truth().labels)
        obj, _, hand = split_cloud(cloud, labels)[:3]
        frames.append((obj, hand))
    return frames


def test_find_anchor_equals_the_plain_search_on_simulated_frames(simulated_frames, monkeypatch):
    fast = [anchors.find_anchor(obj, hand) for obj, hand in simulated_frames]
    for obj, hand in simulated_frames[::3]:
        idx, dist = anchors.hand_object_distances(obj, hand, 0.010)
        ref_idx, ref_dist = _plain_distances(obj, hand, 0.010)
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(dist, ref_dist)
    monkeypatch.setattr(anchors, "hand_object_distances", anchors.hand_object_distances_plain)
    monkeypatch.setattr(anchors, "largest_cluster", anchors.largest_cluster_plain)
    plain = [anchors.find_anchor(obj, hand) for obj, hand in simulated_frames]
    touching = sum(p is not None for p in plain)
    # the stroke has approach and lift-off frames without an anchor and touching frames with one
    assert 3 <= touching <= len(plain) - 3
    for f, p in zip(fast, plain, strict=True):
        assert (f is None) == (p is None)
        if p is not None:
            np.testing.assert_allclose(f.position, p.position, rtol=0, atol=1e-12)
            assert f.ring_size == p.ring_size


def test_nearest_distances_and_bounds_match_references():
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(2000, 3))
    q = rng.normal(size=(7, 3))
    np.testing.assert_allclose(nearest_distances(pts, q), cKDTree(pts).query(q)[0], rtol=1e-14)
    assert np.all(np.isinf(nearest_distances(np.empty((0, 3)), q)))
    idx = np.array([5, 17, 1999, 3])
    lo, hi = bounds(pts, idx)
    np.testing.assert_array_equal(lo, pts[idx].min(axis=0))
    np.testing.assert_array_equal(hi, pts[idx].max(axis=0))
    lo, hi = bounds(pts)
    np.testing.assert_array_equal(lo, pts.min(axis=0))
    with pytest.raises(ValueError, match="no points"):
        bounds(np.empty((0, 3)))


def test_voxel_subsample_equals_the_row_wise_unique():
    rng = np.random.default_rng(4)
    p = np.r_[plane_points(0.02, 0.0005, jitter_m=0.0002, seed=1), rng.uniform(-0.02, 0.02, (500, 3))]
    for voxel in (0.0007, 0.001, 0.003):
        keys = np.floor((p - p.min(axis=0)) / voxel).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        np.testing.assert_array_equal(voxel_subsample(p, voxel), np.sort(first))
    assert len(voxel_subsample(np.empty((0, 3)), 0.001)) == 0


def test_largest_cluster_equals_the_pair_graph():
    rng = np.random.default_rng(8)
    for trial in range(15):
        # blobs of different sizes, chains between some, isolated points, ties in size
        centres = rng.uniform(-0.03, 0.03, (4, 3))
        sizes = [40, 40, 25, 10] if trial % 3 == 0 else list(rng.integers(5, 80, 4))
        pts = np.concatenate([c + rng.normal(0, 0.002, (k, 3)) for c, k in zip(centres, sizes, strict=True)])
        pts = np.r_[pts, rng.uniform(-0.05, 0.05, (10, 3))]
        pts = pts[rng.permutation(len(pts))]
        for link in (0.001, 0.003, 0.006):
            np.testing.assert_array_equal(
                anchors.largest_cluster(pts, link), anchors.largest_cluster_plain(pts, link)
            )
    # no pair at all: every point alone, the first one wins as in the pair graph
    lone = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    np.testing.assert_array_equal(anchors.largest_cluster(lone, 0.1), [0])


def test_bad_reach_is_refused():
    p = np.zeros((3, 3))
    with pytest.raises(ValueError, match="reach_m"):
        near_candidates(p, np.arange(3), p, np.arange(3), 0.0)
    np.testing.assert_array_equal(anchors.largest_cluster(np.r_[p, [[1.0, 0, 0]]], 0.0), [0, 1, 2])
