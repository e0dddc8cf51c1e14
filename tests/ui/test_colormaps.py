"""Colour maps of the depth and thermal panes against matplotlib's (the independent reference)."""

import matplotlib
import numpy as np
import pytest

from tests.support.colors import mpl_colormap
from thermoteach_app.ui.colormaps import (
    apply_colormap,
    apply_colormap_rgb32,
    colorbar_rgb,
    finite_range,
    load_lut,
    lut_indices,
)


@pytest.mark.parametrize("name", ["inferno", "viridis"])
def test_luts_equal_matplotlib(name):
    x = (np.arange(256) + 0.5) / 256
    np.testing.assert_array_equal(load_lut(name), matplotlib.colormaps[name](x, bytes=True)[:, :3])


def test_unknown_colormap_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown colour map 'jet'"):
        load_lut("jet")


def test_apply_colormap_matches_matplotlib_with_nan_black():
    rng = np.random.default_rng(0)
    t = rng.uniform(20.0, 35.0, size=(60, 80)).astype(np.float32)
    t[5, 7] = np.nan
    lo, hi = finite_range(t)
    got = apply_colormap(t, lo, hi, "inferno")
    want = mpl_colormap(t, lo, hi, "inferno")
    assert got.shape == (60, 80, 3) and got.dtype == np.uint8
    assert (got == want).all(axis=-1).mean() > 0.999
    assert np.abs(got.astype(int) - want.astype(int)).max() <= 5  # one LUT step at worst
    assert tuple(got[5, 7]) == (0, 0, 0)
    # the extremes take the first and last colours
    imin, imax = np.unravel_index(np.nanargmin(t), t.shape), np.unravel_index(np.nanargmax(t), t.shape)
    assert tuple(got[imin]) == tuple(load_lut("inferno")[0])
    assert tuple(got[imax]) == tuple(load_lut("inferno")[-1])


def test_lut_indices_edges():
    idx = lut_indices(np.array([0.0, 0.5, 1.0, -3.0, 7.0, np.nan, np.inf]), 0.0, 1.0)
    assert idx.tolist() == [0, 128, 255, 0, 255, -1, -1]
    assert lut_indices(np.array([2.0, np.nan]), 2.0, 2.0).tolist() == [0, -1]  # flat range


def test_finite_range():
    assert finite_range(np.array([np.nan, 3.0, -1.0, np.inf])) == (-1.0, 3.0)
    assert finite_range(np.full((2, 2), np.nan)) is None


def test_colorbar_runs_from_last_colour_at_top_to_first_at_bottom():
    bar = colorbar_rgb("inferno", 512, 3)
    lut = load_lut("inferno")
    assert bar.shape == (512, 3, 3)
    np.testing.assert_array_equal(bar[0, 0], lut[-1])
    np.testing.assert_array_equal(bar[-1, 2], lut[0])
    np.testing.assert_array_equal(bar[::2, 0][::-1], lut)


def test_packed_rgb32_equals_the_rgb_image():
    rng = np.random.default_rng(1)
    v = rng.uniform(0.6, 1.3, size=(40, 50)).astype(np.float32)
    v[rng.random(v.shape) < 0.1] = np.nan
    v[0, 0] = np.inf
    rgb = apply_colormap(v, 0.6, 1.3, "viridis", nan_rgb=(1, 2, 3))
    packed = apply_colormap_rgb32(v, 0.6, 1.3, "viridis", nan_rgb=(1, 2, 3))
    assert packed.dtype == np.uint32 and packed.shape == v.shape
    unpacked = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1)
    np.testing.assert_array_equal(unpacked, rgb)
    assert ((packed >> 24) == 255).all()
    assert tuple(rgb[0, 0]) == (1, 2, 3)


def test_float32_and_float64_inputs_agree_away_from_bin_edges():
    v64 = np.linspace(20.0, 35.0, 1001)[None, :]
    i64 = lut_indices(v64, 20.0, 35.0)
    i32 = lut_indices(v64.astype(np.float32), 20.0, 35.0)
    assert (i64 != i32).sum() <= 2  # float32 rounding may move a value on a bin edge
    np.testing.assert_array_equal(i64[0, [0, -1]], [0, 255])


def test_colormap_rejects_a_non_image():
    with pytest.raises(ValueError, match=r"\(H, W\) image, got shape \(3,\)"):
        apply_colormap(np.zeros(3), 0.0, 1.0, "inferno")
