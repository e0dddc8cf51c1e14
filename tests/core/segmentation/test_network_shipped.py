"""The shipped network weights: size, metadata, and segmentation of a new scene against simulator truth."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from thermoteach_app.core.frames import Label  # noqa: E402
from thermoteach_app.core.segmentation import segment, truth_labels  # noqa: E402
from thermoteach_app.core.segmentation.network import SHIPPED_WEIGHTS, read_weights  # noqa: E402


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield


def test_shipped_weights_are_small_and_documented():
    assert SHIPPED_WEIGHTS.is_file(), "resources/models/segmenter_xyzrgbt.pt is not shipped"
    assert SHIPPED_WEIGHTS.stat().st_size <= 5 * 1024 * 1024
    _, m = read_weights(SHIPPED_WEIGHTS)
    for key in (
        "features",
        "normalisation",
        "class_names",
        "training_command",
        "validation",
        "software_version",
    ):
        assert key in m


@pytest.fixture(scope="module")
def new_scene_iou():
    """Per-class IoU of the shipped weights on one frame of a seed never used in training
    (>= 1e6: training and validation draw below), quarter resolution, against simulator truth."""
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    torch.set_num_threads(1)
    cell = SimulatedCell(
        SimulationConfig(seed=1_000_012, depth_scale=0.25, rgb_scale=0.25, length_m=0.06, tail_s=0.5)
    )
    frame, truth = cell.render_with_truth(cell.n_frames // 2)
    cloud = fuse_frame(frame, cell.rig)
    want = truth_labels(cloud, truth.labels)
    got = segment(cloud, "network")
    assert got.shape == want.shape and got.dtype == np.int8
    iou = {}
    for c in (Label.BACKGROUND, Label.OBJECT, Label.HAND):
        p, t = got == int(c), want == int(c)
        iou[c.name] = float(np.sum(p & t) / np.sum(p | t))
    return iou


def test_shipped_weights_segment_a_new_scene(new_scene_iou):
    """What the shipped weights reach today (measured 0.993 / 0.938 / 1.000): a regression guard."""
    iou = new_scene_iou
    assert iou["BACKGROUND"] >= 0.98 and iou["OBJECT"] >= 0.90 and iou["HAND"] >= 0.97, iou


def test_shipped_weights_reach_the_issue_target(new_scene_iou):
    """Issue 12: at least 0.90 IoU per class on a freshly simulated frame with a new seed."""
    assert min(new_scene_iou.values()) >= 0.90, new_scene_iou
