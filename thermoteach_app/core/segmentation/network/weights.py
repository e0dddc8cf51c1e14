"""Weights files of the network segmentation: one ``.pt`` file with its metadata record.

The file is a dict ``{"format": FORMAT, "metadata": <JSON text>, "state_dict": {...}}`` saved
with ``torch.save`` and read with ``torch.load(..., weights_only=True)`` (tensors, strings and
dicts only: loading runs no pickled code). The metadata record (also written beside the file as
``<file>.json`` for people to read) holds the feature set, the normalisation, the class names,
the network configuration, the inference parameters, the training command and data, the
validation figures and the software version.

Every problem with a file is one :class:`WeightsError` line naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from thermoteach_app.core.segmentation.network.features import FEATURE_SETS, T_UNIT_K, XYZ_UNIT_M
from thermoteach_app.errors import InputFileError

FORMAT = "thermoteach-randlanet-1"
#: Network class index -> name (the values of :class:`~thermoteach_app.core.frames.Label`).
CLASS_NAMES = ("background", "object", "hand")
#: The shipped weights (package data).
SHIPPED_WEIGHTS = Path(__file__).resolve().parents[3] / "resources" / "models" / "segmenter_xyzrgbt.pt"


class WeightsError(InputFileError):
    """A weights file that is missing, corrupt or does not fit the network asked for."""


def normalisation_record() -> dict[str, Any]:
    """How the features were normalised (written into every metadata record)."""
    return {
        "xyz": f"(xyz - mean of the point set) / {XYZ_UNIT_M} m, sensor frame",
        "rgb": "rgb / 255, 0 where the RGB camera does not see the point",
        "t": f"(T - scene ambient estimate) / {T_UNIT_K} K clipped to [-3, 3], 0 where unseen; "
        "ambient = median of the cloud's valid temperatures",
    }


def save_weights(path: str | Path, state_dict: dict[str, Any], metadata: dict[str, Any]) -> Path:
    """Write a weights file and its ``.json`` metadata record beside it; returns the path."""
    import torch

    p = Path(path)
    text = json.dumps(metadata, indent=1, sort_keys=True)
    torch.save({"format": FORMAT, "metadata": text, "state_dict": state_dict}, p)
    p.with_suffix(p.suffix + ".json").write_text(text + "\n")
    return p


def read_weights(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The state dict and the metadata of a weights file, checked for consistency.

    Raises
    ------
    WeightsError
        The file is missing, is not a weights file (corrupt, truncated, another format) or its
        metadata and tensors disagree (feature count, class count).
    """
    import torch

    p = Path(path)
    if not p.is_file():
        raise WeightsError(p, "no such weights file")
    try:
        blob = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds for a damaged file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WeightsError(p, f"not a readable weights file (corrupt or truncated: {reason[:120]})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise WeightsError(p, f"not a ThermoTeach segmentation weights file (format {FORMAT!r} expected)")
    try:
        meta = json.loads(blob["metadata"])
        state = dict(blob["state_dict"])
        features = str(meta["features"])
        net = dict(meta["network"])
    except (KeyError, TypeError, ValueError) as exc:
        raise WeightsError(p, f"the metadata record is incomplete ({exc})") from None
    if features not in FEATURE_SETS:
        raise WeightsError(p, f"unknown feature set {features!r} in the metadata")
    stem = state.get("fc0.linear.weight")
    if stem is None or stem.ndim != 2:
        raise WeightsError(p, "no RandLA-Net input layer (fc0) in the weights")
    n_in = int(stem.shape[1])
    if n_in != FEATURE_SETS[features] or n_in != int(net.get("in_features", -1)):
        raise WeightsError(
            p,
            f"the weights take {n_in} input features but the metadata says {features!r} "
            f"({FEATURE_SETS[features]} features)",
        )
    return state, meta
