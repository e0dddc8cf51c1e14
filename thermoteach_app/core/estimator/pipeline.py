"""The contact estimator as a frame-by-frame state machine (paper modules 2-3).

Feed it each frame's segmented object and hand points with :meth:`ContactEstimator.step`; it
returns the contact points it could decide so far, and :meth:`ContactEstimator.finish` those
still waiting at the end of the stream. A contact point belongs to an earlier frame j than the
one that decided it: the spot under the finger at j can only be observed once the finger has
moved on (section 5.2).

Frame pairing (ours; the paper pairs consecutive frames i-1 and i, at its unstated frame rate):
frame j is paired with the first later frame i whose anchor lies at least
``pair_min_distance_m`` from anchor j, or, when the finger has been lifted, whose hand lies at
least that far from it. At 60 Hz consecutive frames are under a millimetre apart and the area
uncovered between them would be thinner than the tolerance r_c.

Per method:

``anchor``
    The contact point of frame j is its anchor, decided at once.
``temperature``, ``divergence``
    Decided at frame i: the candidate region C(j), the prior around anchor j, the likelihood
    from frame i's temperatures (method 2) or their surface Laplacian (method 3).
``spatiotemporal``
    Like ``divergence``, plus the cooling rate dT/dt of each candidate point, followed by its
    depth pixel (static object and sensor; nearest neighbour without pixels) in the frames during
    ``cooling_window_s`` after i, and the Laplacian averaged over those frames; decided when the
    window has passed: a latency of ``cooling_window_s``. Optionally (``smooth_track``, off by
    default: made for the ring anchor) the sequence of points is smoothed along the anchors'
    motion by a fixed-lag RTS smoother (``smoothing.py``): a latency of
    ``cooling_window_s + track_lag_s`` in all.

The numba kernels run with ``numba_threads`` threads during a step (``_threads.py``).

Frames without a contact (hovering, no ring, a pair never formed, too few candidates) are gaps.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from thermoteach_app.core.estimator._select import box_indices, nearest_distances
from thermoteach_app.core.estimator._threads import numba_threads
from thermoteach_app.core.estimator.anchors import Anchor, find_anchor
from thermoteach_app.core.estimator.candidates import (
    candidate_mask,
    sphere_indices,
    tolerance_for,
    voxel_subsample,
)
from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.fingertip import find_fingertip
from thermoteach_app.core.estimator.frame_state import FrameState
from thermoteach_app.core.estimator.hidden import HiddenFollower
from thermoteach_app.core.estimator.regions import (
    choose_contact,
    region_likelihood,
    region_stencil,
    surface_normal,
)
from thermoteach_app.core.estimator.surface_gate import (
    PixelDepths,
    depth_test,
    off_surface,
)


@dataclass(frozen=True)
class ContactPoint:
    """One estimated contact point.

    Attributes
    ----------
    frame_index:
        Index of the frame j it belongs to.
    time_s:
        Time of frame j, seconds.
    position:
        (3,) float64, metres, sensor frame: an observed object point (method ``spatiotemporal``
        with ``smooth_track``: the smoothed point, on the tangent plane of the observed one).
    normal:
        (3,) unit surface normal, sensor frame, facing the sensor.
    confidence:
        In [0, 1]: share of the posterior near the point (``anchor``: how close the hand came,
        1 at contact, 0 at the touch threshold).
    decided_at:
        Index of the frame i whose observation decided it.
    source:
        ``"heat"``: decided from the heat trace (or the anchor itself for method ``anchor``);
        ``"anchor"``: the fingertip's anchor, because the spot stayed hidden (the hand over
        the fresh trace) or the finger never moved on from it (``anchor_fallback``);
        ``"hidden"``: a frame whose fingertip was hidden from the 3D sensor, its position
        predicted from the touches around it and confirmed by the heat trace left there
        (``hidden_max_s``; half the confidence).
    """

    frame_index: int
    time_s: float
    position: NDArray[np.float64]
    normal: NDArray[np.float64]
    confidence: float
    decided_at: int
    source: str = "heat"


@dataclass
class EstimatorStats:
    """What the estimator saw and did, for telling a user why a recording gave few points.

    Attributes
    ----------
    frames:
        Frames stepped.
    frames_with_hand:
        Frames with hand points.
    frames_with_touch:
        Frames with an anchor (the hand touched the object).
    frames_with_fingertip:
        Frames with a hand in which a fingertip could be fitted over the surface (touching or
        not; anchor method ``fingertip``). Zero with hand frames means the 3D sensor never saw
        the finger's tip: hidden behind the hand, or in the depth's shadow.
    lowest_gap_m:
        The smallest gap between a fitted fingertip and the surface over the recording,
        metres (None before any fingertip was fitted): what a hover or a too-light touch
        came to.
    regions_paired:
        Touch frames paired with a later frame (the finger moved ``pair_min_distance_m`` on,
        or lifted).
    regions_decided:
        Paired frames whose candidate region was decided (a point, or pending its cooling
        samples).
    regions_retried:
        Attempts that found the spot still hidden (palm or finger over it) and waited.
    regions_expired:
        Paired frames given up after ``region_max_age_s`` with the spot never visible.
    regions_unpaired:
        Touch frames without a pair (the finger never moved far enough in time: it rested).
    anchor_fallbacks:
        Expired or unpaired frames given their fingertip anchor as the contact point.
    fallbacks_in_front:
        Expired or unpaired frames whose fingertip stood on points in front of the work's
        surface (``fallback_behind_m``): no contact point.
    frames_hidden:
        Frames after a touch in which the fingertip was hidden from the 3D sensor and
        followed by prediction (``hidden_max_s``).
    hidden_confirmed:
        Of those, the frames whose predicted contact the heat trace confirmed (points with
        ``source="hidden"``).
    hidden_uncertain:
        Hidden frames left out because their onward prediction's standard error exceeded
        ``hidden_max_sigma_m``.
    points:
        Contact points returned.
    """

    frames: int = 0
    frames_with_hand: int = 0
    frames_with_touch: int = 0
    frames_with_fingertip: int = 0
    lowest_gap_m: float | None = None
    regions_paired: int = 0
    regions_decided: int = 0
    regions_retried: int = 0
    regions_expired: int = 0
    regions_unpaired: int = 0
    anchor_fallbacks: int = 0
    fallbacks_in_front: int = 0
    frames_hidden: int = 0
    hidden_confirmed: int = 0
    hidden_uncertain: int = 0
    points: int = 0

    def to_dict(self) -> dict[str, int | float | None]:
        """The counters as a dict (JSON-ready: ``lowest_gap_m`` is a float or None)."""
        return dataclasses.asdict(self)


@dataclass
class _Pending:
    """A region awaiting its cooling-rate samples (method ``spatiotemporal``)."""

    frame: FrameState
    decided_at: int
    decided_time_s: float
    points: NDArray[np.float64]
    divergence: NDArray[np.float64]
    temperature_c: NDArray[np.float64]
    normal_points: NDArray[np.float64]
    tolerance_m: float
    pixels: NDArray[np.int64] | None
    times: list[float] = field(default_factory=list)
    samples: list[NDArray[np.float64]] = field(default_factory=list)
    stencil: Any = None
    local_pixels: NDArray[np.int64] | None = None
    divergences: list[NDArray[np.float64]] = field(default_factory=list)


def cooling_rates(
    times_s: NDArray[np.floating], temps_c: NDArray[np.floating], min_samples: int
) -> NDArray[np.float64]:
    """Least-squares slope dT/dt (K/s) per point of temperature samples with gaps.

    Parameters
    ----------
    times_s:
        (S,) sample times, seconds.
    temps_c:
        (S, K) temperatures, degrees Celsius; NaN where the point was not observed.
    min_samples:
        Points with fewer finite samples get NaN.

    Returns
    -------
    (K,) float64 slopes in K/s.
    """
    t = np.asarray(times_s, dtype=np.float64).reshape(-1, 1)
    y = np.asarray(temps_c, dtype=np.float64)
    ok = np.isfinite(y)
    n = ok.sum(axis=0)
    tt = np.where(ok, t, 0.0)
    yy = np.where(ok, y, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        tm = tt.sum(axis=0) / n
        ym = yy.sum(axis=0) / n
        dt = np.where(ok, t - tm, 0.0)
        num = (dt * np.where(ok, y - ym, 0.0)).sum(axis=0)
        den = (dt * dt).sum(axis=0)
        slope = num / den
    slope[(n < min_samples) | ~(den > 0)] = np.nan
    return slope


def ridge_vertex(
    lateral_m: NDArray[np.floating],
    along_m: NDArray[np.floating],
    likelihood: NDArray[np.floating],
    *,
    slab_m: float,
    reach_m: float,
    min_points: int = 12,
) -> float | None:
    """Across-track centre of a heat ridge: the vertex of a parabola through its log-likelihood.

    Parameters
    ----------
    lateral_m, along_m:
        (K,) coordinates of the region's points across and along the direction of travel
        relative to the anchor, metres.
    likelihood:
        (K,) the normalised likelihood of each point (positive where finite).
    slab_m:
        Only points with ``|along| <= slab_m / 2`` and ``|lateral| <= reach_m`` take part.
    reach_m:
        Half-width across the track that is searched, metres (the prior's sigma).
    min_points:
        Fewer points in the slab: None.

    Returns
    -------
    The vertex's lateral coordinate (metres), or None when the fit is not peaked (the
    curvature of the log-likelihood is not negative), or the vertex lies outside the points'
    lateral range (an extrapolation).
    """
    lat = np.asarray(lateral_m, dtype=np.float64)
    alo = np.asarray(along_m, dtype=np.float64)
    lik = np.asarray(likelihood, dtype=np.float64)
    use = (np.abs(alo) <= 0.5 * slab_m) & (np.abs(lat) <= reach_m) & np.isfinite(lik) & (lik > 0)
    if int(use.sum()) < min_points:
        return None
    x, y = lat[use], np.log(lik[use])
    scale = max(float(np.ptp(x)), 1e-9)
    xs = x / scale
    c2, c1, _ = np.polyfit(xs, y, 2)
    if not c2 < 0:
        return None
    v = -c1 / (2.0 * c2) * scale
    if not (x.min() <= v <= x.max()):
        return None
    return float(v)


def view_anchor_sigma_m(
    anchor_sensor_m: NDArray[np.float64],
    normal: NDArray[np.float64] | None,
    sigma_along_normal_m: float,
    sigma_grazing_m: float,
) -> float:
    """The fingertip anchor's lateral sigma (metres) for the 3D sensor's view of it.

    ``sigma_grazing_m + (sigma_along_normal_m - sigma_grazing_m) cos^2(theta)``, theta between
    the line of sight from the sensor (the origin of the sensor frame) to the anchor and the
    surface normal there: seen along the normal the finger hides its own contact and the anchor
    is the foot of a tip fitted from above; at a slant the tip's underside and the surface beside
    it are in view. Without a normal: ``sigma_along_normal_m``.

    >>> round(1e3 * view_anchor_sigma_m(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]), 1e-3, 6e-5), 3)
    1.0
    >>> n53 = np.array([0.0, np.sin(np.radians(53.0)), -np.cos(np.radians(53.0))])
    >>> round(1e3 * view_anchor_sigma_m(np.array([0.0, 0.0, 1.0]), n53, 1e-3, 6e-5), 2)
    0.4
    """
    a = np.asarray(anchor_sensor_m, dtype=np.float64)
    dist = float(np.linalg.norm(a))
    if normal is None or dist == 0:
        return float(sigma_along_normal_m)
    n = np.asarray(normal, dtype=np.float64)
    c2 = float(np.dot(n, a) / (np.linalg.norm(n) * dist)) ** 2
    return float(sigma_grazing_m) + (float(sigma_along_normal_m) - float(sigma_grazing_m)) * c2


class ContactEstimator:
    """Frame-by-frame contact estimation for one stream (one instance per stroke or recording).

    Parameters
    ----------
    config:
        The estimator's parameters (method included).
    """

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig()
        self._history: list[FrameState] = []
        self._pending: list[_Pending] = []
        self._last_time: float | None = None
        self._last_anchor: Anchor | None = None
        #: the latest frame's object points and their depth pixels (fallback anchors' test)
        self._latest: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None
        self._latest_depths: PixelDepths | None = None  # of ``_latest``, made on first use
        #: (frame index, time s, anchor position) of the recent anchors: the direction of travel
        self._track: list[tuple[int, float, NDArray[np.float64]]] = []
        self._smoother = None
        self.stats = EstimatorStats()
        #: the fingertip hidden after a touch (``hidden_max_s``, ``hidden.py``), and the ridge
        #: strengths of the touches seen (K/m^2)
        self._hidden = HiddenFollower(self.config, self.stats)
        self._strengths: list[float] = []
        #: "touch", "hover" (a fingertip above the surface), "unseen" (a hand, no fingertip)
        #: or "none" (no hand): the last frame's verdict
        self._verdict = "none"
        #: time of the last frame judged a touch while the touch goes on (``touch_start_gap_m``)
        self._touch_time_s: float | None = None
        cfg = self.config
        if cfg.method == "spatiotemporal" and cfg.smooth_track:
            from thermoteach_app.core.estimator.smoothing import FixedLagSmoother

            self._smoother = FixedLagSmoother(
                cfg.track_drift_m2_s,
                cfg.track_noise_m,
                cfg.track_lag_s,
                cfg.track_history_s,
                cfg.pair_max_gap_s,
            )

    # ------------------------------------------------------------------ public
    def step(
        self,
        frame_index: int,
        time_s: float,
        object_points: NDArray[np.floating],
        object_temperature_c: NDArray[np.floating],
        hand_points: NDArray[np.floating],
        object_pixels: NDArray[np.integer] | None = None,
        *,
        surface_points: NDArray[np.floating] | None = None,
        surface_pixels: NDArray[np.integer] | None = None,
    ) -> list[ContactPoint]:
        """Process one frame; returns the contact points decided by it (oldest first).

        A frame's point may come after those of later frames: its region waited for the spot
        to be uncovered (``region_max_age_s``). Sort by ``frame_index`` for a path.

        Parameters
        ----------
        frame_index, time_s:
            The frame's index and time (seconds, strictly increasing).
        object_points:
            (N, 3) object points with a valid temperature, metres, sensor frame.
        object_temperature_c:
            (N,) their temperatures, degrees Celsius, finite.
        hand_points:
            (M, 3) hand points, metres, sensor frame (M may be 0).
        object_pixels:
            Optional (N,) flat depth-pixel index of each object point
            (:attr:`FusedCloud.pixel_index`). With a static sensor and object a pixel keeps
            seeing the same surface spot, so method ``spatiotemporal`` follows a point's
            temperature by its pixel; without them it matches by nearest neighbour within r_c,
            which on the trace's steep flanks (about 1 K/mm) adds the cloud's jitter to the
            temperature samples.
        surface_points:
            Optional (K, 3) all object points with a depth, metres, sensor frame, also those the
            thermal camera does not see (default: ``object_points``). The fingertip's surface
            fit needs the surface, not its temperature: where the stroke leaves the thermal
            camera's narrower field of view the touch is still found.
        surface_pixels:
            Optional (K,) depth-pixel index of each of ``surface_points`` (default:
            ``object_pixels`` when ``surface_points`` is not given). Without them a fallback
            anchor is not tested against the surface seen later (``fallback_behind_m``).
        """
        obj = np.asarray(object_points, dtype=np.float64).reshape(-1, 3)
        temp = np.asarray(object_temperature_c, dtype=np.float64).reshape(-1)
        hand = np.asarray(hand_points, dtype=np.float64).reshape(-1, 3)
        if temp.shape[0] != obj.shape[0]:
            raise ValueError(
                f"object_temperature_c has {temp.shape[0]} values for {obj.shape[0]} object points"
            )
        pix = None if object_pixels is None else np.asarray(object_pixels, dtype=np.int64).reshape(-1)
        if pix is not None and pix.shape[0] != obj.shape[0]:
            raise ValueError(f"object_pixels has {pix.shape[0]} entries for {obj.shape[0]} object points")
        if not np.all(np.isfinite(temp)):
            raise ValueError("object_temperature_c must be finite (pass only thermally valid object points)")
        if self._last_time is not None and not time_s > self._last_time:
            raise ValueError(f"frame {frame_index}: time {time_s} s does not follow {self._last_time} s")
        self._last_time = float(time_s)
        with numba_threads(self.config.numba_threads):
            if surface_points is None:
                geometry, geometry_pix = obj, pix
            else:
                geometry = np.asarray(surface_points, dtype=np.float64).reshape(-1, 3)
                geometry_pix = (
                    None if surface_pixels is None else np.asarray(surface_pixels, dtype=np.int64).reshape(-1)
                )
                if geometry_pix is not None and geometry_pix.shape[0] != geometry.shape[0]:
                    raise ValueError(
                        f"surface_pixels has {geometry_pix.shape[0]} entries for {geometry.shape[0]} surface points"
                    )
            if geometry_pix is not None:
                self._latest, self._latest_depths = (geometry, geometry_pix), None
            out = self._step(frame_index, float(time_s), obj, temp, hand, pix, geometry, geometry_pix)
        self.stats.points += len(out)
        return out

    def finish(self) -> list[ContactPoint]:
        """Decide what is still pending at the end of the stream (with the samples it has)."""
        with numba_threads(self.config.numba_threads):
            out = self._finalize_pending(np.inf)
        if self._smoother is not None:
            out += self._smoother.flush()
        for h in self._history:
            if not h.paired:
                out += self._give_up(h, h.index)
        self._history = []
        self.stats.points += len(out)
        return out

    # ------------------------------------------------------------------ internals
    def _step(
        self,
        frame_index: int,
        time_s: float,
        obj: NDArray[np.float64],
        temp: NDArray[np.float64],
        hand: NDArray[np.float64],
        pix: NDArray[np.int64] | None,
        geometry: NDArray[np.float64] | None = None,
        geometry_pix: NDArray[np.int64] | None = None,
    ) -> list[ContactPoint]:
        cfg = self.config
        out: list[ContactPoint] = []
        if cfg.method == "spatiotemporal":
            self._sample_pending(time_s, obj, temp, pix)
            out += self._finalize_pending(time_s)
            if self._smoother is not None:
                # no later point can join the track: release it now rather than at finish()
                out += self._smoother.expire(time_s, cfg.pair_max_gap_s + cfg.cooling_window_s)
        anchor = self._find_anchor(
            geometry if geometry is not None and cfg.anchor_method == "fingertip" else obj, hand, time_s
        )
        self._last_anchor = anchor
        self.stats.frames += 1
        self.stats.frames_with_hand += int(len(hand) > 0)
        self.stats.frames_with_touch += int(anchor is not None)
        keep_s = cfg.pair_max_gap_s + cfg.cooling_window_s + 1.0
        self._track = [a for a in self._track if time_s - a[1] <= keep_s]
        if anchor is not None:
            self._track.append((frame_index, time_s, anchor.position))
        if cfg.method == "anchor":
            if anchor is not None:
                cp = self._anchor_contact(frame_index, time_s, anchor, obj)
                if cp is not None:
                    out.append(cp)
            return out
        keep: list[FrameState] = []
        if cfg.hidden_max_s > 0 and cfg.anchor_method == "fingertip" and cfg.method != "temperature":
            keep += self._hidden.step(frame_index, time_s, anchor, self._verdict, self._track, geometry, obj)
        for h in self._history:
            if h.paired:
                continue
            if time_s - h.time_s > (cfg.region_max_age_s if h.tries else cfg.pair_max_gap_s):
                out += self._give_up(h, frame_index)
                continue
            keep.append(h)
        self._history = keep
        lifted = None
        if anchor is None and len(hand) and self._history:
            # lifted: how far the hand is from each spot (brute force: a k-d tree over 3e4 hand
            # points would cost 7 ms for these few queries)
            lifted = nearest_distances(hand, np.array([h.anchor.position for h in self._history]))
        for k, prev in enumerate(self._history):
            if anchor is not None:
                away = float(np.linalg.norm(anchor.position - prev.anchor.position))
            elif lifted is not None:
                away = float(lifted[k])
            else:
                away = np.inf
            if away >= cfg.pair_min_distance_m and time_s >= prev.next_try_s:
                if prev.tries == 0:
                    self.stats.regions_paired += 1
                else:
                    self.stats.regions_retried += 1
                prev.tries += 1
                decided, cp = self._decide(prev, frame_index, time_s, obj, temp, pix, hand)
                if decided:
                    # only a decided region leaves the history: one whose spot is still
                    # hidden (the palm over a fresh trace) is tried again while it is young
                    prev.paired = True
                    self.stats.regions_decided += 1
                else:
                    prev.next_try_s = time_s + cfg.region_retry_s
                if cp is not None:
                    out.append(cp)
        if anchor is not None:
            idx = sphere_indices(obj, anchor.position, cfg.neighbourhood_radius_m)
            state = FrameState(
                frame_index,
                float(time_s),
                anchor,
                obj[idx],
                sphere_pixels=None if pix is None else pix[idx],
            )
            if geometry is not None and geometry_pix is not None and cfg.fallback_behind_m > 0:
                # the surface the tip stood on: within three finger radii of the anchor (a
                # quarter-resolution cloud holds few points within two)
                r = anchor.finger_radius_m
                reach = 3.0 * (r if np.isfinite(r) else 0.008)
                box = box_indices(geometry, anchor.position - reach, anchor.position + reach)
                near = np.sum((geometry[box] - anchor.position) ** 2, axis=1) <= reach**2
                under = box[near]
                state.under_points, state.under_pixels = geometry[under], geometry_pix[under]
            self._history.append(state)
        return out

    def _ridge_strength(
        self, prev: FrameState, pts: NDArray[np.float64], divergence: NDArray[np.float64]
    ) -> float:
        """The heat ridge's strength at the frame's anchor.

        Minus the 10th percentile of the divergence (K/m^2) of the region's points within
        ``hidden_reach_m`` of it; NaN with fewer than 3 such points.
        """
        cfg = self.config
        rel = pts - prev.anchor.position
        ok = (np.sum(rel**2, axis=1) <= cfg.hidden_reach_m**2) & np.isfinite(divergence)
        if np.count_nonzero(ok) < 3:
            return float("nan")
        return float(-np.percentile(divergence[ok], 10))

    def _trace_reaches(
        self,
        prev: FrameState,
        points: NDArray[np.float64],
        temperature_c: NDArray[np.float64],
        ambient_c: float,
    ) -> bool:
        """Whether the trace behind a predicted anchor reaches it, or ends before it (a hidden lift).

        A point of the track is heated while the contact patch passes over it: fully where the
        whole patch passed, half at the point where the finger lifted, not at all a patch
        radius beyond it. Within that cap the divergence still reads as a ridge, the
        temperature does not: the excess over ambient at the anchor (the median of its 5
        nearest points, within 2 mm) must reach ``hidden_end_fraction`` of the warmest excess
        on the track 2-10 mm behind it. True without a direction of travel (the finger rested)
        or where the trace behind is not seen.
        """
        cfg = self.config
        travel = self._travel_direction(prev)
        if travel is None:
            return True
        a = prev.anchor.position

        def excess(c: NDArray[np.float64]) -> float:
            # the nearest points only: a disc as wide as the cap would reach back over the
            # trace's warm part
            d2 = np.sum((points - c) ** 2, axis=1)
            if len(d2) < 5:
                return np.nan
            k = np.argpartition(d2, 4)[:5]
            return float(np.median(temperature_c[k])) - ambient_c if d2[k].max() <= 0.002**2 else np.nan

        behind = [excess(a - d * travel) for d in (0.002, 0.004, 0.006, 0.008, 0.010)]
        if not np.isfinite(behind).any():
            return True
        return excess(a) >= cfg.hidden_end_fraction * float(np.nanmax(behind))

    def _give_up(self, h: FrameState, decided_at: int) -> list[ContactPoint]:
        """A frame whose region was never decided: counted, and its anchor when ``anchor_fallback``.

        The anchor is not given when the surface it stood on proves to have been in front of
        the work (:meth:`_stood_in_front`, tested on the latest frame's object points).
        """
        cfg = self.config
        if h.tries:
            self.stats.regions_expired += 1
        else:
            self.stats.regions_unpaired += 1
        if h.predicted or not (cfg.anchor_fallback and cfg.anchor_method == "fingertip"):
            # a predicted anchor is not a measurement: without the heat's word, no point
            return []
        if self._stood_in_front(h):
            self.stats.fallbacks_in_front += 1
            return []
        n = h.anchor.normal
        if n is None:
            n = surface_normal(h.sphere_points, h.anchor.position, cfg.normal_radius_m)
        if n is None:
            return []
        # the fingertip's own estimate, at half its touch confidence: no heat confirmed it
        conf = 0.5 * self._touch_confidence(h.anchor)
        self.stats.anchor_fallbacks += 1
        return [ContactPoint(h.index, h.time_s, h.anchor.position.copy(), n, conf, decided_at, "anchor")]

    def _stood_in_front(self, h: FrameState) -> bool:
        """Whether frame ``h``'s fingertip stood on points in front of the work's surface.

        The surface points under the fingertip then (within three finger radii of the anchor,
        kept with the frame: ``under_points``) are compared, pixel by pixel, with the surface
        points the latest frame sees at the same depth pixels: the sensor and the work are
        static, so a pixel that now sees the surface more than ``fallback_behind_m`` farther saw
        something in front of it then (a part of the hand labelled object). The tip stood in
        front when more than half of the tested pixels within two finger radii, or more than a
        quarter of the 12 nearest to the anchor, saw through so (on a true touch none do).
        Pixels not seen as object now (still covered) are not tested; fewer than 5 tested:
        False (nothing shows it).
        """
        cfg = self.config
        now = self._latest
        if cfg.fallback_behind_m <= 0 or now is None or h.under_pixels is None or len(h.under_pixels) < 5:
            return False
        if self._latest_depths is None:  # once per frame, however many regions give up in it
            self._latest_depths = PixelDepths.of(*now)
        ref = self._latest_depths
        if len(ref.pixels) == 0:
            return False
        r = h.anchor.finger_radius_m
        r = r if np.isfinite(r) else 0.008
        d2 = np.sum((h.under_points - h.anchor.position) ** 2, axis=1)
        nearest = np.argsort(d2)[:12]
        for pick, share in ((np.flatnonzero(d2 <= (2.0 * r) ** 2), 0.5), (nearest, 0.25)):
            px = h.under_pixels[pick]
            k = np.clip(np.searchsorted(ref.pixels, px), 0, len(ref.pixels) - 1)
            seen = ref.pixels[k] == px
            if np.count_nonzero(seen) < 5:
                continue
            then = np.linalg.norm(h.under_points[pick][seen], axis=1)
            if np.mean(ref.ranges_m[k[seen]] > then + cfg.fallback_behind_m) > share:
                return True
        return False

    def _find_anchor(
        self, obj: NDArray[np.float64], hand: NDArray[np.float64], time_s: float
    ) -> Anchor | None:
        """The anchor of the frame (``anchor_method``), searched near the last one first.

        ``fingertip``: a touch begins below ``touch_start_gap_m`` and goes on below
        ``touch_gap_m`` (hysteresis: the descending finger's last frame above the surface is
        not a touch); it ends with a fitted tip at or above ``touch_gap_m``, a frame without a
        hand, or ``pair_max_gap_s`` without a touch (the fingertip hidden meanwhile).
        """
        cfg = self.config
        last = None if self._last_anchor is None else self._last_anchor.position
        if cfg.anchor_method == "fingertip":
            tip = None
            if last is not None:
                # near the last anchor first: the finger moved a few millimetres at most
                tip = find_fingertip(obj, hand, radius_bounds_m=cfg.finger_radius_bounds_m, near=last)
            if tip is None:
                tip = find_fingertip(obj, hand, radius_bounds_m=cfg.finger_radius_bounds_m)
            self._verdict = "none" if len(hand) == 0 else "unseen" if tip is None else "hover"
            if tip is not None and len(hand) > 0:
                self.stats.frames_with_fingertip += 1
                low = self.stats.lowest_gap_m
                self.stats.lowest_gap_m = float(tip.gap_m) if low is None else min(low, float(tip.gap_m))
            if len(hand) == 0 or (
                self._touch_time_s is not None and time_s - self._touch_time_s > cfg.pair_max_gap_s
            ):
                self._touch_time_s = None
            if tip is None:
                return None
            limit = cfg.touch_gap_m if self._touch_time_s is not None else cfg.touch_start_gap_m
            if not tip.gap_m < limit:
                if not tip.gap_m < cfg.touch_gap_m:
                    self._touch_time_s = None  # lifted (or hovering): the next touch begins anew
                return None
            self._touch_time_s = time_s
            self._verdict = "touch"
            return Anchor(
                position=tip.anchor,
                ring_size=tip.n_tip_points,
                touch_distance_m=max(tip.gap_m, 0.0),
                finger_radius_m=tip.radius_m,
                normal=tip.normal,
            )
        kw = dict(
            ring_inner_m=cfg.ring_inner_m,
            ring_outer_m=cfg.ring_outer_m,
            touch_threshold_m=cfg.touch_threshold_m,
            min_ring_points=cfg.min_ring_points,
            ring_link_m=cfg.ring_link_m,
            min_touch_points=cfg.min_touch_points,
        )
        anchor = None
        if last is not None:
            anchor = find_anchor(obj, hand, near=last, near_radius_m=cfg.search_radius_m, **kw)
        if anchor is None:
            anchor = find_anchor(obj, hand, **kw)
        return anchor

    def _touch_confidence(self, anchor: Anchor) -> float:
        """1 at contact, 0 at the touch limit (the fingertip's gap, or the ring's distance)."""
        cfg = self.config
        limit = cfg.touch_gap_m if cfg.anchor_method == "fingertip" else cfg.touch_threshold_m
        return float(np.clip(1.0 - anchor.touch_distance_m / limit, 0.0, 1.0))

    def _anchor_contact(
        self, index: int, time_s: float, anchor: Anchor, obj: NDArray[np.float64]
    ) -> ContactPoint | None:
        cfg = self.config
        obj = obj[sphere_indices(obj, anchor.position, cfg.neighbourhood_radius_m)]
        # the anchor lies amid the finger's hidden footprint: widen the patch until it holds points
        radius = cfg.normal_radius_m
        n = surface_normal(obj, anchor.position, radius)
        while n is None and radius < cfg.neighbourhood_radius_m:
            radius *= 2
            n = surface_normal(obj, anchor.position, radius)
        if n is None:
            return None
        conf = self._touch_confidence(anchor)
        return ContactPoint(index, float(time_s), anchor.position.copy(), n, conf, index)

    def _region(
        self,
        prev: FrameState,
        obj: NDArray[np.float64],
        hand: NDArray[np.float64] | None = None,
        pix: NDArray[np.int64] | None = None,
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], float] | None:
        """Local cloud indices (region plus Laplacian margin), region positions in it, and r_c."""
        cfg = self.config
        r_c = tolerance_for(
            prev.sphere_points,
            cfg.candidate_tolerance_m,
            cfg.candidate_tolerance_spacings,
            tree=prev.sphere_tree(),
        )
        if r_c >= cfg.neighbourhood_radius_m:
            return None
        local = sphere_indices(obj, prev.anchor.position, cfg.neighbourhood_radius_m + cfg.laplacian_radius_m)
        density = prev.surface_density()
        if cfg.analysis_spacing_m > 0 and r_c < cfg.candidate_tolerance_spacings * cfg.analysis_spacing_m:
            # a cloud denser than the analysis spacing (the sensor's full resolution): thin it
            local = local[voxel_subsample(obj[local], cfg.analysis_spacing_m)]
            density = min(density, 1.0 / cfg.analysis_spacing_m**2)
        if cfg.surface_tolerance_m > 0 and len(local):
            # hand points labelled object stand in front of the (static) surface that their
            # pixel saw at frame j: no point of frame j hid them, so they would pass as
            # uncovered, warm surface (and bend the Laplacian of their neighbours). Frame j
            # may have mislabelled points too (its pixel's reference then is the hand): the
            # surface fitted to frame j's points is a second test (not for a predicted frame,
            # whose neighbourhood may hold the lost fingertip itself)
            front, _ = depth_test(
                obj[local], None if pix is None else pix[local], prev.depths(), cfg.surface_tolerance_m
            )
            if not prev.predicted:
                front |= off_surface(obj[local], prev.reference_surface(), cfg.surface_tolerance_m)
            local = local[~front]
        if len(local) == 0:
            return None
        mask = candidate_mask(
            obj[local],
            prev.sphere_points,
            prev.anchor.position,
            radius_m=cfg.neighbourhood_radius_m,
            tolerance_m=r_c,
            previous_tree=prev.sphere_tree(),
        )
        region = np.flatnonzero(mask)
        if hand is not None and len(hand) and cfg.hand_margin_m > 0 and len(region):
            # points next to the hand read its warmth through the thermal camera's blur (and
            # its edge's parallax): they would pull the ridge toward the hand by a millimetre
            reach = cfg.neighbourhood_radius_m + cfg.hand_margin_m
            a = prev.anchor.position
            near_hand = hand[box_indices(hand, a - reach, a + reach)]
            if len(near_hand):
                d, _ = cKDTree(near_hand).query(
                    obj[local][region], k=1, distance_upper_bound=cfg.hand_margin_m
                )
                region = region[~np.isfinite(d)]
        if len(region) < cfg.min_candidate_points:
            return None
        if cfg.min_footprint_visible > 0 and cfg.anchor_method == "fingertip":
            # the spot the finger covered: enough of the disc around the anchor must be seen
            # (candidates there, at the cloud's spacing) before the region is decided, on each
            # side of the track: a hand trailing over the trace hides one side first, and a
            # ridge seen on one side only is read a millimetre off toward it
            disc = cfg.footprint_radius_m
            rel = obj[local][region] - prev.anchor.position
            inside = np.sum(rel**2, axis=1) <= disc * disc
            travel = self._travel_direction(prev)
            n = prev.anchor.normal
            sides: list[NDArray[np.bool_]] = [inside]
            expected = np.pi * disc * disc * density
            if travel is not None and n is not None:
                side = rel @ np.cross(n, travel)
                sides = [inside & (side >= 0), inside & (side < 0)]
                expected *= 0.5
            if any(int(sd.sum()) < cfg.min_footprint_visible * expected for sd in sides):
                return None
        return local, region, r_c

    def _decide(
        self,
        prev: FrameState,
        index: int,
        time_s: float,
        obj: NDArray[np.float64],
        temp: NDArray[np.float64],
        pix: NDArray[np.int64] | None,
        hand: NDArray[np.float64] | None = None,
    ) -> tuple[bool, ContactPoint | None]:
        """Try to decide the region of frame ``prev`` at this frame: (decided, point or None).

        Not decided (try again later) while the spot is hidden: too few candidate points, or
        too little of the anchor's footprint visible.
        """
        cfg = self.config
        found = self._region(prev, obj, hand, pix)
        if found is None:
            return False, None
        local, region, r_c = found
        lp, lt = obj[local], temp[local]
        pts, tc = lp[region], lt[region]
        divergence = None
        stencil = None
        if cfg.method in ("divergence", "spatiotemporal"):
            stencil = region_stencil(lp, region, cfg)
            divergence = stencil.apply(lt)
            if not np.isfinite(divergence).any():
                return False, None
            if cfg.hidden_max_s > 0 and cfg.anchor_method == "fingertip":
                strength = self._ridge_strength(prev, pts, divergence)
                if prev.predicted:
                    if not np.isfinite(strength):
                        return False, None  # the spot's divergence not resolved yet: later
                    ref = float(np.median(self._strengths)) if self._strengths else np.nan
                    if not strength >= cfg.hidden_min_strength * ref:
                        return True, None  # decided: no trace where the hidden finger was predicted
                    if not self._trace_reaches(prev, lp, lt, float(np.median(temp))):
                        return True, None  # the cap beyond the trace's end: the finger had lifted
                elif np.isfinite(strength):
                    self._strengths = (self._strengths + [strength])[-50:]
        if cfg.method == "spatiotemporal":
            assert divergence is not None
            self._pending.append(
                _Pending(
                    prev,
                    index,
                    float(time_s),
                    pts,
                    divergence,
                    tc,
                    lp,
                    r_c,
                    None if pix is None else pix[local][region],
                    [float(time_s)],
                    [tc.copy()],
                    stencil,
                    None if pix is None else pix[local],
                    [divergence],
                )
            )
            return True, None
        lik = region_likelihood(cfg.method, tc, divergence, None, cfg)
        return True, self._select(prev, index, pts, lik, lp)

    def _select(
        self,
        prev: FrameState,
        decided_at: int,
        pts: NDArray[np.float64],
        likelihood: NDArray[np.float64],
        normal_points: NDArray[np.float64],
    ) -> ContactPoint | None:
        cfg = self.config
        sel = choose_contact(pts, prev.anchor.position, likelihood, cfg)
        if sel is None:
            return None
        pos = sel.position
        if cfg.heat_refines == "lateral":
            # the ridge's vertex only for the time-averaged likelihood of ``spatiotemporal``:
            # one frame's divergence is too noisy for a parabola (on the viewpoint sweep its
            # vertex scattered more than the posterior mean), the mean over the cooling window
            # is not, and the vertex removes the one-sided region's pull (0.73 -> 0.36 mm)
            smooth_lik = cfg.method == "spatiotemporal"
            pos = self._lateral_only(
                prev, pos, pts if smooth_lik else None, likelihood if smooth_lik else None
            )
        if prev.predicted:
            # the predicted anchor may lie off a curved surface: onto the tangent plane there
            n_obs = surface_normal(normal_points, sel.position, cfg.normal_radius_m)
            if n_obs is None:
                return None
            pos = pos - float(np.dot(pos - sel.position, n_obs)) * n_obs
        n = surface_normal(normal_points, pos, cfg.normal_radius_m)
        if n is None:
            return None
        if prev.predicted:
            self.stats.hidden_confirmed += 1
            return ContactPoint(
                prev.index, prev.time_s, pos.copy(), n, 0.5 * sel.confidence, decided_at, "hidden"
            )
        return ContactPoint(prev.index, prev.time_s, pos.copy(), n, sel.confidence, decided_at)

    def _travel_direction(self, prev: FrameState) -> NDArray[np.float64] | None:
        """Unit direction of the finger's travel at frame ``prev`` from the anchors around it.

        A central chord between the last anchor before and the first after it that lie at least
        ``travel_chord_m`` away (one-sided at the ends of a track); None when the finger moved
        less (it rests: no reliable direction).
        """
        cfg = self.config
        if prev.predicted:
            return prev.travel
        a = prev.anchor.position
        before = after = None
        for k, _, p in self._track:
            if k < prev.index and np.linalg.norm(p - a) >= cfg.travel_chord_m:
                before = p
            elif k > prev.index and after is None and np.linalg.norm(p - a) >= cfg.travel_chord_m:
                after = p
        if after is not None and before is not None:
            d = after - before
        elif after is not None:
            d = after - a
        elif before is not None:
            d = a - before
        else:
            return None
        norm = float(np.linalg.norm(d))
        return d / norm if norm > 0 else None

    def _lateral_only(
        self,
        prev: FrameState,
        pos: NDArray[np.float64],
        pts: NDArray[np.float64] | None = None,
        likelihood: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """The contact point: the anchor, moved across the direction of travel by the heat trace only.

        The heat trace of a moving finger is a ridge along its track: it tells where the finger
        touched across the track, hardly along it (the older trace behind the contact is as
        warm, and its hottest and most diverging part lags the finger by about a contact
        radius, 2 mm on simulated lines). Along the track the anchor, measured in the frame
        itself, is the better estimate (``heat_refines`` in the configuration).

        Across the track the ridge's centre is the vertex of a parabola fitted to the
        likelihood's logarithm (the divergence's score) of the region's points in a slab
        ``lateral_slab_m`` wide along the track at the anchor: a region cut on one side (the
        hand still hiding part of the trace) shifts a weighted mean toward its seen side by up
        to a millimetre, not the vertex of the ridge it holds. Without a usable parabola (too
        few points on it, not peaked, its vertex outside the points) the posterior point's
        offset is kept.

        The contact point is then the inverse-variance weighted mean of the anchor and the
        heat's point across the track: the anchor moved by the offset times
        :meth:`_heat_weight` (``anchor_sigma_m``, ``heat_sigma_m``).
        """
        cfg = self.config
        a = prev.anchor.position
        bound = cfg.heat_max_offset_m if cfg.anchor_method == "fingertip" else 0.0
        weight = self._heat_weight(prev)
        travel = self._travel_direction(prev)
        if travel is None:
            if 0 < bound < float(np.linalg.norm(pos - a)):
                return a.copy()
            return a + weight * (pos - a)
        n = prev.anchor.normal
        if n is None:
            n = surface_normal(prev.sphere_points, a, cfg.normal_radius_m)
        if n is None:
            return a + weight * (pos - a)
        lateral = np.cross(n, travel)
        norm = float(np.linalg.norm(lateral))
        if norm < 0.5:  # the track runs along the normal: no tangent direction to keep
            return a + weight * (pos - a)
        lateral /= norm
        offset = float(np.dot(pos - a, lateral))
        if pts is not None and likelihood is not None and cfg.lateral_slab_m > 0:
            vertex = ridge_vertex(
                (pts - a) @ lateral,
                (pts - a) @ travel,
                likelihood,
                slab_m=cfg.lateral_slab_m,
                reach_m=cfg.effective_prior_sigma_m,
            )
            if vertex is not None:
                offset = vertex
        if 0 < bound < abs(offset):
            offset = 0.0  # the heat point lies beyond the finger's contact patch: not its trace
        return a + weight * offset * lateral

    def _heat_weight(self, prev: FrameState) -> float:
        """Weight of the heat's offset from the anchor in the contact point, in [0, 1].

        The inverse-variance weight ``anchor_sigma_m**2 / (anchor_sigma_m**2 + heat_sigma_m**2)``
        (``effective_heat_sigma_m``: the method's own when ``heat_sigma_m`` is None)
        for a fingertip anchor measured in its frame; 1 for a predicted anchor (the hand hid the
        finger: only the heat measured the contact) and for ``ring`` anchors (the centroid of
        the visible ring is not the contact).
        """
        cfg = self.config
        if prev.predicted or cfg.anchor_method != "fingertip":
            return 1.0
        va, vh = self._anchor_sigma_m(prev) ** 2, cfg.effective_heat_sigma_m**2
        if va + vh == 0:
            return 0.0
        return va / (va + vh)

    def _anchor_sigma_m(self, prev: FrameState) -> float:
        """The anchor's lateral sigma for the view of frame ``prev`` (:func:`view_anchor_sigma_m`)."""
        cfg = self.config
        if cfg.anchor_sigma_m == 0:
            return 0.0  # the anchor alone
        return view_anchor_sigma_m(
            prev.anchor.position, prev.anchor.normal, cfg.anchor_sigma_m, cfg.anchor_sigma_grazing_m
        )

    def _sample_pending(
        self,
        time_s: float,
        obj: NDArray[np.float64],
        temp: NDArray[np.float64],
        pix: NDArray[np.int64] | None,
    ) -> None:
        """Add this frame's temperature of every pending region's points (same pixel, else nearest neighbour)."""
        if not self._pending:
            return
        if pix is not None and all(p.pixels is not None for p in self._pending):
            order = np.argsort(pix)
            sorted_pix = pix[order]

            def lookup(pixels: NDArray[np.int64]) -> NDArray[np.float64]:
                out = np.full(len(pixels), np.nan)
                if len(sorted_pix):
                    j = np.clip(np.searchsorted(sorted_pix, pixels), 0, len(sorted_pix) - 1)
                    hit = sorted_pix[j] == pixels
                    out[hit] = temp[order[j[hit]]]
                return out

            for p in self._pending:
                assert p.pixels is not None
                p.times.append(float(time_s))
                p.samples.append(lookup(p.pixels))
                if p.stencil is not None and p.local_pixels is not None:
                    # the region's stencil (fixed geometry) on this frame's temperatures of the
                    # same pixels: the Laplacian followed in time (NaN where a neighbour is hidden)
                    p.divergences.append(p.stencil.apply(lookup(p.local_pixels)))
            return
        if len(obj) == 0:
            return
        allpts = np.concatenate([p.points for p in self._pending])
        tol = max(p.tolerance_m for p in self._pending)
        lo, hi = allpts.min(axis=0) - tol, allpts.max(axis=0) + tol
        near = np.flatnonzero(np.all((obj >= lo) & (obj <= hi), axis=1))
        if len(near) == 0:
            for p in self._pending:
                p.times.append(float(time_s))
                p.samples.append(np.full(len(p.points), np.nan))
            return
        tree = cKDTree(obj[near])
        for p in self._pending:
            d, j = tree.query(p.points, k=1, distance_upper_bound=p.tolerance_m)
            ok = np.isfinite(d)
            s = np.full(len(p.points), np.nan)
            s[ok] = temp[near[j[ok]]]
            p.times.append(float(time_s))
            p.samples.append(s)

    def _finalize_pending(self, time_s: float) -> list[ContactPoint]:
        cfg = self.config
        out: list[ContactPoint] = []
        keep: list[_Pending] = []
        for p in self._pending:
            if time_s - p.decided_time_s < cfg.cooling_window_s:
                keep.append(p)
                continue
            rates = cooling_rates(np.array(p.times), np.array(p.samples), cfg.cooling_min_samples)
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: unresolved points
                divergence = np.nanmean(np.array(p.divergences), axis=0)
            lik = region_likelihood("spatiotemporal", p.temperature_c, divergence, rates, cfg)
            cp = self._select(p.frame, p.decided_at, p.points, lik, p.normal_points)
            if cp is None:
                continue
            if self._smoother is None:
                out.append(cp)
            else:
                out += self._smoother.push(cp, p.frame.anchor.position)
        self._pending = keep
        return out
