"""The fingertip hidden after a touch: followed by prediction, confirmed later by the heat.

Seen from above or from behind the hand, the knuckles, the wrist or the fingertip's own depth
shadow can hide the finger for a few frames while it still slides (``hidden_max_s``). The
:class:`HiddenFollower` collects those frames after the last touch seen and gives them
predicted anchors: between the touches around them when the fingertip reappears, or onward
along the last second's motion (a least-squares quadratic of the anchors) when it does not,
as long as the prediction's standard error stays under ``hidden_max_sigma_m``. The estimator
then treats them as touches whose heat must confirm them
(:class:`~thermoteach_app.core.estimator.pipeline.ContactEstimator`).

Lengths in metres, times in seconds, points in the 3D sensor frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.estimator.anchors import Anchor
from thermoteach_app.core.estimator.candidates import sphere_indices
from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.frame_state import FrameState, surface_density_per_m2

#: The recent anchors: (frame index, time s, position (3,) m).
Track = list[tuple[int, float, NDArray[np.float64]]]

#: A fitted fingertip anchor's 3D error, metres: 0.3-0.7 mm against the simulator's true contact
#: on its strokes (``docs/results.md``). The hidden finger's prediction takes it as the least
#: error of the anchors it extrapolates, so that three anchors in a row do not pass for a sure track.
ANCHOR_SIGMA_M = 0.0003


class HiddenFollower:
    """The hidden run after the last touch seen (see the module docstring).

    ``stats`` is the estimator's :class:`~thermoteach_app.core.estimator.pipeline.EstimatorStats`
    (``frames_hidden`` and ``hidden_uncertain`` are counted here).
    """

    def __init__(self, config: EstimatorConfig, stats: Any) -> None:
        self.config = config
        self.stats = stats
        #: the last touch seen, the finger's motion then (:meth:`track_motion`) and the hidden
        #: frames since (index, time s, predicted position, object points around it)
        self.last_touch: FrameState | None = None
        self.motion: NDArray[np.float64] | None = None
        self._sigma: tuple[NDArray[np.float64], float, int] | None = None
        self.frames: list[tuple[int, float, NDArray[np.float64], NDArray[np.float64]]] = []

    def step(
        self,
        index: int,
        time_s: float,
        anchor: Anchor | None,
        verdict: str,
        track: Track,
        surface: NDArray[np.float64],
        obj: NDArray[np.float64],
    ) -> list[FrameState]:
        """Follow a fingertip hidden after a touch (``hidden_max_s``); returns the frames to pair.

        A frame joins the hidden run when a hand is there, no fingertip is seen, and the spot
        the finger was heading for is not visible either (the hand or its depth shadow covers
        it): the finger may still be sliding. The run ends with the next touch (its frames are
        placed between the two touches), or when the spot is seen, the fingertip is seen above
        the surface, the hand leaves or ``hidden_max_s`` passes (placed onward along the last
        velocity). Either way the heat decides each frame later, as for any touch.

        ``verdict`` is the frame's fingertip verdict ("touch", "hover", "unseen", "none"),
        ``track`` the recent anchors (frame index, time s, position), ``surface`` the points the
        fingertip was fitted over and ``obj`` the frame's object points.
        """
        cfg = self.config
        if anchor is not None:
            out = self.close(anchor, track) if self.frames else []
            self.last_touch = FrameState(index, time_s, anchor, np.empty((0, 3)))
            self.motion = None
            return out
        last = self.last_touch
        if last is None:
            return []
        if verdict == "unseen" and time_s - last.time_s <= cfg.hidden_max_s:
            if self.motion is None:
                self.motion = self.track_motion(track, last.time_s)
            dt = time_s - last.time_s
            pos = self.motion.T @ np.array([1.0, dt, dt * dt])
            near = obj[sphere_indices(obj, pos, cfg.neighbourhood_radius_m + 0.01)]
            if not self.spot_visible(pos, surface, near):
                self.frames.append((index, time_s, pos, near))
                self.stats.frames_hidden += 1
                return []
        out = self.close(None, track)
        self.last_touch = None  # the run is over: nothing later is followed from that touch
        return out

    def track_motion(self, track: Track, time_s: float) -> NDArray[np.float64]:
        """The finger's motion up to ``time_s``, fitted to the recent anchors.

        (3, 3) coefficients c of p(t) = c0 + c1 dt + c2 dt^2 (metres, seconds;
        dt = t - ``time_s``): a least-squares quadratic over the anchors of
        the last second (curved strokes: an arc of 50 mm radius leaves a straight prediction
        2 mm off after 15 mm), linear over less than 0.5 s of them, at rest over less than 0.1 s.
        Sets the prediction's error model, the prediction's standard error as a function of dt
        (:meth:`prediction_sigma_m`).
        """
        recent = [(t, p) for _, t, p in track if time_s - 1.0 <= t <= time_s]
        self._sigma = None
        if not recent:
            assert self.last_touch is not None
            return np.array([self.last_touch.anchor.position, np.zeros(3), np.zeros(3)])
        t = np.array([r[0] for r in recent]) - time_s
        p = np.array([r[1] for r in recent])
        span = float(t[-1] - t[0])
        degree = 2 if span >= 0.5 and len(t) >= 5 else 1 if span >= 0.1 else 0
        coeffs = np.zeros((3, 3))
        design = np.vander(t, degree + 1, increasing=True)
        sol, *_ = np.linalg.lstsq(design, p, rcond=None)
        coeffs[: degree + 1] = sol
        # the anchors' 3D error: their residual variance (per axis, summed) where the fit has
        # enough of them to say, never less than a fitted fingertip's own error; (X^T X)^-1
        # carries it to a prediction at any dt
        dof = len(t) - (degree + 1)
        var = ANCHOR_SIGMA_M**2
        if dof >= 1:
            var = max(var, float(np.sum((p - design @ sol) ** 2)) / dof)
        self._sigma = (np.linalg.pinv(design.T @ design), var, degree)
        return coeffs

    def prediction_sigma_m(self, dt: float) -> float:
        """Standard error (metres) of the hidden finger's predicted position ``dt`` seconds after the last touch.

        ``sqrt(s^2 x^T (X^T X)^-1 x)`` with ``x = (1, dt, dt^2)`` up to the fit's degree and
        ``s^2`` the residual variance of the fit (3D, at least ``ANCHOR_SIGMA_M`` squared):
        the least-squares prediction's error, which grows as the prediction leaves the fitted
        span. 0 without a fit (no anchor in the last second).
        """
        if self._sigma is None:
            return 0.0
        cov, var, degree = self._sigma
        x = np.array([1.0, dt, dt * dt])[: degree + 1]
        return float(np.sqrt(max(var * float(x @ cov @ x), 0.0)))

    def spot_visible(
        self, pos: NDArray[np.float64], surface: NDArray[np.float64], near: NDArray[np.float64]
    ) -> bool:
        """Whether the footprint around ``pos`` is seen in this frame (half its points at the spacing)."""
        cfg = self.config
        # the surface's density near the predicted spot, from this frame's points there
        density = surface_density_per_m2(near)
        if density <= 0:
            return False
        seen = len(sphere_indices(surface, pos, cfg.footprint_radius_m))
        return seen >= max(cfg.min_footprint_visible, 0.5) * np.pi * cfg.footprint_radius_m**2 * density

    def close(self, anchor: Anchor | None, track: Track) -> list[FrameState]:
        """The hidden run's frames as touches with predicted anchors (see :meth:`step`)."""
        cfg = self.config
        last = self.last_touch
        out: list[FrameState] = []
        if last is None or not self.frames:
            self.frames = []
            return out
        a0 = last.anchor.position
        motion = self.motion if self.motion is not None else np.zeros((3, 3))
        chord_travel: NDArray[np.float64] | None = None
        if anchor is not None:
            t1 = track[-1][1] if track else self.frames[-1][1]
            chord = anchor.position - a0
            if np.linalg.norm(chord) >= cfg.travel_chord_m:
                chord_travel = chord / np.linalg.norm(chord)
        for index, t, pos, near in self.frames:
            travel = chord_travel
            if anchor is not None:
                w = (t - last.time_s) / max(t1 - last.time_s, 1e-9)
                pos = a0 + w * (anchor.position - a0)
            else:
                if self.prediction_sigma_m(t - last.time_s) > cfg.hidden_max_sigma_m:
                    # onward, the prediction only grows less sure: the rest of the run too
                    self.stats.hidden_uncertain += 1
                    continue
                v = motion[1] + 2.0 * motion[2] * (t - last.time_s)
                speed = float(np.linalg.norm(v))
                travel = v / speed if speed > 0.002 else None
            sphere = near[sphere_indices(near, pos, cfg.neighbourhood_radius_m)]
            predicted = Anchor(
                position=pos,
                ring_size=0,
                touch_distance_m=last.anchor.touch_distance_m,
                finger_radius_m=last.anchor.finger_radius_m,
                normal=last.anchor.normal,
            )
            out.append(FrameState(index, t, predicted, sphere, predicted=True, travel=travel))
        self.frames = []
        return out
