"""Classical hand/object segmentation from temperature, colour and geometry.

Cues (each alone fails somewhere, together they hold on the simulated cell):

* Geometry: the sensor and the object are static, so every depth pixel has a background range
  (the farthest range the pixel has shown so far: the hand only ever comes *in front* of the
  surface). A point well in front of it (``height_far_m``) is hand whatever its colour.
* Colour: skin in YCrCb (Cr 135-180, Cb 80-130, not too dark), a classic skin-tone box. Wood is
  skin-coloured too, so colour is only trusted together with another cue.
* Temperature: skin shows about 33 C; the hottest trace (skin on wood: about 30.6 C, on ABS
  29.5 C) stays below ``skin_min_c``.

A point is hand if it is far in front of the background, or slightly in front of it
(``height_near_m``, above the depth noise) and skin-coloured or warm, or skin-coloured and warm.
Isolated hand points (depth outliers) are dropped; then the hand grows through the points
that are skin-coloured, warm or in front of the background and linked to it by steps of at most
``grow_radius_m``: pixels the forearm covers in every frame have no background yet, and the
thermal camera does not see half of the hand (or sees past its edges). A grown part with no
point far in front of its background (pixels the hand covered since the first frame have the
hand itself as their background) is hand when it stands out of the surface seen around it,
once some part of the hand is seen in front of its background (not in the first frames). A skin-coloured object
(wood) defeats this growth (the hand would swallow the object): use another segmentation
there (``truth`` in simulation, the learned one on real data).
Everything else with a valid depth is object (the classical method does not tell the object
from the table; the estimator only looks near the finger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud, Label


@dataclass(frozen=True)
class ClassicalSegmentationConfig:
    """Thresholds of the classical segmentation.

    Attributes
    ----------
    skin_min_c:
        Apparent temperature above which a point may be skin, degrees Celsius. Default 31.5 C:
        between the hottest residual trace of a 33 C finger (30.6 C on wood) and the skin itself.
    cr_range, cb_range:
        Skin box in YCrCb (8-bit, ITU-R BT.601): Cr 135-180, Cb 80-130 covers light to dark
        skin tones under white light.
    min_luma:
        Darker pixels carry no usable chroma: Y below 40 is never skin-coloured.
    height_far_m:
        A point this far in front of the background surface (along its ray) is hand. Default
        8 mm: a finger is 15 to 20 mm thick, the depth noise is 0.15 mm.
    height_near_m:
        A point at least this far in front of the background is hand if it is skin-coloured or
        warm. Default 1.5 mm: ten times the depth noise; a flat trace has zero height.
    grow_radius_m:
        The hand grows through skin-coloured or raised points linked to it by steps of at most
        this: 3 mm (2.6 point spacings at half resolution, 1.3 at quarter resolution).
    denoise_radius_m, min_hand_neighbours:
        A hand point with fewer than this many other hand points within the radius is noise
        (a depth outlier far away on the table) and goes back to object: 4 mm and 4 (a finger
        is 16 mm wide; even a quarter-resolution cloud, 2.3 mm spacing, has about 9 points in
        that disc).
    surround_margin_m, group_radius_m, min_component_points:
        Candidate hand components with no point far in front of their pixels' background (the
        background itself may be the hand: pixels the forearm or the hovering finger covered
        since the first frame never showed the surface) are grouped by steps of at most
        ``group_radius_m`` (8 mm, half a finger's width: at a quarter resolution a finger falls
        apart into pieces of 1 to 5 points at the growth's 3 mm); a group of at least
        ``min_component_points`` points (10) is still hand when it stands ``height_far_m`` in
        front of the surface around it: a plane fitted to the other points seen within
        ``surround_margin_m`` (15 mm) of its bounding box in the image. A phantom (the hand's
        colour and heat seen by the offset cameras on the table) lies in that surface.
    max_group_extent_m:
        Groups larger than this (bounding-box diagonal, 100 mm: a finger and its knuckles) are
        not tested: a whole hand and forearm without a background (the first frames of a
        stream) has no one plane around it, and a partly labelled hand gave false touches.
    """

    skin_min_c: float = 31.5
    cr_range: tuple[float, float] = (135.0, 180.0)
    cb_range: tuple[float, float] = (80.0, 130.0)
    min_luma: float = 40.0
    height_far_m: float = 0.008
    height_near_m: float = 0.0015
    grow_radius_m: float = 0.003
    denoise_radius_m: float = 0.004
    min_hand_neighbours: int = 4
    surround_margin_m: float = 0.015
    group_radius_m: float = 0.008
    max_group_extent_m: float = 0.1
    min_component_points: int = 10

    def __post_init__(self) -> None:
        if not 0 < self.height_near_m < self.height_far_m:
            raise ValueError(
                f"ClassicalSegmentationConfig: need 0 < height_near_m < height_far_m, got "
                f"{self.height_near_m}, {self.height_far_m}"
            )
        for name in ("cr_range", "cb_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"ClassicalSegmentationConfig.{name} must be (low, high), got {(lo, hi)}")


def skin_colour_mask(
    rgb: NDArray[np.uint8],
    cr_range: tuple[float, float] = (135.0, 180.0),
    cb_range: tuple[float, float] = (80.0, 130.0),
    min_luma: float = 40.0,
) -> NDArray[np.bool_]:
    """Which colours are skin-toned: a box in YCrCb (BT.601, 8-bit).

    Parameters
    ----------
    rgb:
        (N, 3) uint8 colours, RGB order.

    Returns
    -------
    (N,) bool.
    """
    c = np.asarray(rgb, dtype=np.float64).reshape(-1, 3)
    y = 0.299 * c[:, 0] + 0.587 * c[:, 1] + 0.114 * c[:, 2]
    cr = (c[:, 0] - y) * 0.713 + 128.0
    cb = (c[:, 2] - y) * 0.564 + 128.0
    return (
        (y >= min_luma)
        & (cr >= cr_range[0])
        & (cr <= cr_range[1])
        & (cb >= cb_range[0])
        & (cb <= cb_range[1])
    )


class BackgroundModel:
    """Per depth pixel, the farthest range (distance from the sensor, metres) seen so far.

    Valid for a static sensor and object: a hand can only shorten a pixel's range. Pixels not
    seen yet have no background (NaN).
    """

    def __init__(self) -> None:
        self._range = np.full(0, np.nan)

    def _ensure_size(self, n: int) -> None:
        if n > self._range.size:
            grown = np.full(max(n, 2 * self._range.size), np.nan)
            grown[: self._range.size] = self._range
            self._range = grown

    def height(self, cloud: FusedCloud) -> NDArray[np.float64]:
        """(N,) how far each point lies in front of the background along its ray, metres (NaN: unknown)."""
        if len(cloud) == 0:
            return np.empty(0)
        self._ensure_size(int(cloud.pixel_index.max()) + 1)
        return self._range[cloud.pixel_index] - np.linalg.norm(cloud.xyz, axis=1)

    def update(self, cloud: FusedCloud) -> None:
        """Fold a frame's ranges into the model (keeps the farthest per pixel)."""
        if len(cloud) == 0:
            return
        self._ensure_size(int(cloud.pixel_index.max()) + 1)
        r = np.linalg.norm(cloud.xyz, axis=1)
        cur = self._range[cloud.pixel_index]
        self._range[cloud.pixel_index] = np.where(np.isfinite(cur), np.maximum(cur, r), r)


class ClassicalSegmenter:
    """Classical segmentation of one stream; keeps the stream's background model.

    Call it on each frame's cloud in order: ``labels = segmenter(cloud)``.
    """

    def __init__(self, config: ClassicalSegmentationConfig | None = None) -> None:
        self.config = config or ClassicalSegmentationConfig()
        self.background = BackgroundModel()

    def __call__(self, cloud: FusedCloud) -> NDArray[np.int8]:
        cfg = self.config
        n = len(cloud)
        labels = np.full(n, int(Label.OBJECT), dtype=np.int8)
        if n == 0:
            return labels
        self.background.update(cloud)
        height = self.background.height(cloud)
        known = np.isfinite(height)
        far = known & (height >= cfg.height_far_m)
        near = known & (height >= cfg.height_near_m)
        skin = cloud.rgb_valid & skin_colour_mask(cloud.rgb, cfg.cr_range, cfg.cb_range, cfg.min_luma)
        with np.errstate(invalid="ignore"):
            warm = cloud.thermal_valid & (cloud.temperature_c >= cfg.skin_min_c)
        hand = far | (near & (skin | warm)) | (skin & warm)
        hand = _denoise(cloud.xyz, hand, cfg.denoise_radius_m, cfg.min_hand_neighbours)
        grow_through = skin | warm | near
        hand, pending = _grow(cloud.xyz, hand, grow_through, cfg.grow_radius_m, far)
        if pending.any() and hand.any():
            # a part of a hand seen in front of its background (not in the first frames of a
            # stream, where the background is the hand itself and a partly found hand gave
            # false touches): its other parts may lie where the background is the hand
            hand |= _standing_out(cloud.xyz, pending, hand | pending | grow_through, cfg)
        labels[hand] = int(Label.HAND)
        return labels


def _denoise(
    xyz: NDArray[np.float64], hand: NDArray[np.bool_], radius_m: float, min_neighbours: int
) -> NDArray[np.bool_]:
    """Drop hand points with fewer than ``min_neighbours`` other hand points within ``radius_m``."""
    from scipy.spatial import cKDTree

    idx = np.flatnonzero(hand)
    if len(idx) == 0:
        return hand
    counts = cKDTree(xyz[idx]).query_ball_point(xyz[idx], radius_m, return_length=True) - 1
    out = hand.copy()
    out[idx[counts < min_neighbours]] = False
    return out


def _components(points_m: NDArray[np.float64], radius_m: float) -> NDArray[np.int32]:
    """(N,) component of each point in the graph linking points closer than ``radius_m``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points_m)
    pairs = cKDTree(points_m).query_pairs(radius_m, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def _standing_out(
    xyz: NDArray[np.float64],
    pending: NDArray[np.bool_],
    candidates: NDArray[np.bool_],
    cfg: ClassicalSegmentationConfig,
) -> NDArray[np.bool_]:
    """The hand among candidate components with no point in front of their pixels' background.

    Such components (``pending``) are grouped by steps of at most ``group_radius_m`` (a finger
    seen at a low resolution or at a steep angle falls apart into pieces of a few points at
    the growth's 3 mm). A group of at least ``min_component_points`` points, at most
    ``max_group_extent_m`` across, whose 90th
    percentile of height above the surface around it (:func:`surface_heights`) reaches
    ``height_far_m`` stands out: its points at least ``height_near_m`` in front of that
    surface are hand, and the group's points within ``grow_radius_m`` of them (the tip's
    underside, touching), and every other point seen around it at least ``height_far_m`` in
    front of the surface (the hand's parts neither skin-coloured nor warm, as the background
    rule takes them). A phantom lies in the surface and stands out of nothing.
    """
    from scipy.spatial import cKDTree

    out = np.zeros(len(xyz), dtype=bool)
    idx = np.flatnonzero(pending)
    group = _components(xyz[idx], cfg.group_radius_m)
    big = np.flatnonzero(np.bincount(group) >= cfg.min_component_points)
    if not len(big):
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = xyz[:, :2] / xyz[:, 2:3]  # once for all groups
    for g in big:
        members = idx[group == g]
        if np.linalg.norm(np.ptp(xyz[members], axis=0)) > cfg.max_group_extent_m:
            continue  # a whole hand and forearm (the first frames): no one plane lies around it
        plane = surface_plane(xyz, members, candidates, cfg.surround_margin_m, uv)
        if plane is None:
            continue
        centre, normal, box = plane
        height = (xyz[members] - centre) @ normal
        if np.percentile(height, 90) < cfg.height_far_m:
            continue
        up = height >= cfg.height_near_m
        near_up = cKDTree(xyz[members[up]]).query(xyz[members], distance_upper_bound=cfg.grow_radius_m)[0]
        out[members[np.isfinite(near_up)]] = True
        # as ``height_far_m`` in front of the background: far in front of the surface is hand
        # whatever its colour (the hand's shadowed, cooler parts beside the group)
        out[box[(xyz[box] - centre) @ normal >= cfg.height_far_m]] = True
    return out


def surface_plane(
    xyz: NDArray[np.float64],
    members: NDArray[np.intp],
    candidates: NDArray[np.bool_],
    margin_m: float,
    uv: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]] | None:
    """The plane of the surface seen around points ``members``: (point, unit normal, the points it saw).

    A plane fitted (least squares, refitted once on the points within 2 mm of the first fit)
    to the points that are not ``candidates`` inside the members' bounding box in the image
    (directions from the sensor at the origin), grown by ``margin_m`` at their depth: the
    surface around lies behind them, at any depth. The normal faces the sensor. Returns also
    the indices of the non-candidate points in the box; None when fewer than 10. Sensor frame,
    metres. ``uv``: the points' ``x/z, y/z`` if already computed.
    """
    pts = xyz[members]
    if uv is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = xyz[:, :2] / xyz[:, 2:3]
    grow = margin_m / max(float(np.median(pts[:, 2])), 1e-6)
    lo, hi = uv[members].min(axis=0) - grow, uv[members].max(axis=0) + grow
    box = np.flatnonzero(np.all((uv >= lo) & (uv <= hi), axis=1) & ~candidates & (xyz[:, 2] > 0))
    if len(box) < 10:
        return None
    around = xyz[box]
    for _ in range(2):
        centre = around.mean(axis=0)
        _, _, vt = np.linalg.svd(around - centre, full_matrices=False)
        normal = vt[2]
        if np.dot(normal, -centre) < 0:
            normal = -normal  # toward the sensor
        dist = (around - centre) @ normal
        keep = np.abs(dist) <= 0.002
        if keep.sum() < 10 or keep.all():
            break
        around = around[keep]
    return centre, normal, box


def surface_heights(
    xyz: NDArray[np.float64],
    members: NDArray[np.intp],
    candidates: NDArray[np.bool_],
    margin_m: float,
) -> NDArray[np.float64] | None:
    """Height of points ``members`` in front of the surface seen around them (:func:`surface_plane`), metres."""
    plane = surface_plane(xyz, members, candidates, margin_m)
    if plane is None:
        return None
    centre, normal, _ = plane
    return (xyz[members] - centre) @ normal


def _grow(
    xyz: NDArray[np.float64],
    seed: NDArray[np.bool_],
    allowed: NDArray[np.bool_],
    radius_m: float,
    raised: NDArray[np.bool_],
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Grow ``seed`` through the ``allowed`` points linked to it by steps of at most ``radius_m``.

    One connected-components pass over the graph of seed and allowed points (3D, metres). Only
    components holding a ``raised`` point (far in front of the background) are hand: a "hand"
    lying flat in a static surface is a phantom (the hand's colour and heat seen by the offset
    cameras on the table where the 3D sensor has no depth for the hand). Returns the hand and
    the points of the seeded components without a raised point (``pending``: a pixel's
    background can be the hand itself, where the hand covered it since the first frame;
    :func:`_standing_out` looks at the surface around them).
    """
    idx = np.flatnonzero(seed | allowed)
    n_seed = int(seed.sum())
    if n_seed == 0:
        return seed, seed.copy()
    comp = _components(xyz[idx], radius_m)
    k = int(comp.max()) + 1
    seeded = np.zeros(k, dtype=bool)
    seeded[comp[seed[idx]]] = True
    lifted = np.zeros(k, dtype=bool)
    lifted[comp[raised[idx]]] = True
    out = np.zeros_like(seed)
    out[idx[(seeded & lifted)[comp]]] = True
    pending = np.zeros_like(seed)
    pending[idx[(seeded & ~lifted)[comp]]] = True
    return out, pending
