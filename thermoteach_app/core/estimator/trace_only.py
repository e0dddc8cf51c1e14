"""A contact path from the heat trace alone, for a stroke whose fingertip the 3D sensor never saw.

The estimator's touch and anchors come from the fingertip fitted over the surface
(:mod:`~thermoteach_app.core.estimator.fingertip`). Where the 3D sensor never sees the tip (the
hand between it and the finger, or the finger in the depth's shadow of a forearm held high:
the simulated cell 35 degrees off the normal with the hand leaning across the stroke), no touch
is found, yet the thermal camera sees the trace the finger left once the hand has moved on.
"Fresh heat appearing where the finger was" is then the only evidence of the touch, and this
module reads the contact path from it:

1. Per depth pixel (the sensor and the object are static), the object's own temperature is the
   lowest seen there so far (a warm object stays a warm object: only a rise counts); a pixel
   hidden until it is first seen starts from the object's median temperature in that frame.
2. A pixel is *fresh heat* from the first frame in which it reads at least ``rise_k`` (1 K,
   20 times the thermal camera's noise) above that baseline; its time of first heat and its
   position are kept. A pixel that falls back under ``reset_k`` (0.25 K) was not a trace (the
   silhouette of a moving hand passing over it in the thermal image; a trace takes seconds to
   cool) and is forgotten. It must still be ``keep_k`` (0.3 K) above its baseline the last
   time it is seen, and have cooled to at most ``cooled_fraction`` (0.8) of its peak excess by
   then: a trace cools, skin stays warm (a hand or forearm the segmentation called object).
   Only points on the surface count: a point more than ``surface_tolerance_m`` nearer the
   sensor than the farthest its pixel has seen is something in front of the object; nor are
   object pixels within ``hand_margin_px`` of a hand pixel read (the hand's silhouette in the
   thermal image spills skin temperature onto the object next to it).
3. The pixels are grouped by the frame of their first heat; each group of at least
   ``min_points`` gives one contact point, the excess-weighted centroid of its points (the
   heat is highest on the track's centre line and falls off across it), at that frame's time.
   (A stretch of trace a palm uncovers at once when it lifts gives one point: the path has a
   gap there, which the planner bridges straight.)
   Of a frame's fresh heat only one connected cluster (pixels linked within ``link_m``) is
   taken, the one with the most excess within ``max_jump_m`` of the path so far: object
   pixels along the silhouette of the hand or of a forearm held over the work take some of
   the skin's temperature in the thermal image and would otherwise pass for fresh heat.
4. A point more than ``max_back_m`` behind the last one (against the path's direction) is heat
   seen late, not the finger's progress, and is left out.
5. Each point is moved across the track onto the centre line of the trace as last seen (mean-shift
   steps weighted by its excess, within ``centre_radius_m``): the heat a hand first
   uncovers is often one side of the trace.

Its timing is the time the heat was first seen, which lags the touch where the finger hid the
spot (the along-track position is the trace's, not the finger's at that time), so the points
get a low confidence and ``source="trace"``. The robot path does not depend on the times beyond
their order. Lengths in metres, temperatures in C, points in the 3D sensor frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from thermoteach_app.core.estimator.regions import surface_normal


@dataclass(frozen=True)
class TraceConfig:
    """Thresholds of :class:`TraceAccumulator` (see the module docstring)."""

    rise_k: float = 1.0
    keep_k: float = 0.3
    reset_k: float = 0.25
    min_points: int = 5
    max_jump_m: float = 0.02
    link_m: float = 0.003
    centre_radius_m: float = 0.006
    max_back_m: float = 0.002
    surface_tolerance_m: float = 0.005
    cooled_fraction: float = 0.8
    hand_margin_px: int = 6
    normal_radius_m: float = 0.008
    confidence: float = 0.25


class TraceAccumulator:
    """Fresh heat per depth pixel over a recording (see the module docstring).

    Parameters
    ----------
    width, height:
        The 3D sensor's image size, pixels (the pixel index is ``row * width + column``).
    config:
        Thresholds.
    """

    def __init__(self, width: int, height: int, config: TraceConfig | None = None) -> None:
        self.config = config or TraceConfig()
        self.shape = (int(height), int(width))
        n_pixels = self.shape[0] * self.shape[1]
        self.baseline_c = np.full(n_pixels, np.inf)
        self.last_c = np.full(n_pixels, np.nan)
        self.first_frame = np.full(n_pixels, -1, dtype=np.int64)
        self.first_excess_k = np.zeros(n_pixels)
        self.xyz_m = np.full((n_pixels, 3), np.nan)
        self.far_m = np.full(n_pixels, np.nan)
        self.max_c = np.full(n_pixels, -np.inf)
        self.times_s: dict[int, float] = {}

    def update(
        self,
        frame_index: int,
        time_s: float,
        object_points_m: NDArray[np.float64],
        temperature_c: NDArray[np.float64],
        pixels: NDArray[np.int64],
        hand_pixels: NDArray[np.int64] | None = None,
    ) -> None:
        """Take one frame's object points (N, 3), their temperatures (N,) and depth pixels (N,).

        ``hand_pixels`` are the depth pixels of the frame's hand points: object pixels within
        ``hand_margin_px`` of them are not read (the hand's silhouette in the thermal image
        spills skin temperature onto the object next to it).
        """
        cfg = self.config
        pix = np.asarray(pixels, dtype=np.int64)
        first_frame = not self.times_s
        self.times_s[int(frame_index)] = float(time_s)
        if pix.size == 0:
            return
        pts = np.asarray(object_points_m, dtype=np.float64).reshape(-1, 3)
        # dense per-pixel images of this frame (a full-resolution frame has 3e5-7e5 object
        # points when the segmentation calls the table object: whole-image operations are
        # cheaper than compressing point lists), NaN where no object point
        n = self.baseline_c.size
        t = np.full(n, np.nan)
        t[pix] = temperature_c
        rng = np.full(n, np.nan)
        rng[pix] = np.sqrt(np.einsum("ij,ij->i", pts, pts))
        if hand_pixels is not None and len(hand_pixels) and cfg.hand_margin_px > 0:
            t[self._near_hand(np.asarray(hand_pixels, dtype=np.int64))] = np.nan
        seen = np.isfinite(t)
        # the surface is the farthest a pixel has seen: a point nearer the sensor than that is
        # something in front of it (a hand the segmentation called object), not the object
        far_before = self.far_m
        far = np.fmax(far_before, np.where(seen, rng, np.nan))
        self.far_m = far
        with np.errstate(invalid="ignore"):
            seen &= rng >= far - cfg.surface_tolerance_m
            # positions are static: written where the pixel shows the surface farther than before
            moved = seen & ~(rng <= far_before)
        if moved.any():
            where = np.zeros(n, dtype=np.int64)
            where[pix] = np.arange(len(pix))
            self.xyz_m[moved] = pts[where[moved]]
        self.last_c = np.where(seen, t, self.last_c)
        base = self.baseline_c
        # a pixel seen for the first time (hidden until now) takes the object's temperature in
        # this frame (its median) as its baseline, or its own when cooler; in the first frame,
        # every pixel is new and its own temperature is its baseline
        new = seen & ~np.isfinite(base)
        if new.any():
            ambient = np.inf if first_frame else float(np.median(temperature_c[:: max(1, len(pix) // 20000)]))
            base = np.where(new, np.minimum(t, ambient), base)
        with np.errstate(invalid="ignore"):
            excess = t - base
            first = self.first_frame
            # heat that fell back to the object's temperature was not a trace (a hand's
            # silhouette passing over the pixel in the thermal image): forgotten, so that a
            # trace laid there later is timed when it comes
            first[seen & (first >= 0) & (excess < cfg.reset_k)] = -1
            fresh = seen & (first < 0) & (excess >= cfg.rise_k)
        first[fresh] = int(frame_index)
        self.first_excess_k[fresh] = excess[fresh]
        self.baseline_c = np.where(seen, np.fmin(base, t), base)
        self.max_c = np.where(seen, np.where(first >= 0, np.fmax(self.max_c, t), -np.inf), self.max_c)

    def _near_hand(self, hand_pixels: NDArray[np.int64]) -> NDArray[np.bool_]:
        """(H*W,) the hand's pixels dilated by ``hand_margin_px`` (a disc)."""
        mask = np.zeros(self.shape[0] * self.shape[1], dtype=np.uint8)
        mask[hand_pixels[(hand_pixels >= 0) & (hand_pixels < mask.size)]] = 1
        r = int(self.config.hand_margin_px)
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.dilate(mask.reshape(self.shape), disc).reshape(-1).astype(bool)

    def n_fresh(self) -> int:
        """Pixels that became warm and stayed warm."""
        return int(np.count_nonzero(self._kept()))

    def _kept(self) -> NDArray[np.bool_]:
        cfg = self.config
        last = self.last_c - self.baseline_c
        peak = self.max_c - self.baseline_c
        # still warm when last seen, and cooling: skin at the pixel stays as warm as it came
        return (self.first_frame >= 0) & (last >= cfg.keep_k) & (last <= cfg.cooled_fraction * peak)

    def contact_points(
        self,
    ) -> list[tuple[int, float, NDArray[np.float64], NDArray[np.float64], float]]:
        """(frame index, time s, position (3,) m, normal (3,), confidence) in time order."""
        cfg = self.config
        kept = np.flatnonzero(self._kept())
        if kept.size == 0:
            return []
        frames = self.first_frame[kept]
        order = np.argsort(frames, kind="stable")
        kept, frames = kept[order], frames[order]
        surface = self.xyz_m[np.all(np.isfinite(self.xyz_m), axis=1)]
        out: list[tuple[int, float, NDArray[np.float64], NDArray[np.float64], float]] = []
        last: NDArray[np.float64] | None = None
        starts = np.flatnonzero(np.r_[True, frames[1:] != frames[:-1]])
        ends = np.r_[starts[1:], len(frames)]
        for a, b in zip(starts, ends, strict=True):
            if b - a < cfg.min_points:
                continue
            idx = self._cluster(kept[a:b], last)
            if idx is None:
                continue
            w = self.first_excess_k[idx]
            pos = (self.xyz_m[idx] * w[:, None]).sum(axis=0) / w.sum()
            if last is not None and np.linalg.norm(pos - last) > cfg.max_jump_m:
                continue
            if len(out) >= 2:
                # the trace's first heat moves on with the finger: a point behind the last one
                # (against the direction the path was taking) is heat seen late, not the finger
                heading = out[-1][2] - out[-2][2]
                norm = float(np.linalg.norm(heading))
                if norm > 0 and (pos - out[-1][2]) @ heading / norm < -cfg.max_back_m:
                    continue
            n = surface_normal(surface, pos, cfg.normal_radius_m)
            if n is None:
                continue
            f = int(frames[a])
            out.append((f, self.times_s[f], pos, n, cfg.confidence))
            last = pos
        return self._centre_across(out, kept)

    def _centre_across(
        self,
        points: list[tuple[int, float, NDArray[np.float64], NDArray[np.float64], float]],
        kept: NDArray[np.int64],
    ) -> list[tuple[int, float, NDArray[np.float64], NDArray[np.float64], float]]:
        """Each point moved across the track onto the trace's centre line.

        The fresh heat of one frame is where the hand uncovered the trace, often one side of it
        first (a hand leaning to one side): its centroid lies off the centre line. The trace
        as last seen (most of it after the hand left) is a ridge whose excess falls off across
        the track; mean-shift steps (up to 30) over the pixels within ``centre_radius_m`` at least
        ``keep_k`` warm when last seen,
        weighted by that excess and restricted to the direction across the track (the chord of
        the neighbouring points, in the surface's plane), bring each point onto it.
        """
        cfg = self.config
        if len(points) < 2:
            return points
        pos = np.array([p[2] for p in points])
        # every pixel seen, not only the fresh ones: the silhouette's fringe may have marked
        # one side of the trace fresh and not the other
        seen = np.flatnonzero(np.all(np.isfinite(self.xyz_m), axis=1) & np.isfinite(self.baseline_c))
        excess = self.last_c[seen] - self.baseline_c[seen]
        warm = excess >= cfg.keep_k
        xyz, w_all = self.xyz_m[seen[warm]], excess[warm]
        tree = cKDTree(xyz)
        out = []
        for k, (f, t, p, n, c) in enumerate(points):
            chord = pos[min(k + 1, len(pos) - 1)] - pos[max(k - 1, 0)]
            chord -= (chord @ n) * n
            if np.linalg.norm(chord) < 1e-6:
                out.append((f, t, p, n, c))
                continue
            across = np.cross(n, chord / np.linalg.norm(chord))
            q = p.copy()
            for _ in range(30):
                near = tree.query_ball_point(q, cfg.centre_radius_m)
                if len(near) < cfg.min_points:
                    break
                w = w_all[near]
                if w.sum() <= 0:
                    break
                shift = ((xyz[near] * w[:, None]).sum(axis=0) / w.sum() - q) @ across
                q = q + shift * across
                if abs(shift) < 1e-5:
                    break
            out.append((f, t, q, n, c))
        return out

    def _cluster(self, idx: NDArray[np.int64], last: NDArray[np.float64] | None) -> NDArray[np.int64] | None:
        """The pixels of one frame's fresh heat that belong to the trace: one connected cluster.

        Fresh heat of one frame can fall in several places: the trace the hand just uncovered,
        and object pixels along the silhouette of the hand or the forearm in the thermal image,
        which take some of the skin's temperature (a forearm held still over the work keeps
        them warm to the end). The pixels are linked within ``link_m``; the cluster with the
        most excess is taken, among those reaching within ``max_jump_m`` of the path so far when
        there is one. None when no cluster has ``min_points``.
        """
        cfg = self.config
        pts = self.xyz_m[idx]
        pairs = cKDTree(pts).query_pairs(cfg.link_m, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx)))
        n, comp = connected_components(graph, directed=False)
        best, best_w = None, 0.0
        w = self.first_excess_k[idx]
        for c in range(n):
            m = comp == c
            if np.count_nonzero(m) < cfg.min_points:
                continue
            if last is not None and np.min(np.linalg.norm(pts[m] - last, axis=1)) > cfg.max_jump_m:
                continue
            if w[m].sum() > best_w:
                best, best_w = idx[m], float(w[m].sum())
        return best
