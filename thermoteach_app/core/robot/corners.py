"""Sharp corners of a stroke, found from its contact points and kept sharp.

A finger drawing a zigzag or a polyline turns on the spot; the estimator samples the stroke
every few millimetres (5 mm at 50 mm/s and 10 Hz), so the samples seldom fall on the corner and
the straight move between the last sample before it and the first after it cuts it: by 2.4 mm
at a 118 degree turn with samples 5 and 2.4 mm either side (the stroke corpus,
``bench/bench_stroke_corpus.py``), more at 80 mm/s. Smoothing across the corner and a spline
through it cut it further. Here a corner is where two straight runs of points meet at a large
angle; its vertex is where the two lines fitted to the runs meet. The planner smooths and
interpolates each side on its own and passes through the vertex
(:mod:`~thermoteach_app.core.robot.planner`).

A corner is only taken where the evidence is clear, so that a curve is never made polygonal:

* each side is a run of at least ``min_points`` points over at least ``min_side_m`` (up to
  ``max_side_m`` is fitted), whose points all lie within ``max_residual_m`` of its fitted line
  (a 10 mm chord of a 20 mm radius arc bows by 0.6 mm, the estimator's jitter is about
  0.3 mm on a line);
* the lines turn by at least ``min_turn_rad`` (60 degrees; the corpus's sharpest corner is a
  30 degree "V", a 150 degree turn, its zigzag turns 106-118 degrees, its polylines 90 and 135;
  a gentler bend is left to the smoothing, which cuts it by little);
* each side is straighter than a circle through both runs would be (the bow of a run of
  length L on a circle that turns by the corner's angle over the distance D between the runs'
  middles is L^2 phi / (8 D); the fitted line's residual must stay under ``straightness``
  times 2/3 of it): the inner turns of a spiral, sampled every 5 mm, look like corners
  otherwise;
* the turn is at the corner: the steps within the two sides turn, in the corner's sense,
  by less than ``max_side_turn`` (a quarter) of the corner's angle in all (on a 20 mm radius
  sampled every 5 mm each step turns 14 degrees the same way; on a corner's straight sides the
  steps scatter about zero);
* the lines meet (their closest points at most ``max_skew_m`` apart) ahead of the last point
  of the first run and behind the first point of the second, within ``max_reach_m`` of both
  and within ``max_cut_m`` (3 mm) of the polyline through the points around the corner.

At most one point between the two runs (the estimator's point on the rounded corner) is left
out, and only with a point more than ``min_points`` on each side; the vertex replaces it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class CornerConfig:
    """Thresholds of :func:`find_corners` (see the module docstring)."""

    min_turn_rad: float = float(np.radians(60.0))
    min_side_m: float = 0.006
    max_side_m: float = 0.015
    min_points: int = 3
    max_residual_m: float = 0.0008
    max_skew_m: float = 0.002
    max_reach_m: float = 0.008
    straightness: float = 0.7
    max_cut_m: float = 0.003
    max_side_turn: float = 0.25

    def __post_init__(self) -> None:
        for name in (
            "min_turn_rad",
            "min_side_m",
            "max_side_m",
            "max_residual_m",
            "max_skew_m",
            "max_reach_m",
            "straightness",
            "max_cut_m",
            "max_side_turn",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ValueError(f"CornerConfig.{name} must be a positive finite number, got {v!r}")
        if not (isinstance(self.min_points, int) and self.min_points >= 2):
            raise ValueError(f"CornerConfig.min_points must be an integer >= 2, got {self.min_points!r}")


DEFAULT_CORNERS = CornerConfig()


@dataclass(frozen=True)
class Corner:
    """One corner: the vertex, and the points on either side of it.

    Attributes
    ----------
    vertex:
        (3,) where the two fitted lines meet (the midpoint of their closest points).
    last_before, first_after:
        Index of the last point of the run before the corner and of the first point after it
        (``first_after - last_before`` is 1, or 2 where one point on the rounded corner is
        replaced by the vertex).
    turn_rad:
        The angle between the two lines' directions.
    """

    vertex: F64
    last_before: int
    first_after: int
    turn_rad: float


def _fit_line(p: F64) -> tuple[F64, F64, float]:
    """Centroid, unit direction (from the first point toward the last) and largest residual."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    d = vt[0]
    if (p[-1] - p[0]) @ d < 0:
        d = -d
    rel = p - c
    res = np.linalg.norm(rel - np.outer(rel @ d, d), axis=1)
    return c, d, float(res.max())


def _run(s: F64, start: int, step: int, cfg: CornerConfig) -> NDArray[np.int64] | None:
    """Indices of a side run from ``start`` going ``step`` (+1/-1), up to ``max_side_m`` long."""
    n = s.size
    idx = [start]
    j = start + step
    while 0 <= j < n and abs(s[j] - s[start]) <= cfg.max_side_m:
        idx.append(j)
        j += step
    out = np.array(idx[::step], dtype=np.int64)  # increasing
    if out.size < cfg.min_points or abs(s[out[-1]] - s[out[0]]) < cfg.min_side_m:
        return None
    return out


def _meet(ca: F64, da: F64, cb: F64, db: F64) -> tuple[F64, float] | None:
    """Midpoint of the closest points of two lines and their distance (None if parallel)."""
    w = ca - cb
    b = float(da @ db)
    den = 1.0 - b * b
    if den < 1e-9:
        return None
    d, e = float(da @ w), float(db @ w)
    ta = (b * e - d) / den
    tb = (e - b * d) / den
    pa, pb = ca + ta * da, cb + tb * db
    return 0.5 * (pa + pb), float(np.linalg.norm(pa - pb))


def _polyline_distance(q: F64, poly: F64) -> float:
    """Distance of a point (3,) from a polyline (K, 3)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    den = np.maximum(np.sum(ab * ab, axis=1), 1e-24)
    u = np.clip(np.sum((q - a) * ab, axis=1) / den, 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + u[:, None] * ab - q, axis=1)))


def _candidate(p: F64, s: F64, a: int, b: int, cfg: CornerConfig) -> tuple[Corner, float] | None:
    """The corner between run ending at ``a`` and run starting at ``b``, and its fit score."""
    ra, rb = _run(s, a, -1, cfg), _run(s, b, +1, cfg)
    if ra is None or rb is None:
        return None
    if b - a > 1 and min(ra.size, rb.size) <= cfg.min_points:
        return None  # leaving a point out needs a point more on each side
    ca, da, ea = _fit_line(p[ra])
    cb, db, eb = _fit_line(p[rb])
    if max(ea, eb) > cfg.max_residual_m:
        return None
    turn = float(np.arccos(np.clip(da @ db, -1.0, 1.0)))
    if turn < cfg.min_turn_rad:
        return None
    # a curve of the same turn: on a circle whose runs' middles lie D apart along it and turn
    # by phi, a run of length L bows by L^2 phi / (8 D) (the fitted line's largest residual
    # about 2/3 of that); a corner's sides must be straighter by ``straightness``
    between = 0.5 * (s[rb[0]] + s[rb[-1]]) - 0.5 * (s[ra[0]] + s[ra[-1]])
    for run, err in ((ra, ea), (rb, eb)):
        length = float(s[run[-1]] - s[run[0]])
        if err > cfg.straightness * (2.0 / 3.0) * length**2 * turn / (8.0 * between):
            return None
    # the turn happens at the corner, not along its sides: on a curve each side's own steps
    # turn the same way as the corner (an arc of radius 20 mm sampled every 5 mm: 14 degrees a
    # step), on a corner they scatter about zero
    axis = np.cross(da, db)
    axis /= np.linalg.norm(axis)
    inside = 0.0
    for run in (ra, rb):
        u = np.diff(p[run], axis=0)
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
        inside += float(np.sum(np.arctan2(np.cross(u[:-1], u[1:]) @ axis, np.sum(u[:-1] * u[1:], axis=1))))
    if inside > cfg.max_side_turn * turn:
        return None
    met = _meet(ca, da, cb, db)
    if met is None or met[1] > cfg.max_skew_m:
        return None
    v = met[0]
    # ahead of the first run's last point, behind the second run's first, within reach of both
    ahead, behind = float((v - p[a]) @ da), float((p[b] - v) @ db)
    tol = cfg.max_residual_m
    if ahead < -tol or behind < -tol:
        return None
    if np.linalg.norm(v - p[a]) > cfg.max_reach_m or np.linalg.norm(v - p[b]) > cfg.max_reach_m:
        return None
    # the samples cut a true corner by little (2.4 mm at a 118 degree turn sampled 5 and 2.4 mm
    # from it); a vertex further from them is two lines of a curve meeting far outside it
    # (3 mm: also the distance from the recorded points that ``check`` allows)
    # nor further than a corner anywhere in the gap between the runs could be: a vertex that
    # sees a chord of length g under the interior angle pi - turn lies at most
    # (g / 2) tan(turn / 2) from it (inscribed angles), plus the sides' residual
    cut = _polyline_distance(v, p[a : b + 1])
    gap = float(np.linalg.norm(p[b] - p[a]))
    if cut > min(cfg.max_cut_m, 0.5 * gap * np.tan(turn / 2) + max(ea, eb)):
        return None
    return Corner(v, a, b, turn), max(ea, eb)


def find_corners(positions_m: ArrayLike, config: CornerConfig = DEFAULT_CORNERS) -> list[Corner]:
    """The sharp corners of a stroke's points (M, 3) in travel order, in order along it.

    Every gap between consecutive points, and every point (left out), is tried as a corner;
    of overlapping candidates one that leaves no point out is preferred, then the one whose
    sides fit their lines best, so each corner is found once. Corners share no points: a side run may be another corner's side, but the
    points between runs are never another corner's.
    """
    p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
    n = p.shape[0]
    if n < 2 * config.min_points:
        return []
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    found: list[tuple[float, Corner]] = []
    for a in range(n - 1):
        for b in (a + 1, a + 2):
            if b < n:
                c = _candidate(p, s, a, b, config)
                if c is not None:
                    found.append((b - a, c[1], c[0]))
    # no point left out where the sides fit without leaving one out, then the straightest sides
    found.sort(key=lambda x: (x[0], x[1]))
    chosen: list[Corner] = []
    for _, _, c in found:
        # the same corner seen from a neighbouring gap: its vertex is near, or the gaps touch
        if any(
            np.linalg.norm(c.vertex - o.vertex) < config.min_side_m
            or not (c.first_after <= o.last_before or c.last_before >= o.first_after)
            for o in chosen
        ):
            continue
        chosen.append(c)
    return sorted(chosen, key=lambda c: c.last_before)
