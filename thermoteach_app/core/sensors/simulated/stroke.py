"""The stroke: the path on the surface, its timing and pressure, and the fingertip's motion.

Paths are drawn in the object's xy plane (the table frame, metres) and projected straight
down onto the object's top surface; times follow the 3D arc length at constant speed.
Timeline: hover above the start, approach, stroke (contact), lift-off, retreat. The stroke may
hold still on the way (:class:`Hold`): a pause (the finger rests on the surface, pressure kept)
or a lift (the finger rises to a height and touches down again at the same point), and may rest
at its end before the lift-off.

Times of the dense path (``StrokePlan.times_s``, ``StrokeTruth.times_s``) are the times the
contact centre *first* reaches each point: a pause adds its duration to every point after it,
the paused point itself keeps its arrival time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.heat import ContactSamples
from thermoteach_app.core.sensors.simulated.scene import Mesh, build_scene, cast

F64 = NDArray[np.float64]

#: Spacing of the dense stroke polyline and of the heat samples, metres (well below the
#: thermal camera's 1.3 mm pixel and the trace's 5 mm width).
SAMPLE_SPACING_M = 0.0005
#: How far the hand retreats (m) and over how long (s) after the lift-off.
RETREAT_M, RETREAT_S = 0.15, 1.0


def path_xy(cfg: SimulationConfig) -> F64:
    """Vertices (N, 2) of the stroke's path in the object's xy plane, metres (densely sampled for curves)."""
    length = cfg.length_m
    if cfg.stroke == "line":
        return np.array([[-length / 2, 0.0], [length / 2, 0.0]])
    if cfg.stroke == "arc":
        sweep = 2 * np.pi / 3
        r = length / sweep
        th = np.linspace(np.pi / 2 + sweep / 2, np.pi / 2 - sweep / 2, 400)
        pts = r * np.stack([np.cos(th), np.sin(th)], axis=1)
        pts[:, 1] -= (r + r * np.cos(sweep / 2)) / 2
        return pts
    if cfg.stroke == "zigzag":
        legs, amp = 4, length / 10
        leg = length / legs
        dx = np.sqrt(leg**2 - (2 * amp) ** 2)
        xs = (np.arange(legs + 1) - legs / 2) * dx
        ys = np.where(np.arange(legs + 1) % 2 == 0, -amp, amp)
        return np.stack([xs, ys], axis=1)
    if cfg.stroke == "spiral":
        # Archimedean spiral outward from r0 with a 20 mm pitch (twice a finger's contact width,
        # so that neighbouring turns stay apart); the number of turns sets the length.
        r0, pitch = 0.006, 0.02
        lo, hi = 0.0, 20.0
        for _ in range(60):
            turns = (lo + hi) / 2
            th = np.linspace(0.0, 2 * np.pi * turns, 4000)
            r = r0 + pitch * th / (2 * np.pi)
            p = r[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
            if np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)) < length:
                lo = turns
            else:
                hi = turns
        return p
    assert cfg.polyline_object_m is not None
    return np.asarray(cfg.polyline_object_m, dtype=np.float64)


def _resample(xy: F64, spacing: float) -> F64:
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        raise ValueError("SimulationConfig.polyline_object_m: the path has zero length")
    n = max(2, int(np.ceil(s[-1] / spacing)) + 1)
    si = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(si, s, xy[:, 0]), np.interp(si, s, xy[:, 1])], axis=1)


def project_onto(obj: Mesh, xy: F64) -> tuple[F64, F64]:
    """Project (N, 2) xy points straight down onto ``obj``: surface points (N, 3) and upward normals (N, 3)."""
    scene, _ = build_scene([obj])
    top = float(obj.vertices[:, 2].max()) + 0.5
    origins = np.column_stack([xy, np.full(xy.shape[0], top)])
    dirs = np.tile([0.0, 0.0, -1.0], (xy.shape[0], 1))
    ans = cast(scene, origins, dirs)
    t = ans["t_hit"].astype(np.float64)
    bad = ~np.isfinite(t)
    if np.any(bad):
        x, y = xy[np.flatnonzero(bad)[0]]
        raise ValueError(
            f"SimulationConfig.stroke: the path leaves the object at ({x:.3f}, {y:.3f}) m "
            "(shorten length_m or move the polyline onto the object)"
        )
    pts = origins + dirs * t[:, None]
    n = ans["primitive_normals"].astype(np.float64)
    n[n[:, 2] < 0] *= -1
    return pts, n


def _smoothstep(x: F64 | float) -> F64:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


@dataclass(frozen=True)
class Hold:
    """The contact centre holding still at one arc length for a while.

    Attributes
    ----------
    kind:
        ``"pause"`` (the finger rests on the surface, pressure kept) or ``"lift"`` (it rises to
        ``height_m`` above the surface and touches down again at the same point).
    at_m:
        Arc length along the path, metres.
    t_start_s, t_end_s:
        When the hold begins and ends, seconds; a lift is out of contact in between.
    height_m:
        Fingertip height reached by a lift (0 for a pause).
    """

    kind: str
    at_m: float
    t_start_s: float
    t_end_s: float
    height_m: float = 0.0

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s

    def to_list(self) -> list[float]:
        """[at_m, t_start_s, t_end_s] (and height_m for a lift), for the JSON truth."""
        out = [self.at_m, self.t_start_s, self.t_end_s]
        return [*out, self.height_m] if self.kind == "lift" else out


@dataclass
class StrokePlan:
    """The planned stroke in the world frame.

    Attributes
    ----------
    points, normals:
        (M, 3) dense true contact path on the surface (m) and its outward normals.
    arclength_m:
        (M,) arc length along the path from its start.
    times_s:
        (M,) time the contact centre passes each point.
    pressure:
        (M,) normalized finger pressure (1 = nominal).
    contact_radius_m:
        (M,) radius of the contact patch.
    t_touch_s, t_lift_s:
        Touch-down at the path's start and lift-off at its end, seconds.
    duration_s:
        Length of the recording, seconds.
    soft_tip:
        Whether the fingertip flattens on the surface (its sphere is pressed in by
        ``r - sqrt(r^2 - a^2)``, so the flat patch has radius a exactly) or is rigid (pressed in by
        the shallow-indentation approximation ``a^2 / 2r`` of Hertz contact).
    holds:
        Pauses and lifts on the way, in time order.
    rest_end_s:
        How long the finger rests at the path's end before the lift-off (``t_lift_s`` includes it).
    """

    points: F64
    normals: F64
    arclength_m: F64
    times_s: F64
    pressure: F64
    contact_radius_m: F64
    t_touch_s: float
    t_lift_s: float
    duration_s: float
    speed_m_s: float
    finger_radius_m: float
    hover_height_m: float
    approach_s: float
    lift_s: float
    retreat_dir: F64
    soft_tip: bool = False
    holds: tuple[Hold, ...] = ()
    rest_end_s: float = 0.0

    @property
    def has_holds(self) -> bool:
        """Whether the stroke stops anywhere (a pause, a lift or a rest at the end)."""
        return bool(self.holds) or self.rest_end_s > 0

    @property
    def lifts(self) -> tuple[Hold, ...]:
        return tuple(h for h in self.holds if h.kind == "lift")

    def contact_intervals(self) -> list[tuple[float, float]]:
        """The (start, end) times (s) the finger touches the surface: touch-down to lift-off, cut by the lifts."""
        out, t0 = [], self.t_touch_s
        for h in self.lifts:
            out.append((t0, h.t_start_s))
            t0 = h.t_end_s
        out.append((t0, self.t_lift_s))
        return out

    def first_time_at(self, s: F64) -> F64:
        """Time (s) the contact centre first reaches arc lengths ``s`` (m); inf beyond the path's end.

        Arc lengths before the start extrapolate at the stroke's speed (times before the touch-down).
        """
        s = np.asarray(s, dtype=np.float64)
        held = np.zeros_like(s)
        for h in self.holds:
            held += np.where(s > h.at_m, h.duration_s, 0.0)
        t = self.t_touch_s + s / self.speed_m_s + held
        return np.where(s > self.arclength_m[-1], np.inf, t)

    def contact_samples(
        self,
        delta_c_k: float,
        sigma0_m: float,
        nominal_radius_m: float,
        surface_response: Callable[[F64, F64], F64] | None = None,
    ) -> ContactSamples:
        """Heat samples: one per path point and contact, covered while the contact patch lies over it.

        ``delta_c_k`` is the contact excess T_c - T_object (K) of a full contact, scaled by
        :func:`contact_quality` of the local pressure; ``sigma0_m`` the lateral width at nominal
        pressure, scaled like the contact radius. A point stays covered while the contact centre
        is within the contact radius of it, so a pause lengthens the dwell of the points under
        the resting finger. A point covered before and after a lift becomes two samples; the
        second contact reaches less excess because the surface there is still warm from the first:
        its excess is scaled by ``1 - surface_response(gap, first dwell)`` (the normalized
        surface excess left at the re-touch; an approximation of the linear heat equation's exact
        answer, which ignores the lateral spread over the gap).
        """
        v = self.speed_m_s
        a = self.contact_radius_m
        ds = np.gradient(self.arclength_m)
        quality = delta_c_k * contact_quality(self.pressure)
        sigma0 = sigma0_m * a / nominal_radius_m
        if not self.has_holds:
            start = np.maximum(self.t_touch_s, self.times_s - a / v)
            end = np.minimum(self.t_lift_s, self.times_s + a / v)
            return ContactSamples(
                points=self.points.copy(),
                t_end_s=end,
                dwell_s=np.maximum(end - start, 1e-3),
                delta_c_k=quality,
                sigma0_m=sigma0,
                ds_m=ds,
            )
        enter = self.first_time_at(self.arclength_m - a)
        leave = self.first_time_at(self.arclength_m + a)
        idx, t0s, t1s, prev_end, prev_dwell = [], [], [], [], []
        last_end = np.full(a.size, np.nan)
        last_dwell = np.full(a.size, np.nan)
        for c0, c1 in self.contact_intervals():
            t0 = np.maximum(enter, c0)
            t1 = np.minimum(leave, c1)
            k = np.flatnonzero(t1 > t0)
            idx.append(k)
            t0s.append(t0[k])
            t1s.append(t1[k])
            prev_end.append(last_end[k])
            prev_dwell.append(last_dwell[k])
            last_end[k] = t1[k]
            last_dwell[k] = t1[k] - t0[k]
        k = np.concatenate(idx)
        t0, t1 = np.concatenate(t0s), np.concatenate(t1s)
        pe, pd = np.concatenate(prev_end), np.concatenate(prev_dwell)
        scale = np.ones(k.size)
        again = np.isfinite(pe)
        if np.any(again) and surface_response is not None:
            scale[again] = np.clip(1.0 - surface_response(t0[again] - pe[again], pd[again]), 0.0, 1.0)
        return ContactSamples(
            points=self.points[k].copy(),
            t_end_s=t1,
            dwell_s=np.maximum(t1 - t0, 1e-3),
            delta_c_k=quality[k] * scale,
            sigma0_m=sigma0[k],
            ds_m=ds[k],
        )

    def in_contact(self, t: float) -> bool:
        """Whether the fingertip touches the surface at time ``t`` (s): not before the touch-down, during a lift or after the lift-off."""
        if not self.t_touch_s <= t <= self.t_lift_s:
            return False
        return not any(h.t_start_s < t < h.t_end_s for h in self.lifts)

    def indentation_m(self, a: float) -> float:
        """How far (m) the tip sphere's centre comes closer to the surface than its radius, for contact radius ``a``."""
        r = self.finger_radius_m
        if self.soft_tip:
            return r - float(np.sqrt(max(r * r - a * a, 0.0)))
        return a * a / (2 * r)

    def arclength_at(self, t: F64 | float) -> F64:
        """Arc length (m) of the contact centre (or the point under the lifted fingertip) at times ``t`` (s)."""
        tt = np.asarray(t, dtype=np.float64)
        if not self.holds:
            return np.clip((tt - self.t_touch_s) * self.speed_m_s, 0.0, self.arclength_m[-1])
        knots_t, knots_s = [self.t_touch_s], [0.0]
        for h in self.holds:
            knots_t += [h.t_start_s, h.t_end_s]
            knots_s += [h.at_m, h.at_m]
        end = float(self.arclength_m[-1])
        knots_t.append(knots_t[-1] + (end - knots_s[-1]) / self.speed_m_s)
        knots_s.append(end)
        return np.interp(tt, knots_t, knots_s)

    def _lift_height(self, t: float) -> tuple[Hold, float] | None:
        """The lift under way at ``t`` and the fraction (0..1) of its height reached, or None."""
        for h in self.lifts:
            if h.t_start_s < t < h.t_end_s:
                ramp = min(self.lift_s, h.duration_s / 3)
                up = float(_smoothstep((t - h.t_start_s) / max(ramp, 1e-9)))
                down = float(_smoothstep((h.t_end_s - t) / max(ramp, 1e-9)))
                return h, min(up, down)
        return None

    def state(self, t: float) -> tuple[F64, F64, F64, float]:
        """Fingertip at time ``t``: contact/foot point (3,), surface normal (3,), tip sphere centre (3,), pressure.

        The foot point is the surface point under the fingertip (the contact point while in
        contact); the pressure is 0 while lifted.
        """
        s_t = self.arclength_at(t)
        foot = np.array([np.interp(s_t, self.arclength_m, self.points[:, k]) for k in range(3)])
        nrm = np.array([np.interp(s_t, self.arclength_m, self.normals[:, k]) for k in range(3)])
        nrm /= np.linalg.norm(nrm)
        a = float(np.interp(s_t, self.arclength_m, self.contact_radius_m))
        indent = self.indentation_m(a)
        r = self.finger_radius_m
        if t < self.t_touch_s:
            f = _smoothstep((self.t_touch_s - t) / max(self.approach_s, 1e-9))
            height = -indent + (self.hover_height_m + indent) * float(f)
            return foot, nrm, foot + nrm * (r + height), 0.0
        if t <= self.t_lift_s:
            lifted = self._lift_height(t) if self.holds else None
            if lifted is not None:
                hold, f_up = lifted
                height = -indent + (hold.height_m + indent) * f_up
                return foot, nrm, foot + nrm * (r + height), 0.0
            p = float(np.interp(s_t, self.arclength_m, self.pressure))
            return foot, nrm, foot + nrm * (r - indent), p
        f = float(_smoothstep((t - self.t_lift_s) / max(self.lift_s, 1e-9)))
        g = float(_smoothstep((t - self.t_lift_s - self.lift_s) / RETREAT_S))
        height = -indent + (self.hover_height_m + indent) * f + 0.05 * g
        return foot, nrm, foot + nrm * (r + height) + self.retreat_dir * (RETREAT_M * g), 0.0


#: Pressure (normalized) at which the skin-object thermal contact conductance is half its
#: saturation value: a light touch has little real contact area, so less of the contact
#: temperature reaches the surface (contact resistance).
CONTACT_HALF_PRESSURE = 0.5


def contact_quality(pressure: F64) -> F64:
    """Fraction (M,) of the ideal contact excess reached at normalized pressure (M,); 1 at nominal pressure."""
    p = np.asarray(pressure, dtype=np.float64)
    return p * (1.0 + CONTACT_HALF_PRESSURE) / (p + CONTACT_HALF_PRESSURE)


def pressure_profile(s: F64, variation: float, rng: np.random.Generator, mean: float = 1.0) -> F64:
    """Normalized pressure (M,) along arc length ``s`` (M,) m: ``mean`` x (1 +- ``variation``), smooth (30 to 100 mm waves)."""
    f = np.zeros_like(s)
    for _ in range(3):
        lam = rng.uniform(0.03, 0.10)
        f += rng.uniform(0.5, 1.0) * np.sin(2 * np.pi * s / lam + rng.uniform(0, 2 * np.pi))
    f /= max(float(np.max(np.abs(f))), 1e-9)
    return np.clip(mean * np.clip(1.0 + variation * f, 0.2, 2.0), 0.1, 4.0)


def plan_stroke(cfg: SimulationConfig, obj: Mesh, rng: np.random.Generator) -> StrokePlan:
    """Project the configured path onto ``obj``, time it and give it a pressure profile.

    Generated shapes are scaled so that their length on the surface is ``cfg.length_m``; a
    user's polyline keeps its own size.
    """
    xy = path_xy(cfg)
    for _ in range(3):
        dense = _resample(xy, SAMPLE_SPACING_M / 4)
        pts, _ = project_onto(obj, dense)
        s3 = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if cfg.stroke == "polyline" or abs(s3[-1] - cfg.length_m) < 1e-4:
            break
        # length_m is the length on the surface: shrink the drawn shape about its centre.
        centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
        xy = centre + (xy - centre) * (cfg.length_m / s3[-1])
    n = max(2, int(np.ceil(s3[-1] / SAMPLE_SPACING_M)) + 1)
    si = np.linspace(0.0, s3[-1], n)
    xy_i = np.stack([np.interp(si, s3, dense[:, 0]), np.interp(si, s3, dense[:, 1])], axis=1)
    points, normals = project_onto(obj, xy_i)
    arclength = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    pressure = pressure_profile(arclength, cfg.pressure_variation, rng, cfg.pressure)
    radius = cfg.contact_radius_m * np.cbrt(pressure)
    t_touch = cfg.hover_s + cfg.approach_s
    times = t_touch + arclength / cfg.speed_m_s
    holds = plan_holds(cfg, float(arclength[-1]), t_touch)
    if holds:
        for h in holds:
            times = times + np.where(arclength > h.at_m, h.duration_s, 0.0)
    t_lift = float(times[-1])
    if holds or cfg.rest_end_s > 0:
        t_lift += sum(h.duration_s for h in holds if h.at_m >= arclength[-1]) + cfg.rest_end_s
    duration = cfg.seconds if cfg.seconds is not None else t_lift + cfg.lift_s + cfg.tail_s
    az = np.deg2rad(cfg.hand_azimuth_deg)
    return StrokePlan(
        points=points,
        normals=normals,
        arclength_m=arclength,
        times_s=times,
        pressure=pressure,
        contact_radius_m=radius,
        t_touch_s=t_touch,
        t_lift_s=t_lift,
        duration_s=float(duration),
        speed_m_s=cfg.speed_m_s,
        finger_radius_m=cfg.finger_width_m / 2,
        hover_height_m=cfg.hover_height_m,
        approach_s=cfg.approach_s,
        lift_s=cfg.lift_s,
        retreat_dir=np.array([np.cos(az), np.sin(az), 0.0]),
        soft_tip=cfg.soft_fingertip,
        holds=holds,
        rest_end_s=cfg.rest_end_s,
    )


def plan_holds(cfg: SimulationConfig, length_m: float, t_touch_s: float) -> tuple[Hold, ...]:
    """The configured pauses and lifts as :class:`Hold` in arc-length (and so time) order.

    Raises
    ------
    ValueError
        A pause beyond the path's end or a lift not strictly inside the path (naming the field).
    """
    events = [("pause", at, d) for at, d in cfg.pauses] + [("lift", at, d) for at, d in cfg.lifts]
    events.sort(key=lambda e: e[1])  # stable: a pause before a lift at the same point
    holds, t, s_prev = [], t_touch_s, 0.0
    for kind, at, dur in events:
        name = "pauses" if kind == "pause" else "lifts"
        if at > length_m + 1e-9 or (kind == "lift" and at >= length_m):
            raise ValueError(
                f"SimulationConfig.{name}: a {kind} at {at:g} m lies beyond the stroke's "
                f"{length_m:.4g} m" + (" (a lift must lie before the end)" if kind == "lift" else "")
            )
        at = min(at, length_m)
        t += (at - s_prev) / cfg.speed_m_s
        holds.append(Hold(kind, at, t, t + dur, cfg.lift_height_m if kind == "lift" else 0.0))
        t += dur
        s_prev = at
    return tuple(holds)
