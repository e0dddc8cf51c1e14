import numpy as np
import pytest
from estimator_scenes import R_F, plane_points, visible

from thermoteach_app.core.estimator.candidates import (
    candidate_mask,
    median_spacing,
    sphere_indices,
    tolerance_for,
)

R = 0.018


def _frame(finger_xy, seed):
    return visible(plane_points(0.05, 0.0005, jitter_m=0.0001, seed=seed), finger_xy)


def test_sphere_indices_match_brute_force():
    p = np.random.default_rng(1).uniform(-0.05, 0.05, (5000, 3))
    c = np.array([0.01, -0.02, 0.0])
    idx = sphere_indices(p, c, 0.02)
    assert np.array_equal(idx, np.flatnonzero(np.linalg.norm(p - c, axis=1) <= 0.02))


def test_candidates_are_the_area_uncovered_between_the_frames():
    aj, ai = np.array([0.0, 0.0, 1.0]), np.array([0.012, 0.0, 1.0])
    prev, cur = _frame(aj[:2], 1), _frame(ai[:2], 2)
    prev_n = prev[sphere_indices(prev, aj, R)]
    cur_n = cur[sphere_indices(cur, aj, R + 0.005)]
    r_c = 0.001
    mask = candidate_mask(cur_n, prev_n, aj, radius_m=R, tolerance_m=r_c)
    dj = np.hypot(cur_n[:, 0] - aj[0], cur_n[:, 1] - aj[1])
    di = np.hypot(cur_n[:, 0] - ai[0], cur_n[:, 1] - ai[1])
    # every candidate lies in the hole under the finger at j (grown by the jitter)
    assert mask.any()
    assert np.all(dj[mask] < R_F + 0.0003)
    # every point well inside that hole and visible now is a candidate
    inner = dj < R_F - r_c - 0.0003
    assert np.all(mask[inner])
    # the sphere of j ends: points of N(i) beyond it are not candidates
    assert not np.any(mask & (dj > R - r_c))
    # nothing under the current finger exists, so the region is hole_j minus hole_i
    assert np.all(di[mask] > R_F)


def test_unchanged_scene_has_no_candidates():
    aj = np.array([0.0, 0.0, 1.0])
    prev, cur = _frame((0.0, 0.0), 1), _frame((0.0, 0.0), 2)
    r_c = tolerance_for(prev, 0.001, 1.75)
    mask = candidate_mask(
        cur[sphere_indices(cur, aj, R)], prev[sphere_indices(prev, aj, R)], aj, radius_m=R, tolerance_m=r_c
    )
    assert not mask.any()


def test_tolerance_follows_the_point_spacing():
    coarse = plane_points(0.03, 0.002)
    assert median_spacing(coarse) == pytest.approx(0.002, rel=1e-6)
    assert tolerance_for(coarse, 0.001, 1.75) == pytest.approx(0.0035, rel=1e-6)
    assert tolerance_for(plane_points(0.03, 0.0003), 0.001, 1.75) == pytest.approx(0.001)
    assert tolerance_for(np.zeros((1, 3)), 0.001, 1.75) == 0.001


def test_bad_tolerance():
    with pytest.raises(ValueError, match="tolerance_m"):
        candidate_mask(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(3), radius_m=0.01, tolerance_m=0.02)


def test_voxel_subsample_keeps_one_point_per_cube():
    from thermoteach_app.core.estimator.candidates import voxel_subsample

    dense = plane_points(0.01, 0.00025, z=0.0)
    idx = voxel_subsample(dense, 0.001)
    assert np.all(np.diff(idx) > 0)
    kept = dense[idx]
    keys = np.floor((kept - dense.min(axis=0)) / 0.001).astype(int)
    assert len(np.unique(keys, axis=0)) == len(kept)  # one per cube
    assert len(kept) == pytest.approx((0.02 / 0.001 + 1) ** 2, rel=0.1)
    assert np.array_equal(idx, voxel_subsample(dense, 0.001))  # deterministic
