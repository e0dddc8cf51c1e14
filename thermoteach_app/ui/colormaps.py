"""Colour maps for scalar images (depth, temperature): pure numpy, no Qt.

The look-up tables are shipped as text resources (``thermoteach_app/resources/colormaps``), so
the app needs neither matplotlib nor OpenCV to draw them. A value ``v`` in the display range
``[lo, hi]`` takes entry ``floor(256 * (v - lo) / (hi - lo))`` (clipped to 0..255): 256 bins of
equal width, the convention of matplotlib's ``ListedColormap``.
"""

from __future__ import annotations

import warnings
from functools import cache
from importlib import resources

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Colour map of temperature images: perceptually uniform, dark = cold, bright = warm, the
#: convention of thermal-camera software.
THERMAL_CMAP = "inferno"
#: Colour map of depth images: perceptually uniform and unlike the thermal map, so the two
#: panes are not confused.
DEPTH_CMAP = "viridis"
#: Colour of pixels without a value (NaN depth: no 3D point; NaN temperature).
NAN_RGB: tuple[int, int, int] = (0, 0, 0)
LUT_SIZE = 256


@cache
def load_lut(name: str) -> NDArray[np.uint8]:
    """The (256, 3) uint8 RGB look-up table of colour map ``name`` ("inferno", "viridis").

    Raises
    ------
    ValueError
        If no such colour map is shipped, or its resource file is malformed.
    """
    ref = resources.files("thermoteach_app.resources").joinpath("colormaps", f"{name}.txt")
    if not ref.is_file():
        raise ValueError(f"unknown colour map {name!r} (no resources/colormaps/{name}.txt)")
    with ref.open("r", encoding="utf-8") as f:
        lut = np.loadtxt(f, dtype=np.int64, comments="#", ndmin=2)
    if lut.shape != (LUT_SIZE, 3) or lut.min() < 0 or lut.max() > 255:
        raise ValueError(f"resources/colormaps/{name}.txt: expected {LUT_SIZE} rows 'R G B' in 0..255")
    lut = lut.astype(np.uint8)
    lut.setflags(write=False)
    return lut


def finite_range(values: ArrayLike) -> tuple[float, float] | None:
    """``(nanmin, nanmax)`` of the finite values, or None when there is none."""
    v = np.asarray(values)
    if v.size == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN input: handled below
        lo, hi = np.nanmin(v), np.nanmax(v)
    if np.isfinite(lo) and np.isfinite(hi):
        return float(lo), float(hi)
    finite = v[np.isfinite(v)]  # slow path: infinities (or nothing finite at all)
    if finite.size == 0:
        return None
    return float(finite.min()), float(finite.max())


def lut_indices(values: ArrayLike, lo: float, hi: float) -> NDArray[np.intp]:
    """LUT entry (0..255) of each value for the display range ``[lo, hi]``; NaN and inf give -1.

    A flat range (``hi <= lo``) maps every finite value to entry 0. float32 images are mapped in
    float32 (a display needs no more, and it halves the time of a 1280 x 1024 image).
    """
    v = np.asarray(values)
    ftype = np.float32 if v.dtype == np.float32 else np.float64
    span = hi - lo
    scale = LUT_SIZE / span if span > 0 else 0.0
    bad = ~np.isfinite(v)
    x = np.subtract(v, ftype(lo), dtype=ftype)
    x *= ftype(scale)
    np.clip(x, 0, LUT_SIZE - 1, out=x)
    with np.errstate(invalid="ignore"):
        idx = x.astype(np.intp)  # truncation = floor, as x >= 0
    idx[bad] = -1
    return idx


def apply_colormap(
    values: ArrayLike,
    lo: float,
    hi: float,
    cmap: str,
    nan_rgb: tuple[int, int, int] = NAN_RGB,
) -> NDArray[np.uint8]:
    """Colour a scalar image.

    Parameters
    ----------
    values:
        (H, W) float image (metres, degrees C, ...); NaN or inf = no value.
    lo, hi:
        Display range in the image's unit: ``lo`` takes the first colour, ``hi`` the last.
    cmap:
        Name of a shipped colour map.
    nan_rgb:
        Colour of pixels without a value.

    Returns
    -------
    (H, W, 3) uint8 RGB image.
    """
    v = _as_image(values)
    lut = np.vstack([load_lut(cmap), np.asarray(nan_rgb, dtype=np.uint8)[None, :]])
    # index -1 selects the appended NaN colour
    return np.take(lut, lut_indices(v, lo, hi), axis=0)


def apply_colormap_rgb32(
    values: ArrayLike,
    lo: float,
    hi: float,
    cmap: str,
    nan_rgb: tuple[int, int, int] = NAN_RGB,
) -> NDArray[np.uint32]:
    """Same colours as :func:`apply_colormap`, packed as (H, W) uint32 ``0xFFRRGGBB``.

    This is the layout of ``QImage.Format_RGB32``: a display builds its image from it without
    another copy, and one 32-bit look-up per pixel is several times faster than three bytes.
    """
    v = _as_image(values)
    lut = np.append(_lut_rgb32(cmap), _pack_rgb32(np.asarray(nan_rgb, dtype=np.uint8)[None, :]))
    return lut[lut_indices(v, lo, hi)]


@cache
def _lut_rgb32(name: str) -> NDArray[np.uint32]:
    lut = _pack_rgb32(load_lut(name))
    lut.setflags(write=False)
    return lut


def _pack_rgb32(rgb: NDArray[np.uint8]) -> NDArray[np.uint32]:
    c = rgb.astype(np.uint32)
    return np.uint32(0xFF000000) | (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]


def _as_image(values: ArrayLike) -> np.ndarray:
    v = np.asarray(values)
    if v.ndim != 2:
        raise ValueError(f"a colour map needs an (H, W) image, got shape {v.shape}")
    return v


def colorbar_rgb(cmap: str, height: int, width: int = 1) -> NDArray[np.uint8]:
    """(height, width, 3) uint8 vertical colour bar: the last colour at the top row, the first at the bottom."""
    if height < 1 or width < 1:
        raise ValueError(f"colour bar size must be positive, got {height}x{width}")
    k = np.floor((height - 1 - np.arange(height)) * LUT_SIZE / height).astype(np.intp)
    return np.repeat(load_lut(cmap)[k][:, None, :], width, axis=1)
