"""Reference colour mapping with matplotlib, independent of the app's own look-up tables."""

from __future__ import annotations

import matplotlib
import numpy as np


def mpl_colormap(values, lo, hi, name, nan_rgb=(0, 0, 0)) -> np.ndarray:
    """(H, W, 3) uint8: matplotlib's colour map ``name`` over Normalize(lo, hi), NaN painted ``nan_rgb``."""
    cmap = matplotlib.colormaps[name]
    v = np.asarray(values, dtype=np.float64)
    norm = matplotlib.colors.Normalize(vmin=lo, vmax=hi, clip=True)
    out = cmap(norm(np.nan_to_num(v, nan=lo)), bytes=True)[..., :3]
    out[~np.isfinite(v)] = nan_rgb
    return out
