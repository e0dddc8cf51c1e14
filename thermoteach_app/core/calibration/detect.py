"""Finding the chessboard's inner corners in RGB, thermal and 3D-sensor images.

Preprocessing (method notes, "Calibration with the copper-plastic chessboard"): percentile
stretch to 8 bit, optional removal of a slow heating gradient, CLAHE (clip 2, 8 x 8 tiles),
polarity chosen automatically (the board's plastic frame must come out bright) and inverted
when the first try fails; ``findChessboardCornersSB`` (NORMALIZE, EXHAUSTIVE, ACCURACY), falling
back to ``findChessboardCorners`` (adaptive threshold) plus ``cornerSubPix``; then every corner
is refined by a saddle-point fit on the source image (``subpixel.refine_saddle``: removes the
detectors' square-size-dependent scale bias). A failed view gets a reason a technician can act on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.subpixel import refine_saddle

OK = "ok"
NOT_FOUND = "not_found"
TOO_COLD = "too_cold"
BLURRED = "blurred"
OUTSIDE = "outside"

#: What a technician should do for each failure code.
ADVICE = {
    NOT_FOUND: "board not found: make sure the whole board is in view and lit (or heated)",
    TOO_COLD: "board too cold: thermal contrast {contrast:.1f} K is below {limit:.1f} K; heat the board",
    BLURRED: "image too blurred (edges {width:.1f} px wide, limit {limit:.1f} px): hold the board still "
    "or refocus",
    OUTSIDE: "board partly outside the image: move it towards the image centre",
}


@dataclass(frozen=True)
class DetectionConfig:
    """Parameters of the corner detection.

    Attributes
    ----------
    percentiles:
        Grey values at these percentiles map to 0 and 255 (stretch). Default (1, 99): robust
        to a few hot or dead pixels.
    remove_gradient:
        Subtract the slow heating gradient before stretching (thermal only). Default False:
        the plastic-copper contrast (about 10 K) dwarfs the gradient; switch it on for boards
        heated from one side.
    gradient_sigma_frac:
        Width of the Gaussian that estimates that gradient, as a fraction of the image width.
    clahe_clip, clahe_tiles:
        CLAHE clip limit 2 and 8 x 8 tiles (method notes).
    min_thermal_contrast_k:
        Below this robust temperature range (K) the board counts as too cold. Default 2 K:
        about 40 times the NETD, enough for sub-pixel corners.
    max_edge_width_px:
        A failed view whose sharpest edges are wider than this is reported as blurred. Default
        4 px (a sharp edge is 1 to 2 px wide).
    refine:
        ``"saddle"`` (default): the detector's corners are refined by a saddle-point fit on the
        source image (``subpixel.refine_saddle``); ``"none"`` keeps them. Reason: SB's corners
        carry a square-size-dependent scale bias that became 0.15 to 0.2 % of focal length
        and 1.5 to 2 mm of extrinsic translation (see ``subpixel``).
    """

    percentiles: tuple[float, float] = (1.0, 99.0)
    remove_gradient: bool = False
    gradient_sigma_frac: float = 0.25
    clahe_clip: float = 2.0
    clahe_tiles: int = 8
    min_thermal_contrast_k: float = 2.0
    max_edge_width_px: float = 4.0
    refine: str = "saddle"

    def __post_init__(self) -> None:
        if self.refine not in ("saddle", "none"):
            raise ValueError(f"DetectionConfig.refine must be 'saddle' or 'none', got {self.refine!r}")


@dataclass
class Detection:
    """The result of detecting the board in one image.

    Attributes
    ----------
    corners:
        (cols * rows, 2) float64 pixel coordinates in board order (row-major), or None.
    code:
        ``"ok"`` or one of ``not_found``, ``too_cold``, ``blurred``, ``outside``.
    reason:
        A sentence for the technician ("" when found).
    polarity:
        ``"normal"`` or ``"inverted"``: which way the 8-bit image went to the detector.
    method:
        detector/preprocessing that succeeded: ``"sb/plain"``, ``"sb_norm/clahe"`` (SB with
        NORMALIZE) or ``"classic/clahe"`` (findChessboardCorners + cornerSubPix).
    image_size:
        (width, height) in pixels.
    """

    corners: NDArray[np.float64] | None
    code: str
    reason: str
    image_size: tuple[int, int]
    polarity: str = ""
    method: str = ""

    @property
    def found(self) -> bool:
        return self.corners is not None


def to_uint8(image: NDArray, cfg: DetectionConfig, remove_gradient: bool = False) -> NDArray[np.uint8]:
    """Percentile-stretch a grey image (H, W) of any dtype (thermal: degrees C) to uint8."""
    img = np.asarray(image, dtype=np.float64)
    if remove_gradient:
        from scipy.ndimage import gaussian_filter

        slow = gaussian_filter(img, cfg.gradient_sigma_frac * img.shape[1], mode="nearest")
        img = img - slow
    finite = np.isfinite(img)
    if not finite.any():
        return np.zeros(img.shape, np.uint8)
    lo, hi = np.percentile(img[finite], cfg.percentiles)
    scale = 255.0 / max(hi - lo, 1e-9)
    return np.clip((np.where(finite, img, lo) - lo) * scale, 0, 255).astype(np.uint8)


def _grey(image: NDArray) -> NDArray:
    if image.ndim == 3:
        import cv2

        return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    if image.ndim != 2:
        raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {image.shape}")
    return image


def _sb(
    img8: NDArray[np.uint8], board: ChessboardModel, flags: int, coarse_px: int = 700
) -> NDArray[np.float64] | None:
    """findChessboardCornersSB; on images wider than ``coarse_px`` coarse to fine.

    The board is first found in a downscaled copy, then SB runs at full resolution on a crop
    around it (board plus 1.5 squares of margin): about 4 times faster on 1280 x 1024 images
    with the same corners. Any failure of that path falls back to the whole image.
    """
    import cv2

    h, w = img8.shape
    if w > coarse_px:
        f = coarse_px / w
        small = cv2.resize(img8, (coarse_px, int(round(h * f))), interpolation=cv2.INTER_AREA)
        ok, c = cv2.findChessboardCornersSB(small, board.pattern_size, flags=cv2.CALIB_CB_EXHAUSTIVE)
        if ok:
            c = (c.reshape(-1, 2) + 0.5) / f - 0.5
            g = c.reshape(board.rows, board.cols, 2)
            sq = float(np.median(np.linalg.norm(np.diff(g, axis=1), axis=-1)))
            x0, y0 = np.floor(c.min(axis=0) - 1.5 * sq - 4).astype(int)
            x1, y1 = np.ceil(c.max(axis=0) + 1.5 * sq + 4).astype(int)
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
            crop = np.ascontiguousarray(img8[y0:y1, x0:x1])
            ok, corners = cv2.findChessboardCornersSB(crop, board.pattern_size, flags=flags)
            if ok:
                return corners.reshape(-1, 2).astype(np.float64) + [x0, y0]
    ok, corners = cv2.findChessboardCornersSB(img8, board.pattern_size, flags=flags)
    return corners.reshape(-1, 2).astype(np.float64) if ok else None


def _classic(img8: NDArray[np.uint8], board: ChessboardModel) -> NDArray[np.float64] | None:
    import cv2

    ok, corners = cv2.findChessboardCorners(img8, board.pattern_size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH)
    if not ok:
        return None
    c = corners.reshape(board.rows, board.cols, 2)
    spacing = float(np.median(np.linalg.norm(np.diff(c, axis=1), axis=-1)))
    win = int(np.clip(spacing / 3, 2, 11))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-3)
    c = cv2.cornerSubPix(img8, np.ascontiguousarray(corners, np.float32), (win, win), (-1, -1), crit)
    return c.reshape(-1, 2).astype(np.float64)


def _stages(img8: NDArray[np.uint8], cfg: DetectionConfig) -> list[tuple[str, NDArray[np.uint8], str]]:
    """(name, image, detector) in the order tried.

    The plain stretch goes first: on simulated frames CLAHE's tile-wise mapping moved SB corners
    by about 0.1 px (RMS 0.15 px against 0.05 px), and NORMALIZE (histogram equalization) made
    SB miss a small board on a dark background. CLAHE with NORMALIZE, then the classic detector,
    are the fallbacks for weak real contrast.
    """
    import cv2

    clahe = cv2.createCLAHE(clipLimit=cfg.clahe_clip, tileGridSize=(cfg.clahe_tiles, cfg.clahe_tiles))
    eq = clahe.apply(img8)
    return [("plain", img8, "sb"), ("clahe", eq, "sb_norm"), ("clahe", eq, "classic")]


def _run(stage: str, im: NDArray[np.uint8], board: ChessboardModel) -> NDArray[np.float64] | None:
    import cv2

    exhaustive = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    if stage == "sb":
        return _sb(im, board, exhaustive)
    if stage == "sb_norm":
        return _sb(im, board, exhaustive | cv2.CALIB_CB_NORMALIZE_IMAGE)
    return _classic(im, board)


def _bilinear(img: NDArray, uv: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.ndimage import map_coordinates

    return map_coordinates(img.astype(np.float64), [uv[:, 1], uv[:, 0]], order=1, mode="nearest")


def canonical_order(corners: NDArray[np.float64], img8: NDArray[np.uint8], board: ChessboardModel) -> NDArray:
    """Put detected corners (N, 2) into the board's own order.

    Keeps the orderings whose board x, y axes appear right-handed in the image (a board seen
    from the front), and among those the one whose copper squares (dark in ``img8``) have the
    board's parity. The second test decides only when ``board.orientation_unique``.
    """
    g = corners.reshape(board.rows, board.cols, 2)
    candidates = [g, g[::-1, ::-1], g[:, ::-1], g[::-1, :]]

    def handed(c: NDArray) -> bool:
        ex, ey = c[0, -1] - c[0, 0], c[-1, 0] - c[0, 0]
        return bool(ex[0] * ey[1] - ex[1] * ey[0] > 0)

    good = [c for c in candidates if handed(c)] or [g]
    if not board.orientation_unique or len(good) == 1:
        return good[0].reshape(-1, 2)
    # Interior square between corners (r, c) and (r + 1, c + 1) is square (c + 1, r + 1).
    centres = 0.25 * (good[0][:-1, :-1] + good[0][1:, :-1] + good[0][:-1, 1:] + good[0][1:, 1:])
    r, c = np.mgrid[0 : board.rows - 1, 0 : board.cols - 1]
    vals = _bilinear(img8, centres.reshape(-1, 2))
    copper = ((r + c).ravel() % 2) == board.copper_parity
    first_ok = vals[copper].mean() < vals[~copper].mean()
    return (good[0] if first_ok else good[1]).reshape(-1, 2)


def _edge_width_px(img8: NDArray[np.uint8]) -> float:
    """Robust width of the sharpest edges: contrast / strongest gradient (pixels)."""
    import cv2

    f = img8.astype(np.float32)
    gx = cv2.Sobel(f, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(f, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    mag = np.sqrt(gx * gx + gy * gy).ravel()
    k = max(20, mag.size // 2000)
    top = float(np.mean(np.partition(mag, -k)[-k:]))
    lo, hi = np.percentile(f, [0.5, 99.5])
    return float((hi - lo) / max(top, 1e-9))


def _touches_border(img8: NDArray[np.uint8]) -> bool:
    """True when the largest bright blob (the lit or heated board) reaches the image border."""
    import cv2

    _, mask = cv2.threshold(img8, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    # Opening keeps solid regions (the board's frame is >= 10 px wide) and drops noise and texture.
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return False
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[k, cv2.CC_STAT_AREA] < 0.01 * img8.size:
        return False
    x, y, w, h = (stats[k, i] for i in range(4))
    return bool(x == 0 or y == 0 or x + w >= img8.shape[1] or y + h >= img8.shape[0])


def _detect_8bit(
    img8: NDArray[np.uint8],
    board: ChessboardModel,
    cfg: DetectionConfig,
    size: tuple[int, int],
    source: NDArray | None = None,
) -> Detection:
    """Detect in the 8-bit stretch ``img8``; refine the corners on ``source`` (H, W) (default ``img8``)."""
    # The plastic frame (quiet zone) must be bright: a board on a dark background leaves the
    # median dark. Try the likelier polarity first.
    inverted_first = float(np.median(img8)) > 127.5
    for prep, im, detector in _stages(img8, cfg):
        for inverted in (inverted_first, not inverted_first):
            im_p = 255 - im if inverted else im
            corners = _run(detector, im_p, board)
            if corners is not None:
                polarity = "inverted" if inverted else "normal"
                method = f"{detector}/{prep}"
                corners = canonical_order(corners, im_p, board)
                if cfg.refine == "saddle":
                    # The source keeps the full radiometric/grey resolution; NaN pixels would spread.
                    src = img8 if source is None or not np.all(np.isfinite(source)) else source
                    corners = refine_saddle(src, corners, board.cols, board.rows)
                    method += "+saddle"
                return Detection(corners, OK, "", size, polarity, method)
    plain = 255 - img8 if inverted_first else img8
    if _touches_border(plain):
        return Detection(None, OUTSIDE, ADVICE[OUTSIDE], size)
    width = _edge_width_px(img8)
    if width > cfg.max_edge_width_px:
        return Detection(
            None, BLURRED, ADVICE[BLURRED].format(width=width, limit=cfg.max_edge_width_px), size
        )
    return Detection(None, NOT_FOUND, ADVICE[NOT_FOUND], size)


def detect_rgb(image: NDArray, board: ChessboardModel, cfg: DetectionConfig | None = None) -> Detection:
    """Detect the board in a colour (H, W, 3) RGB or grey (H, W) image of any integer dtype."""
    cfg = cfg or DetectionConfig()
    grey = _grey(np.asarray(image))
    size = (int(grey.shape[1]), int(grey.shape[0]))
    return _detect_8bit(to_uint8(grey, cfg), board, cfg, size, grey)


def thermal_contrast_k(thermal_c: NDArray) -> float:
    """Robust temperature range (K) of a radiometric frame: 99th minus 1st percentile."""
    t = np.asarray(thermal_c, dtype=np.float64)
    t = t[np.isfinite(t)]
    if t.size == 0:
        return 0.0
    lo, hi = np.percentile(t, [1.0, 99.0])
    return float(hi - lo)


def detect_thermal(
    thermal_c: NDArray, board: ChessboardModel, cfg: DetectionConfig | None = None
) -> Detection:
    """Detect the board in a radiometric thermal frame (H, W), degrees Celsius."""
    cfg = cfg or DetectionConfig()
    t = np.asarray(thermal_c)
    if t.ndim != 2:
        raise ValueError(f"thermal frame must be (H, W), got shape {t.shape}")
    size = (int(t.shape[1]), int(t.shape[0]))
    contrast = thermal_contrast_k(t)
    if contrast < cfg.min_thermal_contrast_k:
        reason = ADVICE[TOO_COLD].format(contrast=contrast, limit=cfg.min_thermal_contrast_k)
        return Detection(None, TOO_COLD, reason, size)
    return _detect_8bit(to_uint8(t, cfg, cfg.remove_gradient), board, cfg, size, t)
