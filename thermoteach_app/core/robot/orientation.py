"""Tool orientation from surface normals: tool z into the surface, smooth roll about it.

Paper section 7: the tool moves perpendicular to the surface. The tool's z axis is the
inverted surface normal (normals point out of the surface, toward the sensor side); the
rotation about the tool axis (the roll) is free, and is chosen so that it changes smoothly:

* ``"travel"`` (alias ``"path"``): the tool x axis follows the direction of travel, measured as
  the chord over a window of arc length (not the tangent between two noisy points) and only
  where the finger moves reliably (the chord at least half the window, the finger faster than
  a creep). Elsewhere (stalls, hairpins, the very ends) the roll is interpolated between the
  reliable neighbours, or held. The roll is then smoothed and its rate bounded (radians per
  metre of path): a corner is blended over ``turn / rate`` of path instead of spun on the spot.
* ``"fixed"``: a constant roll about the tool axis relative to the base: the tool x axis is the
  base-frame reference heading projected onto the tangent plane, turned by ``roll_offset_rad``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.geometry import as_points3, pca_normals

F64 = NDArray[np.float64]
RollMode = Literal["travel", "path", "fixed"]


def estimate_normals(
    points: ArrayLike,
    queries: ArrayLike,
    radius_m: float = 0.01,
    viewpoint: ArrayLike = (0.0, 0.0, 0.0),
    min_neighbours: int = 6,
) -> F64:
    """Surface normals at query positions by PCA of the object's points around each one.

    Parameters
    ----------
    points:
        (M, 3) object points, metres, any frame (the sensor frame in practice).
    queries:
        (N, 3) positions where a normal is wanted (contact points), same frame.
    radius_m:
        Neighbourhood radius. 10 mm: about 10 point spacings of a sub-millimetre 3D sensor, wide
        enough to average its noise, narrow enough to follow a finger-sized curvature.
    viewpoint:
        (3,) a point on the outer side of the surface; normals are flipped toward it. The
        sensor's origin (the default, in the sensor frame) sees the surface from outside.
    min_neighbours:
        Fewer neighbours than this gives a NaN normal (not enough support for a plane).

    Returns
    -------
    (N, 3) unit normals, pointing out of the surface toward ``viewpoint``; NaN rows where the
    neighbourhood is too small.
    """
    return pca_normals(
        as_points3(points, "points", finite=True),
        as_points3(queries, "queries", finite=True),
        radius_m,
        viewpoint=viewpoint,
        min_neighbours=min_neighbours,
    )


def _project_unit(v: F64, z: F64) -> tuple[F64, NDArray[np.bool_]]:
    """Component of rows ``v`` orthogonal to unit rows ``z``, normalized; flag of degenerate rows."""
    p = v - np.sum(v * z, axis=1, keepdims=True) * z
    n = np.linalg.norm(p, axis=1)
    good = n > 1e-6
    p[good] /= n[good, None]
    return p, good


def tangent_references(tool_z: F64, reference_x: ArrayLike = (1.0, 0.0, 0.0), transport: bool = False) -> F64:
    """(N, 3) unit reference directions in the tangent planes of (N, 3) unit tool axes.

    The base-frame ``reference_x`` projected onto each tangent plane (base y where the
    reference is along the axis). With ``transport``, each row is instead the previous row
    projected onto the next plane (parallel transport), so the reference never jumps even
    where the surface turns through the reference direction.
    """
    z = np.asarray(tool_z, dtype=np.float64)
    n = z.shape[0]
    ref = np.asarray(reference_x, dtype=np.float64).reshape(3)
    e, good = _project_unit(np.broadcast_to(ref, (n, 3)).copy(), z)
    alt, _ = _project_unit(np.broadcast_to(np.array([0.0, 1.0, 0.0]), (n, 3)).copy(), z)
    e[~good] = alt[~good]
    if transport and n > 1:
        for i in range(1, n):
            v = e[i - 1] - (e[i - 1] @ z[i]) * z[i]
            norm = np.linalg.norm(v)
            if norm > 1e-6:
                e[i] = v / norm
    return e


def travel_headings(
    positions: ArrayLike,
    times_s: ArrayLike | None = None,
    window_m: float = 0.015,
    min_speed_m_s: float = 0.002,
) -> tuple[F64, NDArray[np.bool_]]:
    """Direction of travel (N, 3) as the chord over a window of arc length, and where it is reliable.

    Parameters
    ----------
    positions:
        (N, 3) points in travel order, metres.
    times_s:
        (N,) their times; with them a window crossed slower than ``min_speed_m_s`` is unreliable.
    window_m:
        Arc length of the window centred on each point (shifted inward at the ends): 15 mm, five
        estimator steps at 30 mm/s and 10 Hz, so a 0.5 mm jitter tilts the chord by about 2
        degrees.
    min_speed_m_s:
        Creeping slower than this is the estimator's noise, not a direction.

    Returns
    -------
    (N, 3) unit chords (zero rows where undefined) and (N,) reliable flags: a full window (not
    cut by an end of the stroke), at least half the window long, its chord at least half its
    arc length.
    """
    p = as_points3(positions, "positions", finite=True)
    n = p.shape[0]
    if n < 2:
        return np.zeros((n, 3)), np.zeros(n, dtype=bool)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    lo = np.clip(s - window_m / 2, 0.0, s[-1])
    hi = np.clip(s + window_m / 2, 0.0, s[-1])

    def at(q: F64) -> F64:
        return np.stack([np.interp(q, s, p[:, k]) for k in range(3)], axis=1)

    chord = at(hi) - at(lo)
    length = np.linalg.norm(chord, axis=1)
    span = hi - lo
    # a window cut short by an end averages less jitter: only full windows count (a stroke
    # shorter than the window has none)
    full = span >= min(window_m, s[-1]) - 1e-12
    reliable = full & (span >= window_m / 2) & (length >= 0.5 * span) & (length > 1e-9)
    if times_s is not None:
        t = np.asarray(times_s, dtype=np.float64).reshape(n)
        dt = np.interp(hi, s, t) - np.interp(lo, s, t)
        with np.errstate(divide="ignore", invalid="ignore"):
            reliable &= np.where(dt > 0, span / dt, np.inf) >= min_speed_m_s
    out = np.zeros((n, 3))
    ok = length > 1e-12
    out[ok] = chord[ok] / length[ok, None]
    return out, reliable


def lipschitz_midpoint(values: ArrayLike, s: ArrayLike, max_rate: float) -> F64:
    """A function close to ``values`` (N,) at increasing ``s`` (N,) with slope at most ``max_rate``.

    The mean of the lower and upper Lipschitz envelopes (``max_j v_j - r |s - s_j|`` and
    ``min_j v_j + r |s - s_j|``) is a closest ``r``-Lipschitz function in the largest
    deviation (half the largest violation), vectorized as running extrema; but across a step
    one envelope is flat, so it ramps at only ``r / 2``. It is therefore taken at rate ``2 r``
    first (a step becomes a ramp of slope ``r`` centred on it, as fast as allowed) and then at
    ``r`` (which leaves an ``r``-Lipschitz input as it is and bounds the rest). The result
    changes by at most ``max_rate * ds`` between samples.

    >>> lipschitz_midpoint([0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 2.0, 3.0], 0.5).tolist()
    [0.0, 0.25, 0.75, 1.0]
    """
    return _midpoint(_midpoint(values, s, 2.0 * max_rate), s, max_rate)


def _midpoint(values: ArrayLike, s: ArrayLike, max_rate: float) -> F64:
    """Mean of the lower and upper ``max_rate``-Lipschitz envelopes of ``values`` over ``s``."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    x = np.asarray(s, dtype=np.float64).reshape(v.shape)
    if v.size < 2:
        return v.copy()
    r = float(max_rate)
    upper = np.minimum(
        r * x + np.minimum.accumulate(v - r * x),
        -r * x + np.minimum.accumulate((v + r * x)[::-1])[::-1],
    )
    lower = np.maximum(
        -r * x + np.maximum.accumulate(v + r * x),
        r * x + np.maximum.accumulate((v - r * x)[::-1])[::-1],
    )
    return 0.5 * (upper + lower)


def _smooth_in_s(values: F64, s: F64, sigma: float) -> F64:
    """Gaussian smoothing of (N,) values over arc length ``s`` (non-uniform samples)."""
    if sigma <= 0 or values.size < 3:
        return values.copy()
    out = np.empty_like(values)
    lo = np.searchsorted(s, s - 4 * sigma, side="left")
    hi = np.searchsorted(s, s + 4 * sigma, side="right")
    for i in range(values.size):
        w = np.exp(-0.5 * ((s[lo[i] : hi[i]] - s[i]) / sigma) ** 2)
        out[i] = np.sum(w * values[lo[i] : hi[i]]) / np.sum(w)
    return out


def smooth_over_length(directions: ArrayLike, positions: ArrayLike, sigma_m: float) -> F64:
    """Unit directions (N, 3) smoothed over the arc length of ``positions`` by a Gaussian of ``sigma_m``.

    Locally weighted linear regression (each row is the value at its own arc length of the
    line fitted to its neighbours with Gaussian weights), so that a direction turning at a
    steady rate (a cylinder crossed at constant speed) is kept, also at the ends, where a
    plain average would lag by about the window's one-sided mean (2 degrees at 6 mm on a
    100 mm radius).
    """
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    p = as_points3(positions, "positions", finite=True)
    n = d.shape[0]
    sigma = float(sigma_m)
    if n < 3 or not sigma > 0:
        return d.copy()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    lo = np.searchsorted(s, s - 3 * sigma, side="left")
    hi = np.searchsorted(s, s + 3 * sigma, side="right")
    out = d.copy()
    for i in range(n):
        x = s[lo[i] : hi[i]] - s[i]
        if x.size < 3:
            continue
        w = np.exp(-0.5 * (x / sigma) ** 2)
        sw, swx, swxx = w.sum(), (w * x).sum(), (w * x * x).sum()
        den = sw * swxx - swx * swx
        y = d[lo[i] : hi[i]]
        if den <= 1e-12 * sw * sw * sigma * sigma:
            out[i] = (w[:, None] * y).sum(axis=0) / sw
            continue
        # intercept of the weighted least-squares line y = a + b x
        out[i] = (swxx * (w[:, None] * y).sum(axis=0) - swx * (w[:, None] * x[:, None] * y).sum(axis=0)) / den
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def travel_roll(
    positions: ArrayLike,
    tool_z: ArrayLike,
    references: ArrayLike,
    times_s: ArrayLike | None = None,
    window_m: float = 0.015,
    min_speed_m_s: float = 0.002,
    max_rate_rad_m: float = np.radians(1.0) / 1e-3,
) -> F64:
    """Roll angles (N,) rad of the tool x axis from the direction of travel, about unit ``tool_z``.

    The roll is measured from ``references`` (N, 3) (unit, in the tangent planes) toward
    ``tool_z x references``; it follows :func:`travel_headings` where those are reliable, is
    interpolated between them elsewhere (at the ends: continued by their trend), smoothed over a quarter window and
    limited to ``max_rate_rad_m`` (default 1 degree per millimetre: at 50 mm/s wrist 3 turns at
    most 50 degrees/s, under the teaching limit of 1 rad/s) by :func:`lipschitz_midpoint`.
    Without any reliable heading the roll is 0 (the reference).
    """
    p = as_points3(positions, "positions", finite=True)
    z = np.asarray(tool_z, dtype=np.float64)
    e = np.asarray(references, dtype=np.float64)
    n = p.shape[0]
    heading, reliable = travel_headings(p, times_s, window_m, min_speed_m_s)
    if not reliable.any():
        return np.zeros(n)
    f = np.cross(z, e)
    theta = np.arctan2(np.sum(heading * f, axis=1), np.sum(heading * e, axis=1))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    idx = np.flatnonzero(reliable)
    good = np.unwrap(theta[idx])
    theta = np.interp(s, s[idx], good) if idx.size > 1 else np.full(n, good[0])
    # the ends (half a window) continue the roll's trend over the nearest window: exact on a
    # circle, little noise on a line (a straight fit over many chords)
    for end in (0, -1):
        near = np.abs(s[idx] - s[idx[end]]) <= window_m
        if near.sum() >= 3 and np.ptp(s[idx][near]) > 0:
            slope = np.polyfit(s[idx][near], good[near], 1)[0]
            side = s < s[idx[0]] if end == 0 else s > s[idx[-1]]
            theta[side] = good[end] + slope * (s[side] - s[idx[end]])
    # where reliable samples share an arc-length position (a merged point), interp keeps order
    theta = _smooth_in_s(theta, s, window_m / 4)
    return lipschitz_midpoint(theta, s, max_rate_rad_m)


def rotations_from_roll(tool_z: ArrayLike, references: ArrayLike, roll_rad: ArrayLike) -> F64:
    """(N, 3, 3) ``R_base_tcp`` with z = ``tool_z`` and x turned ``roll_rad`` from ``references``."""
    z = np.asarray(tool_z, dtype=np.float64)
    e = np.asarray(references, dtype=np.float64)
    th = np.asarray(roll_rad, dtype=np.float64).reshape(-1, 1)
    f = np.cross(z, e)
    x = np.cos(th) * e + np.sin(th) * f
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def tool_rotations(
    normals: ArrayLike,
    positions: ArrayLike | None = None,
    mode: RollMode = "travel",
    reference_x: ArrayLike = (1.0, 0.0, 0.0),
    times_s: ArrayLike | None = None,
    roll_offset_rad: float = 0.0,
    window_m: float = 0.015,
    max_roll_rate_rad_m: float = np.radians(1.0) / 1e-3,
) -> F64:
    """TCP orientations ``R_base_tcp`` (N, 3, 3) with the tool z axis into the surface.

    Parameters
    ----------
    normals:
        (N, 3) unit surface normals (out of the surface), base frame.
    positions:
        (N, 3) waypoint positions, metres; needed for ``mode="travel"``.
    mode:
        ``"travel"`` (or ``"path"``): the tool x axis follows the direction of travel (see the
        module docstring; a tool that leads with one side, a brush or a glue nozzle).
        ``"fixed"``: the tool x axis is ``reference_x`` projected onto the tangent plane and
        turned by ``roll_offset_rad`` about the tool axis, whatever the path does.
    reference_x:
        (3,) base-frame heading for ``"fixed"``; for ``"travel"`` the roll is measured from it
        (parallel-transported along the path) and it is the heading where travel never
        defines one.
    times_s:
        (N,) times of the points (``"travel"``): a window crossed slower than 2 mm/s is a stall.
    roll_offset_rad:
        ``"fixed"``: the roll about the tool axis from the projected reference, radians.
    window_m, max_roll_rate_rad_m:
        ``"travel"``: see :func:`travel_roll`.

    Returns
    -------
    (N, 3, 3) rotation matrices; columns are the tool's x, y, z axes in the base frame.
    """
    nrm = as_points3(normals, "normals", finite=True)
    n = nrm.shape[0]
    z = -nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    if mode in ("travel", "path"):
        if positions is None:
            raise ValueError("mode='travel' needs the waypoint positions")
        p = as_points3(positions, "positions", finite=True)
        if p.shape[0] != n:
            raise ValueError(f"positions has {p.shape[0]} rows, normals {n}")
        e = tangent_references(z, reference_x, transport=True)
        roll = travel_roll(p, z, e, times_s, window_m, max_rate_rad_m=max_roll_rate_rad_m)
    elif mode == "fixed":
        e = tangent_references(z, reference_x)
        roll = np.full(n, float(roll_offset_rad))
    else:
        raise ValueError(f"unknown roll mode {mode!r}; use 'travel' or 'fixed'")
    return rotations_from_roll(z, e, roll)


def bound_direction_rate(directions: ArrayLike, s: ArrayLike, max_rate_rad_m: float) -> F64:
    """Unit directions (N, 3) close to ``directions`` that turn at most ``max_rate_rad_m`` per unit of ``s`` about each axis.

    The directions are mapped to the tangent plane of their mean by the azimuthal equidistant
    map (a direction at angle theta from the mean lies theta from the plane's origin, toward
    it), each of the two coordinates is bounded to ``max_rate`` by :func:`lipschitz_midpoint`,
    and the result is mapped back. The map back onto the sphere shortens distances, so a
    turn about one axis of the plane (a cylinder's, a bend's) is bounded to ``max_rate``
    exactly, and any turn to at most ``sqrt(2)`` times it. Directions more than 80 degrees
    from their mean are returned as they are (no such surface is taught).
    """
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    x = np.asarray(s, dtype=np.float64).reshape(-1)
    n = d.shape[0]
    if n < 2:
        return d.copy()
    m = d.sum(axis=0)
    m /= np.linalg.norm(m)
    c = np.clip(d @ m, -1.0, 1.0)
    if np.min(c) < np.cos(np.radians(80.0)):
        return d.copy()
    # the plane's axes: the directions' main axis of variation and the one across it
    w = d - c[:, None] * m
    _, sv, vt = np.linalg.svd(w, full_matrices=False)
    e1 = vt[0] - (vt[0] @ m) * m
    if sv[0] < 1e-9 or np.linalg.norm(e1) < 1e-6:  # all along the mean: any axis
        e1 = np.cross(m, [1.0, 0.0, 0.0] if abs(m[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(m, e1)
    theta = np.arccos(c)
    sw = np.linalg.norm(w, axis=1)
    k = np.where(sw > 1e-12, theta / np.maximum(sw, 1e-12), 1.0)
    u, v = k * (w @ e1), k * (w @ e2)
    r = float(max_rate_rad_m)
    u, v = lipschitz_midpoint(u, x, r), lipschitz_midpoint(v, x, r)
    th = np.hypot(u, v)
    with np.errstate(invalid="ignore", divide="ignore"):
        dirn = np.where(th[:, None] > 1e-12, (u[:, None] * e1 + v[:, None] * e2) / th[:, None], 0.0)
    out = np.cos(th)[:, None] * m + np.sin(th)[:, None] * dirn
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def bound_rates(
    rotations: ArrayLike,
    positions: ArrayLike,
    max_tilt_rate_rad_m: float | None,
    max_roll_rate_rad_m: float | None,
    hold_at: ArrayLike | None = None,
    hold_m: float = 0.003,
) -> F64:
    """Tool orientations (N, 3, 3) whose axis and roll turn at most the given rates per metre of travel.

    The rates of :func:`tool_rotations` hold per unit of the curve's parameter (the chord
    length between the input points), but where the curve through the points turns sharply
    it moves less than its parameter between waypoints, and the tool turns faster per
    millimetre of real travel; the normals themselves carry the estimator's jitter (2.5
    degrees over 0.8 mm at the start of a stroke on the corpus's cylinder), which turns the
    wrist faster than the joint speed allows at ``--speed``. Here the tool axis (z) is bounded
    by :func:`bound_direction_rate` and then the roll about it, measured from a reference
    parallel-transported along the waypoints, by :func:`lipschitz_midpoint`, both over the
    waypoints' own arc length. None leaves that rate as it is.

    ``hold_at`` (K,) are indices of waypoints where the finger rested (a stall): the roll is
    held at its value there over ``hold_m`` of travel either side (3 mm: the estimator places a
    stall within about 0.5 mm of where the finger stood), so the tool does not turn where the
    finger stood still; the rate bound is taken over the travel outside the holds.
    """
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    p = as_points3(positions, "positions", finite=True)
    if r.shape[0] < 2:
        return r.copy()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    z = r[:, :, 2]
    if max_tilt_rate_rad_m is not None:
        z = bound_direction_rate(z, s, max_tilt_rate_rad_m)
    e = tangent_references(z, r[0][:, 0], transport=True)
    f = np.cross(z, e)
    x = r[:, :, 0]
    roll = np.unwrap(np.arctan2(np.sum(x * f, axis=1), np.sum(x * e, axis=1)))
    if max_roll_rate_rad_m is not None:
        held = np.asarray(hold_at if hold_at is not None else [], dtype=np.int64).reshape(-1)
        s_eff = s.copy()
        if held.size:
            # each hold's stretch of travel counts as no travel at all, so the rate bound can
            # only keep the roll constant there (and ramps outside it, at the rate)
            lo, hi = s[held] - hold_m, s[held] + hold_m
            order = np.argsort(lo)
            spans: list[list[float]] = []
            for a, b in zip(lo[order], hi[order], strict=True):
                if spans and a <= spans[-1][1]:
                    spans[-1][1] = max(spans[-1][1], b)
                else:
                    spans.append([a, b])
            for a, b in spans:
                s_eff -= np.clip(s - a, 0.0, b - a)
            for k in held:
                roll[np.abs(s - s[k]) <= hold_m] = roll[k]
        roll = lipschitz_midpoint(roll, s_eff, max_roll_rate_rad_m)
    return rotations_from_roll(z, e, roll)
