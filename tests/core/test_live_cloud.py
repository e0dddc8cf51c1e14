"""The live preview's cloud: thinning, labels against the simulator's truth, the Laplacian against a closed form."""

import numpy as np
import pytest

from thermoteach_app.core.estimator.candidates import median_spacing
from thermoteach_app.core.frames import FusedCloud, Label
from thermoteach_app.core.fusion import fuse_frame
from thermoteach_app.core.live_cloud import LiveCloud, cloud_snapshot, thin_indices
from thermoteach_app.core.live_estimate import LiveEstimate
from thermoteach_app.core.segmentation import segment
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

CFG = SimulationConfig(length_m=0.06, depth_scale=0.35, rgb_scale=0.25, hover_s=0.3, tail_s=0.5, seed=43)


@pytest.fixture(scope="module")
def take():
    cell = SimulatedCell(CFG)
    frames = []
    while (f := cell.read()) is not None:
        frames.append((f, cell.truth()))
    return cell.rig, frames


def test_thinning_keeps_the_hand_and_strides_the_rest():
    labels = np.full(10_000, int(Label.OBJECT), dtype=np.int8)
    labels[2000:2500] = int(Label.HAND)
    labels[7000:] = int(Label.BACKGROUND)
    keep = thin_indices(labels, 1000)
    assert len(keep) <= 1000 and np.all(np.diff(keep) > 0)
    assert np.array_equal(keep[labels[keep] == int(Label.HAND)], np.arange(2000, 2500))
    # the 9500 others, every 19th (ceil(9500 / 500)): 500 of them
    assert np.sum(labels[keep] != int(Label.HAND)) == 500
    assert np.array_equal(thin_indices(labels[:800], 1000), np.arange(800))
    assert len(thin_indices(np.full(5000, int(Label.HAND)), 1000)) == 1000
    with pytest.raises(ValueError, match="at least 1"):
        thin_indices(labels, 0)


def test_laplacian_of_a_paraboloid_trace_is_its_closed_form():
    # T = 22 + a (x^2 + y^2) on the plane z = 0.8 m: the surface Laplacian is 4a everywhere
    a = 500.0  # K/m^2
    g = np.arange(-0.05, 0.05, 0.001)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    xyz = np.c_[x, y, np.full(x.size, 0.8)]
    n = len(xyz)
    temp = (22.0 + a * (x**2 + y**2)).astype(np.float32)
    labels = np.full(n, int(Label.OBJECT), dtype=np.int8)
    labels[np.hypot(x, y) < 0.01] = int(Label.HAND)
    cloud = FusedCloud(
        xyz=xyz,
        rgb=np.zeros((n, 3), np.uint8),
        temperature_c=temp,
        rgb_valid=np.ones(n, bool),
        thermal_valid=np.ones(n, bool),
        pixel_index=np.arange(n),
    )
    snap = cloud_snapshot(7, cloud, labels, max_points=4000, laplacian=True)
    assert len(snap) <= 4000 and snap.n_fused == n and snap.frame_index == 7
    # thinned 10000 -> 4000: the spacing grows by ~sqrt(2.5) and the radius with it
    assert median_spacing(snap.xyz_sensor_m[snap.labels == int(Label.OBJECT)].astype(float)) > 0.0012
    lap = snap.laplacian_k_per_m2
    obj = snap.labels == int(Label.OBJECT)
    assert np.all(np.isnan(lap[~obj]))
    inner = obj & (np.abs(snap.xyz_sensor_m[:, :2]).max(axis=1) < 0.04)
    assert np.isfinite(lap[inner]).mean() > 0.95
    np.testing.assert_allclose(lap[inner][np.isfinite(lap[inner])], 4 * a, rtol=2e-3)
    assert "laplacian" in snap.stage_s
    assert cloud_snapshot(7, cloud, labels, max_points=4000).laplacian_k_per_m2 is None


def test_live_cloud_labels_follow_the_simulators_truth(take):
    rig, frames = take
    live = LiveCloud(rig, segmentation="truth", max_points=20_000)
    f, t = frames[len(frames) // 2]
    live.submit(*frames[0])
    live.submit(f, t)
    snap = live.process_pending()
    assert snap is not None and snap.frame_index == f.index
    assert (live.frames_done, live.frames_skipped) == (1, 1)
    assert live.process_pending() is None
    # the reference: the same frame fused and labelled directly, every hand point kept
    cloud = fuse_frame(f, rig)
    labels = segment(cloud, "truth", truth_pixel_labels=t.labels)
    n_hand = int(np.sum(labels == int(Label.HAND)))
    assert n_hand > 100 and np.sum(snap.labels == int(Label.HAND)) == n_hand
    assert len(snap) <= 20_000 and snap.n_fused == len(cloud)
    np.testing.assert_allclose(
        np.sort(snap.xyz_sensor_m[snap.labels == int(Label.HAND)], axis=0),
        np.sort(cloud.xyz[labels == int(Label.HAND)], axis=0).astype(np.float32),
    )
    assert set(snap.stage_s) == {"fusion", "segmentation"}


def test_the_live_estimate_hands_its_fused_frames_to_the_live_cloud(take):
    rig, frames = take
    cloud_view = LiveCloud(rig, segmentation="truth", max_points=5000)
    est = LiveEstimate(rig, segmentation="truth")
    est.on_fused = cloud_view.submit_fused
    f, t = frames[3]
    est.submit(f, t)
    est.process_pending()
    snap = cloud_view.process_pending()
    assert snap is not None and snap.frame_index == f.index and len(snap) <= 5000
    assert set(snap.stage_s) == {"fusion", "segmentation", "estimator"}
    with pytest.raises(ValueError, match="segmentation"):
        LiveCloud(rig, segmentation="magic")


def test_the_live_cloud_with_the_network_labels_the_hand_as_the_truth(take):
    pytest.importorskip("torch")
    rig, frames = take
    live = LiveCloud(rig, segmentation="network", max_points=10**7)
    tracker = live._segmenter
    # frames in order through the touch: the first a whole-cloud pass, then the tracked ones
    for f, t in frames[len(frames) // 2 - 3 : len(frames) // 2 + 1]:
        live.submit(f, t)
        snap = live.process_pending()
        cloud = fuse_frame(f, rig)
        want = segment(cloud, "truth", truth_pixel_labels=t.labels) == int(Label.HAND)
        got = snap.labels == int(Label.HAND)
        assert snap.n_fused == len(cloud) and len(snap) == len(cloud)
        assert np.sum(got & want) / np.sum(got | want) > 0.9
    assert tracker.full_passes == 1 and tracker.tracked_passes == 3
