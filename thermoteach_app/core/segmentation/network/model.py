"""RandLA-Net (Hu et al., CVPR 2020) in PyTorch: the per-point classifier of the network segmentation.

The graph holds no neighbour search: every level's neighbour indices, the pooling indices
of the random downsampling and the nearest-neighbour upsampling indices come in with the
input (:func:`thermoteach_app.core.segmentation.network.graph.build_pyramid`, scipy
``cKDTree``), as in the authors' implementation.

Layout of the tensors: channels last, features ``(B, N, C)`` and, inside a local feature
aggregation, ``(B, N, K, C)`` (every shared MLP is one matrix product); indices ``(B, N, K)``
int64.

Architecture (paper, figs. 2-3):

* ``fc0``: the input features to ``RandLANetConfig.stem_width`` channels;
* per level ``i``: a dilated residual block (two local spatial encodings + attentive
  poolings, a shortcut), then random downsampling by ``ratio`` with max pooling of each kept
  point's neighbourhood;
* decoder: nearest-neighbour upsampling to the level above, concatenated with that level's
  encoder features (skip link), a shared MLP;
* classifier: shared MLPs 64 and 32, dropout, one logit per class.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import Tensor, nn
from torch.nn import functional


@dataclass(frozen=True)
class RandLANetConfig:
    """Width, depth and neighbourhood of a RandLA-Net.

    Attributes
    ----------
    in_features:
        Input channels per point (3 xyz, 6 xyzrgb, 4 xyzt, 7 xyzrgbt).
    num_classes:
        Output classes (3: background, object, hand).
    widths:
        ``d_out`` of each encoder level; a level's dilated residual block outputs ``2 d_out``
        channels. Its length is the depth. The paper's S3DIS model: (16, 64, 128, 256, 512).
    k:
        Neighbours per point in every level (paper: 16).
    ratio:
        Random downsampling factor between levels (paper: 4, the last 2).
    stem_width:
        Channels after ``fc0`` (paper: 8).
    dropout:
        Dropout before the last layer (paper: 0.5).
    """

    in_features: int = 7
    num_classes: int = 3
    widths: tuple[int, ...] = (8, 16, 32, 64)
    k: int = 8
    ratio: int = 4
    stem_width: int = 8
    dropout: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "widths", tuple(int(w) for w in self.widths))
        if self.in_features < 3 or self.num_classes < 2 or not self.widths or self.k < 2 or self.ratio < 2:
            raise ValueError(f"RandLANetConfig: invalid configuration {self}")
        if any(w < 2 or w % 2 for w in self.widths):
            raise ValueError(f"RandLANetConfig.widths must be even and >= 2, got {self.widths}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["widths"] = list(self.widths)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RandLANetConfig:
        kw = dict(d)
        kw["widths"] = tuple(kw["widths"])
        return cls(**kw)

    @classmethod
    def paper(cls, in_features: int = 7, num_classes: int = 3) -> RandLANetConfig:
        """The paper's S3DIS size: five levels (16 ... 512), 16 neighbours."""
        return cls(in_features, num_classes, widths=(16, 64, 128, 256, 512), k=16, ratio=4)


def gather_neighbours(features: Tensor, idx: Tensor) -> Tensor:
    """Features of each point's neighbours.

    Parameters
    ----------
    features:
        (B, N, C) features.
    idx:
        (B, M, K) int64 indices into N.

    Returns
    -------
    (B, M, K, C).
    """
    b, n, c = features.shape
    _, m, k = idx.shape
    offset = (torch.arange(b, device=idx.device) * n).view(b, 1, 1)
    flat = (idx + offset).reshape(-1)
    return features.reshape(b * n, c).index_select(0, flat).reshape(b, m, k, c)


class SharedMLP(nn.Module):
    """A linear map on the last axis, batch norm and (optionally) a leaky ReLU: an MLP shared by all points.

    Works on (..., C) tensors (channels last: a 1x1 convolution as one matrix product).
    """

    def __init__(self, c_in: int, c_out: int, *, activation: bool = True) -> None:
        super().__init__()
        self.linear = nn.Linear(c_in, c_out)
        self.norm = nn.BatchNorm1d(c_out, eps=1e-6, momentum=0.01)
        self.activation = activation

    def forward(self, x: Tensor) -> Tensor:
        if isinstance(self.norm, nn.Identity):  # folded into the linear map (fold_batch_norm)
            y = self.linear(x)
            return functional.leaky_relu(y, 0.2) if self.activation else y
        shape = x.shape
        y = self.norm(self.linear(x).reshape(-1, self.linear.out_features))
        if self.activation:
            y = functional.leaky_relu(y, 0.2)
        return y.reshape(*shape[:-1], self.linear.out_features)


class AttentivePooling(nn.Module):
    """Softmax attention over the K neighbours of each point, then a shared MLP (paper eq. 2-3)."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.score = nn.Linear(c_in, c_in, bias=False)
        self.mlp = SharedMLP(c_in, c_out)

    def forward(self, x: Tensor) -> Tensor:
        """(B, N, K, C) -> (B, N, C_out)."""
        weights = torch.softmax(self.score(x), dim=2)
        return self.mlp(torch.sum(weights * x, dim=2))


def relative_position_encoding(xyz: Tensor, idx: Tensor) -> Tensor:
    """The local spatial encoding's input (paper eq. 1): distance, offset, centre, neighbour.

    Parameters
    ----------
    xyz:
        (B, N, 3) coordinates.
    idx:
        (B, N, K) neighbour indices.

    Returns
    -------
    (B, N, K, 10).
    """
    k = idx.shape[-1]
    neigh = gather_neighbours(xyz, idx)  # (B, N, K, 3)
    centre = xyz.unsqueeze(2).expand(-1, -1, k, -1)
    offset = centre - neigh
    dist = torch.sqrt(torch.sum(offset * offset, dim=-1, keepdim=True) + 1e-12)
    return torch.cat([dist, offset, centre, neigh], dim=-1)


class LocalFeatureAggregation(nn.Module):
    """Two rounds of local spatial encoding + attentive pooling (the dilation of the block)."""

    def __init__(self, d_out: int) -> None:
        super().__init__()
        half = d_out // 2
        self.encode1 = SharedMLP(10, half)
        self.pool1 = AttentivePooling(d_out, half)
        self.encode2 = SharedMLP(half, half)
        self.pool2 = AttentivePooling(d_out, d_out)

    def forward(self, x: Tensor, rel: Tensor, idx: Tensor) -> Tensor:
        """Aggregate: x (B, N, d_out/2), rel (B, N, K, 10), idx (B, N, K) -> (B, N, d_out)."""
        enc = self.encode1(rel)
        x = self.pool1(torch.cat([gather_neighbours(x, idx), enc], dim=-1))
        enc = self.encode2(enc)
        return self.pool2(torch.cat([gather_neighbours(x, idx), enc], dim=-1))


class DilatedResidualBlock(nn.Module):
    """MLP, local feature aggregation, MLP, plus a shortcut: ``c_in`` -> ``2 d_out`` channels."""

    def __init__(self, c_in: int, d_out: int) -> None:
        super().__init__()
        self.mlp1 = SharedMLP(c_in, d_out // 2)
        self.lfa = LocalFeatureAggregation(d_out)
        self.mlp2 = SharedMLP(d_out, 2 * d_out, activation=False)
        self.shortcut = SharedMLP(c_in, 2 * d_out, activation=False)

    def forward(self, x: Tensor, xyz: Tensor, idx: Tensor) -> Tensor:
        rel = relative_position_encoding(xyz, idx)
        f = self.mlp2(self.lfa(self.mlp1(x), rel, idx))
        return functional.leaky_relu(f + self.shortcut(x), 0.2)


def fold_batch_norm(net: nn.Module) -> nn.Module:
    """A copy of ``net`` for inference, every batch norm folded into the linear map before it.

    In evaluation mode a batch norm is an affine map per channel: ``y = (W x + b - mean) g /
    sqrt(var + eps) + beta``; torch's ``fuse_linear_bn_eval`` writes it as one linear map,
    which saves the norm's pass over every (B, N, K, C) tensor and the reshape around it. The
    copy computes the same logits (to float rounding) and must not be trained; ``net`` is
    left as it is.
    """
    import copy

    from torch.nn.utils.fusion import fuse_linear_bn_eval

    out = copy.deepcopy(net).eval()
    for m in out.modules():
        if isinstance(m, SharedMLP) and isinstance(m.norm, nn.BatchNorm1d):
            m.linear = fuse_linear_bn_eval(m.linear, m.norm)
            m.norm = nn.Identity()
    for p in out.parameters():
        p.requires_grad_(False)
    return out


def random_sample_pool(x: Tensor, pool_idx: Tensor) -> Tensor:
    """Max over each kept point's neighbourhood: (B, N, C), (B, M, K) -> (B, M, C)."""
    return gather_neighbours(x, pool_idx).max(dim=2)[0]


def nearest_upsample(x: Tensor, up_idx: Tensor) -> Tensor:
    """Copy each point's nearest coarse point: (B, M, C), (B, N) -> (B, N, C)."""
    return gather_neighbours(x, up_idx.unsqueeze(-1)).squeeze(2)


class RandLANet(nn.Module):
    """RandLA-Net for per-point classification; see the module docstring.

    ``forward(features, xyz, neigh, pool, up)`` with, for levels ``i = 0 .. L-1``:

    * ``features``: (B, N0, in_features) input features of the full-resolution points;
    * ``xyz[i]``: (B, N_i, 3) coordinates of level i (level i+1 is the first N_{i+1} points
      of level i);
    * ``neigh[i]``: (B, N_i, K) each point's K nearest neighbours in level i;
    * ``pool[i]``: (B, N_{i+1}, K) the neighbours in level i of the points kept for level i+1;
    * ``up[i]``: (B, N_i) each level-i point's nearest point in level i+1.

    Returns (B, N0, num_classes) logits.
    """

    def __init__(self, config: RandLANetConfig | None = None) -> None:
        super().__init__()
        cfg = config or RandLANetConfig()
        self.config = cfg
        self.fc0 = SharedMLP(cfg.in_features, cfg.stem_width)
        self.encoder = nn.ModuleList()
        c = cfg.stem_width
        skips = []
        for w in cfg.widths:
            self.encoder.append(DilatedResidualBlock(c, w))
            c = 2 * w
            skips.append(c)
        self.bottleneck = SharedMLP(c, c)
        self.decoder = nn.ModuleList()
        # from the deepest level up: upsample to level i, join level i's encoder features
        for i in reversed(range(len(cfg.widths))):
            self.decoder.append(SharedMLP(c + skips[i], skips[i]))
            c = skips[i]
        self.head = nn.Sequential(
            SharedMLP(c, 64),
            SharedMLP(64, 32),
            nn.Dropout(cfg.dropout),
            nn.Linear(32, cfg.num_classes),
        )

    def forward(
        self,
        features: Tensor,
        xyz: list[Tensor],
        neigh: list[Tensor],
        pool: list[Tensor],
        up: list[Tensor],
    ) -> Tensor:
        levels = len(self.config.widths)
        if not (len(xyz) == len(neigh) == len(pool) == len(up) == levels):
            raise ValueError(f"RandLANet: the input pyramid must have {levels} levels")
        if features.ndim != 3 or features.shape[2] != self.config.in_features:
            raise ValueError(
                f"RandLANet: expected (B, N, {self.config.in_features}) input features, got {tuple(features.shape)}"
            )
        x = self.fc0(features)  # (B, N0, C)
        skips = []
        for i, block in enumerate(self.encoder):
            x = block(x, xyz[i], neigh[i])
            skips.append(x)  # level i's full-resolution features
            x = random_sample_pool(x, pool[i])  # level i+1
        x = self.bottleneck(x)
        # x lives at the coarsest level L; restore L-1, ..., 0 (skip link: the block output at N_i)
        for j, mlp in enumerate(self.decoder):
            i = levels - 1 - j
            x = mlp(torch.cat([nearest_upsample(x, up[i]), skips[i]], dim=-1))
        return self.head(x)
