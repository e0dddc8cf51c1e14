"""Sub-pixel chessboard corners by a saddle-point fit (after ``findChessboardCornersSB``).

Why (measured on the simulated cell, 24 views per camera, corners against the true projections
through the true camera models, ``cv2.projectPoints`` convention): the corners of
``findChessboardCornersSB`` (EXHAUSTIVE, ACCURACY) carry a systematic error that scales the
board about its centre by an amount that depends on the square size in pixels: -4e-4 at 13 px
squares to +1e-3 at 21 px (3D sensor, 640 x 512; slope 1.3e-4 per px, in noise-free and
shading-free renderings alike), plus a constant +0.012 px in v. A scale error that changes with
distance is what a focal length error looks like: with the 3D sensor's corners as the fixed
reference it came out as 0.15 to 0.2 % of focal length and 1.5 to 2 mm of extrinsic translation
along the viewing axis. ``cornerSubPix`` removes the bias but is noisier (0.054 to 0.068 px RMS
against 0.042 px). The fit here -- a quadratic surface fitted, Gaussian-weighted, to the
Gaussian-smoothed, flat-fielded image around each corner; its saddle point is the corner -- has
neither: scale error below 1e-4 with no dependence on the square size, 0.018 to 0.022 px RMS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class SaddleConfig:
    """Parameters of the saddle-point refinement.

    Attributes
    ----------
    smooth_sigma_px:
        Gaussian smoothing of the image before the fit. Default 1.5 px: makes the corner's
        intensity surface close to a quadratic saddle over the window (1.0 gave 10 to 20 %
        more RMS on the simulated views, 2.0 no gain).
    max_half_px, min_half_px:
        Half size of the fit window; it is 0.3 x the smallest corner spacing, clipped to
        these. Default 3 to 5 px (the window must stay inside the four squares meeting at the
        corner; larger windows reach the next edges and bias the fit).
    iterations:
        Re-centre the window on the estimate this many times. Default 4 (converges in 2 to 3).
    max_shift_px:
        A refined corner further than this from the detector's estimate keeps the detector's
        value (a failed fit). Default 1.5 px.
    flat_field:
        Before the fit, map the window's grey values to 0 (dark squares) .. 1 (bright squares)
        with level fields fitted to the squares of the whole board (see ``_level_fields``).
        Default True. Reason: a brightness gradient (uneven panel light, vignetting, the
        heating gradient) adds a linear term to the window, which moves a saddle; on the
        simulated RGB views this was a scale error of +3e-4 to +5e-4.
    """

    smooth_sigma_px: float = 1.5
    max_half_px: int = 5
    min_half_px: int = 3
    iterations: int = 4
    max_shift_px: float = 1.5
    flat_field: bool = True


def _spacing_px(corners: NDArray[np.float64], cols: int, rows: int) -> float:
    """Smallest median spacing (px) between neighbouring corners along rows and columns."""
    g = corners.reshape(rows, cols, 2)
    along = np.linalg.norm(np.diff(g, axis=1), axis=-1)
    down = np.linalg.norm(np.diff(g, axis=0), axis=-1)
    return float(min(np.percentile(along, 10), np.percentile(down, 10)))


def _extend_grid(g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Corner grid (R, C, 2) extended by one linearly extrapolated corner on every side -> (R + 2, C + 2, 2)."""
    g = np.concatenate([2 * g[:, :1] - g[:, 1:2], g, 2 * g[:, -1:] - g[:, -2:-1]], axis=1)
    return np.concatenate([2 * g[:1] - g[1:2], g, 2 * g[-1:] - g[-2:-1]], axis=0)


def _level_fields(
    sm: NDArray[np.float64], corners: NDArray[np.float64], cols: int, rows: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Bright and dark square levels at every corner and their gradients (px^-1).

    The grey value at each square's centre (mean of its four corners, outer squares from an
    extrapolated grid) is sampled on the smoothed image; a quadratic in board (column, row)
    coordinates is fitted to each colour's squares. Returns ``bright0, dark0`` (N,) and
    ``bright_grad, dark_grad`` (N, 2) per pixel, the latter through the local grid Jacobian.
    """
    from scipy.ndimage import map_coordinates

    g = corners.reshape(rows, cols, 2)
    ext = _extend_grid(g)
    centres = 0.25 * (ext[:-1, :-1] + ext[1:, :-1] + ext[:-1, 1:] + ext[1:, 1:])  # (R + 1, C + 1, 2)
    lv = map_coordinates(sm, [centres[..., 1].ravel(), centres[..., 0].ravel()], order=1, mode="nearest")
    r, c = np.mgrid[0 : rows + 1, 0 : cols + 1]
    x, y = (c - 0.5).ravel().astype(float), (r - 0.5).ravel().astype(float)
    parity = ((r + c) % 2).ravel() == 0
    design = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
    coefs = [np.linalg.lstsq(design[sel], lv[sel], rcond=None)[0] for sel in (parity, ~parity)]
    if coefs[0][0] < coefs[1][0]:
        coefs = coefs[::-1]
    ci, ri = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    xc, yc = ci.ravel(), ri.ravel()
    # Jacobian d(pixel)/d(grid) at each corner by central differences on the extended grid.
    j_col = 0.5 * (ext[1:-1, 2:] - ext[1:-1, :-2]).reshape(-1, 2)
    j_row = 0.5 * (ext[2:, 1:-1] - ext[:-2, 1:-1]).reshape(-1, 2)
    jac = np.stack([j_col, j_row], axis=2)  # (N, 2 px, 2 grid)
    jinv = np.linalg.inv(jac)  # (N, 2 grid, 2 px)
    out = []
    for k in coefs:
        v0 = k[0] + k[1] * xc + k[2] * yc + k[3] * xc * xc + k[4] * xc * yc + k[5] * yc * yc
        dgrid = np.stack([k[1] + 2 * k[3] * xc + k[4] * yc, k[2] + k[4] * xc + 2 * k[5] * yc], axis=1)
        out.append((v0, np.einsum("ng,ngp->np", dgrid, jinv)))
    (b0, bg), (d0, dg) = out
    return b0, d0, bg, dg


def _fit_operator(half: int, weight_sigma: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Offsets (n, 2) of the window's samples and the weighted least-squares operator (6, n).

    The quadratic is ``a x^2 + b x y + c y^2 + d x + e y + f`` in the window's offsets (px).
    """
    ys, xs = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float64)
    x, y = xs.ravel(), ys.ravel()
    w = np.exp(-(x * x + y * y) / (2.0 * weight_sigma**2))
    a = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=1)
    aw = a * w[:, None]
    op = np.linalg.solve(a.T @ aw, aw.T)
    return np.stack([x, y], axis=1), op


def refine_saddle(
    image: NDArray,
    corners: NDArray[np.float64],
    cols: int,
    rows: int,
    cfg: SaddleConfig | None = None,
) -> NDArray[np.float64]:
    """Refine chessboard corners (N, 2) px (OpenCV convention: pixel centres at integers).

    Parameters
    ----------
    image:
        (H, W) grey image of any dtype (8-bit stretch or degrees C; the fit is polarity-free).
    corners:
        (cols * rows, 2) initial corners in board order, within about a pixel of the truth.
    cols, rows:
        Inner corners per row and per column.

    Returns
    -------
    (N, 2) refined corners; a corner whose window leaves the image or whose fit is not a
    saddle (or moves it more than ``max_shift_px``) keeps its input value.
    """
    from scipy.ndimage import gaussian_filter, map_coordinates

    cfg = cfg or SaddleConfig()
    c0 = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2:
        raise ValueError(f"refine_saddle: image must be (H, W), got shape {img.shape}")
    if c0.shape[0] != cols * rows:
        raise ValueError(f"refine_saddle: {c0.shape[0]} corners for a {cols}x{rows} board")
    spacing = _spacing_px(c0, cols, rows) if cols > 1 and rows > 1 else 4.0 * cfg.max_half_px
    half = int(np.clip(np.floor(0.3 * spacing), cfg.min_half_px, cfg.max_half_px))
    h, w = img.shape
    # Smooth only the board's bounding box (plus margin): cheap on 1280 x 1024 images.
    m = half + int(np.ceil(4 * cfg.smooth_sigma_px)) + 2
    x0, y0 = np.maximum(np.floor(c0.min(axis=0)).astype(int) - m, 0)
    x1, y1 = np.minimum(np.ceil(c0.max(axis=0)).astype(int) + m + 1, [w, h])
    sm = gaussian_filter(img[y0:y1, x0:x1], cfg.smooth_sigma_px, mode="nearest")
    offs, op = _fit_operator(half, half / 1.5)
    c = c0 - [x0, y0]
    ok = np.ones(len(c), bool)
    flat = cfg.flat_field and cols > 1 and rows > 1
    if flat:
        b0, d0, bg, dg = _level_fields(sm, c, cols, rows)
        flat = bool(np.all(b0 - d0 > 0))
    for _ in range(cfg.iterations):
        # Samples on a grid centred on the current estimate (bilinear on the smoothed image).
        pu = c[:, None, 0] + offs[None, :, 0]
        pv = c[:, None, 1] + offs[None, :, 1]
        vals = map_coordinates(sm, [pv.ravel(), pu.ravel()], order=1, mode="nearest").reshape(pu.shape)
        if flat:
            qu, qv = pu - (c0[:, 0] - x0)[:, None], pv - (c0[:, 1] - y0)[:, None]
            bright = b0[:, None] + bg[:, None, 0] * qu + bg[:, None, 1] * qv
            dark = d0[:, None] + dg[:, None, 0] * qu + dg[:, None, 1] * qv
            vals = (vals - dark) / (bright - dark)
        a, b, cc, d, e = (vals @ op[:5].T).T
        det = 4.0 * a * cc - b * b
        # A saddle has a negative Hessian determinant, and a real one is not lost in the noise:
        # its curvature across the window must be a fair share of the window's contrast.
        contrast = np.ptp(vals, axis=1)
        saddle = (det < 0) & (np.sqrt(np.abs(det)) * half**2 > 0.05 * contrast) & (contrast > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            su = (-2.0 * cc * d + b * e) / det
            sv = (b * d - 2.0 * a * e) / det
        step = np.stack([su, sv], axis=1)
        ok &= saddle & np.all(np.isfinite(step), axis=1)
        c = np.where(ok[:, None], c + np.where(np.isfinite(step), step, 0.0), c)
    out = c + [x0, y0]
    inside = (
        (out[:, 0] >= half) & (out[:, 0] <= w - 1 - half) & (out[:, 1] >= half) & (out[:, 1] <= h - 1 - half)
    )
    good = ok & inside & (np.linalg.norm(out - c0, axis=1) <= cfg.max_shift_px)
    return np.where(good[:, None], out, c0)
