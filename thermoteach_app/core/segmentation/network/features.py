"""Input features of the network segmentation and their normalisation.

Feature sets (the earlier paper's ablation): ``"xyz"`` (3 channels), ``"xyzrgb"`` (6),
``"xyzt"`` (4), ``"xyzrgbt"`` (7). Normalisation, per point set given to the network:

* xyz: ``(xyz - centre) / XYZ_UNIT_M`` with ``centre`` the mean of the set's points and
  ``XYZ_UNIT_M`` = 0.1 m (the sensor frame's axes kept: the network learns which way is up
  from the views it was trained on).
* rgb: ``rgb / 255`` in [0, 1]; a point the RGB camera does not see gets 0.
* t: ``(T - T_ambient) / T_UNIT_K`` with ``T_UNIT_K`` = 10 K, clipped to [-3, 3]; a point
  the thermal camera does not see gets 0 (ambient). ``T_ambient`` is the scene's ambient
  estimate, :func:`ambient_estimate_c`: the median apparent temperature of the cloud (the
  table and the object cover most of it), so that a warm day does not shift the classes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud

#: Feature set name -> channels.
FEATURE_SETS: dict[str, int] = {"xyz": 3, "xyzrgb": 6, "xyzt": 4, "xyzrgbt": 7}
#: Length unit of the normalised coordinates, metres.
XYZ_UNIT_M = 0.1
#: Temperature unit of the normalised temperature, kelvin.
T_UNIT_K = 10.0
T_CLIP = 3.0


def check_feature_set(features: str) -> int:
    """The channel count of a feature set name; ValueError naming the valid ones otherwise."""
    if features not in FEATURE_SETS:
        raise ValueError(f"unknown feature set {features!r}; choose one of {', '.join(FEATURE_SETS)}")
    return FEATURE_SETS[features]


def ambient_estimate_c(cloud: FusedCloud) -> float:
    """The scene's ambient temperature estimate: median of the valid temperatures, degrees Celsius.

    22.0 when no point has a temperature.
    """
    t = cloud.temperature_c[cloud.thermal_valid]
    t = t[np.isfinite(t)]
    return float(np.median(t)) if len(t) else 22.0


def point_features(
    cloud: FusedCloud, features: str, ambient_c: float, centre: NDArray[np.floating] | None = None
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The normalised coordinates and the feature matrix of a (sub)cloud.

    Parameters
    ----------
    cloud:
        The points to classify (sensor frame, metres).
    features:
        A name of :data:`FEATURE_SETS`.
    ambient_c:
        The scene's ambient estimate (:func:`ambient_estimate_c` of the whole cloud), C.
    centre:
        (3,) the origin of the normalised coordinates, metres; default the points' mean.

    Returns
    -------
    xyz:
        (N, 3) float32 normalised coordinates (the network's neighbour search runs on these).
    feats:
        (N, C) float32 features, C = ``FEATURE_SETS[features]``.
    """
    check_feature_set(features)
    c = np.mean(cloud.xyz, axis=0) if centre is None and len(cloud) else centre
    xyz = ((cloud.xyz - (0.0 if c is None else np.asarray(c))) / XYZ_UNIT_M).astype(np.float32)
    cols = [xyz]
    if "rgb" in features:
        rgb = cloud.rgb.astype(np.float32) / 255.0
        rgb[~cloud.rgb_valid] = 0.0
        cols.append(rgb)
    if features.endswith("t"):
        t = (cloud.temperature_c.astype(np.float32) - np.float32(ambient_c)) / np.float32(T_UNIT_K)
        t = np.where(cloud.thermal_valid & np.isfinite(t), t, np.float32(0.0))
        cols.append(np.clip(t, -T_CLIP, T_CLIP)[:, None].astype(np.float32))
    return xyz, np.ascontiguousarray(np.concatenate(cols, axis=1), dtype=np.float32)
