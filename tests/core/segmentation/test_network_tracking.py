"""The network on a stream (TrackingSegmenter): the fine pass around the last hand, checked against
the two-pass segmentation of every frame and the simulator's truth."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from thermoteach_app.core.frames import Label  # noqa: E402
from thermoteach_app.core.segmentation import truth_labels  # noqa: E402
from thermoteach_app.core.segmentation.network import TrackingSegmenter, shipped_model  # noqa: E402


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield


def _iou(a, b, c):
    p, t = a == int(c), b == int(c)
    return float(np.sum(p & t) / max(np.sum(p | t), 1))


@pytest.fixture(scope="module")
def stream():
    """Fused clouds and truth labels of a simulated take (a seed never used in training), quarter resolution."""
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    cell = SimulatedCell(
        SimulationConfig(seed=1_000_021, depth_scale=0.25, rgb_scale=0.25, length_m=0.06, tail_s=0.3)
    )
    out = []
    for i in range(0, cell.n_frames, 2):  # 5 Hz: the hand moves twice as far between frames
        frame, truth = cell.render_with_truth(i)
        cloud = fuse_frame(frame, cell.rig)
        out.append((cloud, truth_labels(cloud, truth.labels)))
    return out


def test_tracked_frames_match_the_full_passes_and_the_truth(stream):
    model = shipped_model()
    tracker = TrackingSegmenter(model, full_every=4)
    tracked = 0
    for cloud, want in stream:
        before = tracker.tracked_passes
        got = tracker(cloud)
        if tracker.tracked_passes == before:
            continue  # a full pass: the two-pass segmentation itself
        tracked += 1
        full = model.segment(cloud)
        # nearly the same labels as the whole-cloud two passes of the same frame (the coarse
        # pass's object/background edge itself moves by about 1 % of the points from frame to
        # frame), and as good against the truth: the hand to 0.01, the object to 0.04
        assert np.mean(got == full) > 0.98
        assert _iou(got, want, Label.HAND) > min(0.98, _iou(full, want, Label.HAND) - 0.01)
        assert _iou(got, want, Label.OBJECT) > _iou(full, want, Label.OBJECT) - 0.04
        assert _iou(got, want, Label.BACKGROUND) > _iou(full, want, Label.BACKGROUND) - 0.01
    assert tracked >= len(stream) // 2
    # a full pass at least every full_every frames, and one after each frame without a hand
    assert tracker.full_passes >= len(stream) / 4 - 1


def test_a_frame_without_a_hand_asks_for_a_full_pass(stream):
    tracker = TrackingSegmenter(shipped_model(), full_every=100)
    cloud, want = stream[len(stream) // 2]
    assert np.any(tracker(cloud) == int(Label.HAND)) and tracker.full_passes == 1
    tracker(cloud)
    assert (tracker.full_passes, tracker.tracked_passes) == (1, 1)
    # the same frame without its hand and what lies within 50 mm of it: the tracked pass finds
    # no hand, or a few stray points in a box without one, and the next pass is whole
    from scipy.spatial import cKDTree

    far, _ = cKDTree(cloud.xyz[want == int(Label.HAND)]).query(cloud.xyz, k=1)
    no_hand = cloud.subset(np.flatnonzero(far > 0.05))
    stray = int(np.sum(tracker(no_hand) == int(Label.HAND)))
    assert stray < 0.05 * np.sum(want == int(Label.HAND))
    assert tracker.tracked_passes == 2
    tracker(cloud)
    assert tracker.full_passes == 2
    with pytest.raises(ValueError, match="full_every"):
        TrackingSegmenter(shipped_model(), full_every=0)
    with pytest.raises(ValueError, match="edge_margin_m"):
        TrackingSegmenter(shipped_model(), edge_margin_m=0.05)


def test_a_hand_that_jumps_toward_the_box_faces_asks_for_a_full_pass(stream):
    tracker = TrackingSegmenter(shipped_model(), full_every=100)
    cloud, _ = stream[len(stream) // 2]
    tracker(cloud)
    # the next frame's cloud moved 35 mm along x: its hand lies within 15 mm of the box's face
    # (the box reaches 45 mm beyond the last hand), so the pass after it is a whole-cloud one
    shifted = cloud.subset(np.arange(len(cloud)))
    shifted.xyz = cloud.xyz + np.array([0.035, 0.0, 0.0])
    tracker(shifted)
    assert tracker.tracked_passes == 1
    tracker(shifted)
    assert tracker.full_passes == 2
