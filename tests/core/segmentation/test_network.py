"""The RandLA-Net segmentation: shapes, gradients, overfitting, sampling, features, dispatch."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from thermoteach_app.core.frames import FusedCloud, Label  # noqa: E402
from thermoteach_app.core.segmentation import SEGMENTATION_METHODS, segment  # noqa: E402
from thermoteach_app.core.segmentation.network import (  # noqa: E402
    FEATURE_SETS,
    InferenceConfig,
    RandLANet,
    RandLANetConfig,
    SegmentationModel,
    point_features,
)
from thermoteach_app.core.segmentation.network.graph import build_pyramid, level_sizes, to_tensors  # noqa: E402
from thermoteach_app.core.segmentation.network.sampling import box_mask, voxel_sample  # noqa: E402

TINY = RandLANetConfig(in_features=7, widths=(8, 16), k=6, ratio=4, dropout=0.0)


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield


def toy_cloud(n=600, seed=0):
    """A 20 x 20 cm plate at z = 1 m (object), a table ring around it (background) and a warm,
    skin-coloured finger blob 2 cm in front of it (hand); returns the cloud and its labels."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.15, 0.15, (n, 2))
    z = np.ones(n)
    lab = np.where(np.all(np.abs(xy) < 0.1, axis=1), int(Label.OBJECT), int(Label.BACKGROUND))
    finger = np.sum((xy - [0.03, 0.02]) ** 2, axis=1) < 0.02**2
    z[finger] = 0.98
    lab[finger] = int(Label.HAND)
    rgb = np.where(
        lab[:, None] == int(Label.HAND),
        [200, 150, 120],
        np.where(lab[:, None] == 1, [210, 210, 200], [40, 42, 45]),
    )
    temp = np.where(lab == int(Label.HAND), 33.0, 22.0) + rng.normal(0, 0.05, n)
    cloud = FusedCloud(
        xyz=np.column_stack([xy, z]),
        rgb=rgb.astype(np.uint8),
        temperature_c=temp.astype(np.float32),
        rgb_valid=np.ones(n, bool),
        thermal_valid=np.ones(n, bool),
        pixel_index=np.arange(n, dtype=np.int64),
    )
    return cloud, lab.astype(np.int8)


def batch(clouds, cfg, features="xyzrgbt"):
    pyrs, feats = [], []
    for c in clouds:
        xyz, f = point_features(c, features, 22.0)
        p = build_pyramid(xyz, len(cfg.widths), cfg.k, cfg.ratio, np.random.default_rng(0))
        pyrs.append(p)
        feats.append(f[p.order])
    return (torch.from_numpy(np.stack(feats)), *to_tensors(pyrs)), pyrs


def test_pyramid_levels_are_prefixes_with_true_neighbours():
    xyz = np.random.default_rng(1).normal(size=(500, 3)).astype(np.float32)
    p = build_pyramid(xyz, 3, 5, 4, np.random.default_rng(2))
    assert level_sizes(500, 3, 4) == [500, 125, 31, 7]
    assert [len(x) for x in p.xyz] == [500, 125, 31]
    assert np.allclose(p.xyz[0], xyz[p.order])
    for i in range(3):
        assert p.neigh[i].shape == (len(p.xyz[i]), 5)
        assert np.array_equal(p.neigh[i][:, 0], np.arange(len(p.xyz[i])))  # a point is its own nearest
        assert p.pool[i].shape[0] == (p.xyz[i + 1].shape[0] if i < 2 else 7)
        # brute-force check of the upsampling index: the nearest point of the next level
        nxt = p.xyz[i][: level_sizes(500, 3, 4)[i + 1]]
        d = np.linalg.norm(p.xyz[i][:, None] - nxt[None], axis=2)
        assert np.allclose(d[np.arange(len(d)), p.up[i]], d.min(axis=1))


def test_forward_shapes_and_gradient_flow():
    clouds = [toy_cloud(400, s)[0] for s in (0, 1)]
    (f, xs, ne, po, up), _ = batch(clouds, TINY)
    net = RandLANet(TINY).train()
    out = net(f, xs, ne, po, up)
    assert out.shape == (2, 400, 3)
    torch.nn.functional.cross_entropy(out.reshape(-1, 3), torch.randint(0, 3, (800,))).backward()
    grads = {n: p.grad for n, p in net.named_parameters()}
    assert all(g is not None and torch.isfinite(g).all() for g in grads.values()), [
        n for n, g in grads.items() if g is None
    ]
    assert grads["fc0.linear.weight"].abs().sum() > 0  # the loss reaches the first layer
    with pytest.raises(ValueError, match="input features"):
        net(f[..., :4], xs, ne, po, up)


def test_paper_config_is_the_s3dis_size():
    cfg = RandLANetConfig.paper()
    assert cfg.widths == (16, 64, 128, 256, 512) and cfg.k == 16
    assert RandLANetConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError):
        RandLANetConfig(widths=(7, 16))


def test_overfits_a_tiny_batch():
    torch.manual_seed(0)
    cloud, lab = toy_cloud(256, 3)
    (f, xs, ne, po, up), pyrs = batch([cloud], TINY)
    y = torch.from_numpy(lab[pyrs[0].order].astype(np.int64))[None]
    net = RandLANet(TINY).train()
    opt = torch.optim.Adam(net.parameters(), lr=0.03)
    for _ in range(40):
        loss = torch.nn.functional.cross_entropy(net(f, xs, ne, po, up).reshape(-1, 3), y.reshape(-1))
        opt.zero_grad()
        loss.backward()
        opt.step()
    acc = (net(f, xs, ne, po, up).argmax(-1) == y).float().mean().item()
    assert loss.item() < 0.15 and acc > 0.97, (loss.item(), acc)


def test_features_sets_and_ambient_normalisation():
    cloud, _ = toy_cloud(300)
    for name, n in FEATURE_SETS.items():
        xyz, f = point_features(cloud, name, 22.0)
        assert f.shape == (300, n) and f.dtype == np.float32 and np.allclose(f[:, :3], xyz)
    assert abs(point_features(cloud, "xyz", 22.0)[0].mean(axis=0)).max() < 1e-5  # centred
    warm = FusedCloud(**{**cloud.__dict__, "temperature_c": cloud.temperature_c + 5.0})
    # a day 5 K warmer with the ambient estimate 5 K higher: the same features
    assert np.allclose(
        point_features(warm, "xyzrgbt", 27.0)[1], point_features(cloud, "xyzrgbt", 22.0)[1], atol=1e-5
    )
    hidden = FusedCloud(**{**cloud.__dict__, "thermal_valid": np.zeros(300, bool)})
    assert np.all(point_features(hidden, "xyzt", 22.0)[1][:, 3] == 0.0)
    with pytest.raises(ValueError, match="unknown feature set"):
        point_features(cloud, "rgbt", 22.0)


def test_voxel_sample_carries_every_point_to_a_nearby_representative():
    rng = np.random.default_rng(4)
    xyz = rng.uniform(0, 0.1, (5000, 3))
    vs = voxel_sample(xyz, 0.01, 10**6, rng)
    assert len(vs.keep) <= 1000 and len(vs.carrier) == 5000
    cell = np.floor((xyz - xyz.min(axis=0)) / 0.01)
    assert np.array_equal(cell, cell[vs.keep[vs.carrier]])  # each point carried by its own voxel's point
    capped = voxel_sample(xyz, 0.01, 200, rng)
    assert len(capped.keep) == 200
    d = np.linalg.norm(xyz - xyz[capped.keep[capped.carrier]], axis=1)
    assert d.max() < 0.05
    lab = np.arange(200)
    assert capped.carry(lab).shape == (5000,)
    assert box_mask(xyz, xyz[:1], 0.0).sum() >= 1 and not box_mask(xyz, xyz[:0], 0.01).any()


def test_segment_dispatches_to_the_network():
    assert "network" in SEGMENTATION_METHODS
    cloud, _ = toy_cloud(3000)
    model = SegmentationModel(
        RandLANet(TINY), "xyzrgbt", inference=InferenceConfig(coarse_voxel_m=0.01, roi_voxel_m=0.004)
    )
    labels = segment(cloud, "network", model=model)
    assert labels.shape == (3000,) and labels.dtype == np.int8
    assert set(np.unique(labels)) <= {0, 1, 2}
    assert model.device == "cpu"
    assert len(segment(cloud.subset(np.zeros(3000, bool)), "network", model=model)) == 0
    with pytest.raises(ValueError, match="features"):
        SegmentationModel(RandLANet(TINY), "xyz")


def test_training_frames_include_a_touch_down():
    """One training frame of every scene lies within 0.1 s before to 0.5 s after a touch-down
    of the simulated stroke (where the tip meets a surface with no trace yet)."""
    from thermoteach_app.core.segmentation.training.data import sample_frames, scene_config
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

    for seed in (5, 17, 40):
        cell = SimulatedCell(scene_config(seed))
        starts = [a for a, _b in cell.plan.contact_intervals()]
        idx = sample_frames(cell, 3, np.random.default_rng(seed))
        assert len(set(idx.tolist())) == 3 and np.all(np.diff(idx) > 0)
        times = idx / cell.frame_rate_hz
        near = [any(-0.1 <= t - a <= 0.5 for a in starts) for t in times]
        assert any(near), (seed, times, starts)


def test_folding_the_batch_norms_keeps_the_logits():
    """The inference copy (batch norms folded into the linear maps) gives the trained network's
    logits in evaluation mode, to float rounding; the trained network is left as it was."""
    from thermoteach_app.core.segmentation.network.model import fold_batch_norm

    torch.manual_seed(0)
    net = RandLANet(TINY)
    # batch statistics and affine parameters away from their initial values
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-1, 1)
            m.running_var.uniform_(0.5, 2)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.5, 0.5)
    net.eval()
    rng = np.random.default_rng(1)
    xyz = rng.uniform(0, 1, (600, 3)).astype(np.float32)
    pyr = build_pyramid(xyz, len(TINY.widths), TINY.k, TINY.ratio, rng)
    xs, ne, po, up = to_tensors([pyr])
    feats = torch.from_numpy(rng.normal(size=(1, 600, TINY.in_features)).astype(np.float32))
    folded = fold_batch_norm(net)
    with torch.inference_mode():
        ref, got = net(feats, xs, ne, po, up), folded(feats, xs, ne, po, up)
    assert not any(isinstance(m, torch.nn.BatchNorm1d) for m in folded.modules())
    assert any(isinstance(m, torch.nn.BatchNorm1d) for m in net.modules())
    torch.testing.assert_close(got, ref, rtol=1e-4, atol=1e-4)
    assert float((got - ref).abs().max()) < 1e-4 * float(ref.abs().max()) + 1e-5


def test_training_roi_boxes_also_end_short_beyond_a_touching_tip():
    """Half the ROI boxes are grown around the hand without its points near the object (as the
    coarse pass sees a touching tip): the tip is still in the box, but sometimes with less
    room beyond it than the smallest margin of a box around the whole hand."""
    from thermoteach_app.core.segmentation.network.inference import InferenceConfig
    from thermoteach_app.core.segmentation.training.data import point_sets

    g = np.linspace(-0.1, 0.1, 81)
    plane = np.array([[x, y, 0.0] for x in g for y in g])
    # a finger from the tip on the plane at x = 0 up and back along -x to a palm
    s = np.linspace(0.0, 0.08, 200)
    finger = np.c_[-s * 0.7, np.zeros_like(s), 0.0005 + s * 0.7]
    xyz = np.vstack([plane, finger])
    labels = np.r_[np.full(len(plane), int(Label.OBJECT)), np.full(len(finger), int(Label.HAND))].astype(np.int8)
    n = len(xyz)
    cloud = FusedCloud(
        xyz=xyz,
        rgb=np.zeros((n, 3), np.uint8),
        temperature_c=np.full(n, 25.0, np.float32),
        rgb_valid=np.ones(n, bool),
        thermal_valid=np.ones(n, bool),
        pixel_index=np.arange(n),
    )
    inf = InferenceConfig(roi_voxel_m=0.001)
    room = []
    for k in range(40):
        roi = [p for p in point_sets(cloud, labels, inf, np.random.default_rng(k), 0) if p.kind == "roi"][0]
        assert roi.xyz[:, 0].max() >= -0.001  # the tip is in the box
        room.append(float(roi.xyz[:, 0].max()))  # how far the box reaches beyond the tip (+x)
    room = np.array(room)
    # a box around the whole hand reaches at least 0.4 x the margin beyond the tip (the jitter's
    # low end); some end short of that, the others do not
    smallest = 0.4 * inf.roi_margin_m - 0.002
    assert np.mean(room < smallest) > 0.08
    assert np.mean(room >= smallest) > 0.3
