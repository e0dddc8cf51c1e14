"""Weights files of the network segmentation: round trip and one-line errors."""

import pytest

torch = pytest.importorskip("torch")

from thermoteach_app.core.segmentation.network import (  # noqa: E402
    RandLANet,
    RandLANetConfig,
    SegmentationModel,
    WeightsError,
    read_weights,
    save_weights,
)
from thermoteach_app.core.segmentation.network.weights import CLASS_NAMES  # noqa: E402

TINY = RandLANetConfig(in_features=7, widths=(8, 16), k=6)


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    yield


def meta(features="xyzrgbt", cfg=TINY):
    return {"features": features, "network": cfg.to_dict(), "class_names": list(CLASS_NAMES)}


def test_round_trip_keeps_the_weights_and_the_metadata(tmp_path):
    net = RandLANet(TINY)
    path = save_weights(tmp_path / "m.pt", net.state_dict(), meta())
    assert (tmp_path / "m.pt.json").is_file()
    model = SegmentationModel.load(path)
    assert model.features == "xyzrgbt" and model.metadata["class_names"] == ["background", "object", "hand"]
    for k, v in net.state_dict().items():
        assert torch.equal(v, model.net.state_dict()[k])


def one_line(exc_info):
    msg = str(exc_info.value)
    assert "\n" not in msg
    return msg


def test_missing_file(tmp_path):
    with pytest.raises(WeightsError) as e:
        SegmentationModel.load(tmp_path / "none.pt")
    assert one_line(e).endswith("none.pt: no such weights file")


def test_corrupt_and_truncated_files(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage" * 100)
    with pytest.raises(WeightsError) as e:
        read_weights(bad)
    assert "not a readable weights file" in one_line(e)
    good = save_weights(tmp_path / "good.pt", RandLANet(TINY).state_dict(), meta())
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(WeightsError) as e:
        read_weights(cut)
    assert "corrupt or truncated" in one_line(e)
    other = tmp_path / "other.pt"
    torch.save({"w": torch.zeros(3)}, other)
    with pytest.raises(WeightsError, match="not a ThermoTeach segmentation weights file"):
        read_weights(other)


def test_wrong_feature_count(tmp_path):
    # weights for 7 features (xyzrgbt) whose metadata claims xyzt (4)
    path = save_weights(tmp_path / "m.pt", RandLANet(TINY).state_dict(), meta("xyzt"))
    with pytest.raises(WeightsError) as e:
        SegmentationModel.load(path)
    assert "take 7 input features" in one_line(e)
    ok = save_weights(tmp_path / "ok.pt", RandLANet(TINY).state_dict(), meta())
    with pytest.raises(WeightsError) as e:
        SegmentationModel.load(ok, features="xyz")
    assert "not 'xyz' (3 features)" in one_line(e)
    wider = RandLANetConfig(in_features=7, widths=(8, 32), k=6)
    path = save_weights(tmp_path / "w.pt", RandLANet(TINY).state_dict(), meta(cfg=wider))
    with pytest.raises(WeightsError) as e:
        SegmentationModel.load(path)
    assert "do not fit the network" in one_line(e)
