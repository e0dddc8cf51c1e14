"""Cartesian interpolation of a waypoint path: smoothing, resampling, approach/retreat, TCP.

Positions are in metres and orientations are rotation matrices ``R_base_tcp`` (N, 3, 3), both
in the robot base frame. Orientation between samples is interpolated by slerp
(:class:`scipy.spatial.transform.Slerp`) over the same arc-length parameter as positions.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

F64 = NDArray[np.float64]


def tcp_matrix(tcp: ArrayLike) -> F64:
    """``T_flange_tcp`` (4, 4) of a ``set_tcp`` 6-vector [x, y, z, rx, ry, rz] (m, axis-angle rad)."""
    v = np.array(tcp, dtype=np.float64).reshape(6)
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec(v[3:]).as_matrix()
    m[:3, 3] = v[:3]
    return m


def pose_matrices(positions: ArrayLike, rotations: ArrayLike) -> F64:
    """(N, 4, 4) homogeneous poses from (N, 3) positions (m) and (N, 3, 3) rotations."""
    p = np.asarray(positions, dtype=np.float64)
    r = np.asarray(rotations, dtype=np.float64)
    m = np.zeros((p.shape[0], 4, 4))
    m[:, :3, :3] = r
    m[:, :3, 3] = p
    m[:, 3, 3] = 1.0
    return m


def pose_vectors(T: ArrayLike) -> F64:  # noqa: N803
    """(N, 6) URScript pose vectors [x, y, z, rx, ry, rz] (m, axis-angle rad) of (N, 4, 4) poses."""
    t = np.array(T, dtype=np.float64).reshape(-1, 4, 4)
    return np.concatenate([t[:, :3, 3], Rotation.from_matrix(t[:, :3, :3]).as_rotvec()], axis=1)


def continuous_rotvecs(rotvecs: ArrayLike) -> F64:
    """(N, 3) rotation vectors of the same rotations, each the form nearest the previous row's.

    A rotation by ``theta`` about ``a`` is also one by ``theta - 2 pi`` about ``a`` (the vector
    ``v (1 - 2 pi / |v|)``, pointing the other way). :meth:`Rotation.as_rotvec` always gives
    the form with ``|v| <= pi``, so a tool pointing down with its x axis near a half turn
    jumps between, say, ``[-2.30, 2.13, 0.00]`` and ``[2.25, -2.19, 0.00]`` from one waypoint
    to the next: the same orientation and no wrist motion, but a program that reads as if the
    tool spun round. Row 0 keeps its form; each next row takes whichever of the two forms lies
    nearer the row before it (``|v|`` may then exceed pi, which URScript takes as well).
    """
    v = np.array(rotvecs, dtype=np.float64).reshape(-1, 3)
    for i in range(1, v.shape[0]):
        th = float(np.linalg.norm(v[i]))
        if th < 1e-9:
            continue
        alt = v[i] * (1.0 - 2.0 * np.pi / th)
        if np.linalg.norm(alt - v[i - 1]) < np.linalg.norm(v[i] - v[i - 1]):
            v[i] = alt
    return v


def pose_from_vectors(v: ArrayLike) -> F64:
    """(N, 4, 4) poses of (N, 6) URScript pose vectors."""
    v = np.array(v, dtype=np.float64).reshape(-1, 6)
    return pose_matrices(v[:, :3], Rotation.from_rotvec(v[:, 3:]).as_matrix())


def flange_poses(T_base_tcp: ArrayLike, tcp: ArrayLike) -> F64:  # noqa: N803
    """Flange poses ``T_base_flange = T_base_tcp @ inv(T_flange_tcp)`` (N, 4, 4)."""
    return np.asarray(T_base_tcp, dtype=np.float64) @ np.linalg.inv(tcp_matrix(tcp))


def smooth_series(values: ArrayLike, window: int, ends: str = "kept") -> F64:
    """Moving average of (N, k) rows over ``window`` samples.

    ``ends="kept"`` (positions): the series is extended by point reflection about its end rows
    (``2 v0 - v[j]``) before averaging, so a straight line stays exactly straight and the end
    points do not move. ``ends="shrink"`` (normals): near the ends the window shrinks to the
    rows there are, so the end rows are averaged too: an end normal is the estimator's
    noisiest, and keeping it exact tilted the tool by 5 degrees over the last 5 mm of a
    straight corpus stroke, turning wrist 1 faster than the joint speed allows at ``--speed``.
    ``window`` < 3 returns a copy.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2:
        raise ValueError(f"values must have shape (N, k), got {v.shape}")
    if ends not in ("kept", "shrink"):
        raise ValueError(f"ends must be 'kept' or 'shrink', got {ends!r}")
    n = v.shape[0]
    half = min(int(window) // 2, n - 1)
    if half < 1:
        return v.copy()
    if ends == "shrink":
        c = np.cumsum(np.concatenate([np.zeros((1, v.shape[1])), v], axis=0), axis=0)
        idx = np.arange(n)
        lo, hi = np.maximum(idx - half, 0), np.minimum(idx + half + 1, n)
        return (c[hi] - c[lo]) / (hi - lo)[:, None]
    head = 2 * v[0] - v[half:0:-1]
    tail = 2 * v[-1] - v[-2 : -2 - half : -1]
    ext = np.concatenate([head, v, tail], axis=0)
    c = np.cumsum(np.concatenate([np.zeros((1, v.shape[1])), ext], axis=0), axis=0)
    w = 2 * half + 1
    out = (c[w:] - c[:-w]) / w
    out[0], out[-1] = v[0], v[-1]
    return out


def smooth_curve(positions: ArrayLike, window: int, max_turn_rad: float | None = None) -> F64:
    """Local quadratic regression of (N, k) points over ``window`` points, in arc length; ends kept.

    Each point becomes the value at its own arc length of the least-squares quadratic (in the
    chord-length parameter) through the ``window`` points centred on it (Savitzky-Golay on
    non-uniform samples); the window shrinks symmetrically toward the ends (3 points: a line,
    1 point at the ends: kept). A moving average pulls a curve inward by about its curvature
    times the window's variance: 0.75 mm on a 8 mm radius with 5 points 3 mm apart (the inner
    turns of the stroke corpus's spirals); a local quadratic follows a circle to third order
    and keeps a straight line exactly, still averaging the estimator's jitter (by
    ``sqrt(17/35)`` at 5 points, against ``sqrt(1/5)`` for the mean).

    The third-order fit holds while the window turns little: over a tight turn sampled
    sparsely (a 10 mm radius every 5 mm: 0.5 rad a step) a quadratic in chord length pulls the
    curve in by most of a millimetre. With ``max_turn_rad`` the window shrinks at each point
    until the angle between its two half-chords (from the window's first point to the centre,
    from the centre to its last) is at most that, and a point whose window would be a 3-point
    line (biased by the curvature times a third of the spacing squared; so also the second and
    the last but one point) is kept as it is.
    """
    v = np.asarray(positions, dtype=np.float64)
    if v.ndim != 2:
        raise ValueError(f"positions must have shape (N, k), got {v.shape}")
    n = v.shape[0]
    half = int(window) // 2
    out = v.copy()
    if half < 1 or n < 3:
        return out
    s = arc_length(v)

    def chord_turn(i: int, h: int) -> float:
        a, b = v[i] - v[i - h], v[i + h] - v[i]
        c = float(np.dot(a, b)) / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-30)
        return float(np.arccos(np.clip(c, -1.0, 1.0)))

    for i in range(1, n - 1):
        h = min(i, n - 1 - i, half)
        if max_turn_rad is not None and half >= 2:
            # the turn between the window's two half-chords: the points' jitter averages out
            # over a chord, a real turn does not
            while h >= 2 and chord_turn(i, h) > max_turn_rad:
                h -= 1
            if h < 2:
                continue  # a 3-point window is a line, which cuts a turn: the point stays
        x = s[i - h : i + h + 1] - s[i]
        scale = max(float(np.abs(x).max()), 1e-12)
        x = x / scale
        order = 2 if h >= 2 else 1
        a = np.vander(x, order + 1, increasing=True)
        coef, *_ = np.linalg.lstsq(a, v[i - h : i + h + 1], rcond=None)
        out[i] = coef[0]  # the fit at x = 0
    return out


def arc_length(positions: ArrayLike) -> F64:
    """(N,) cumulative chord length along (N, 3) positions, metres."""
    p = np.asarray(positions, dtype=np.float64)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def _rotation_angle(ra: F64, rb: F64) -> float:
    return float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1.0) / 2.0, -1.0, 1.0)))


def _slerp_deviation(rot: F64, s: F64 | None) -> F64:
    """(K-2,) angle (rad) of the inner rows of ``rot`` (K, 3, 3) from the slerp of its ends.

    The fraction of each inner row is its share of ``s`` (K,) (of the index where None).
    """
    k = rot.shape[0]
    if k < 3:
        return np.zeros(0)
    x = np.arange(k, dtype=np.float64) if s is None else np.asarray(s, dtype=np.float64)
    span = x[-1] - x[0]
    u = (x[1:-1] - x[0]) / span if span > 0 else np.linspace(0.0, 1.0, k)[1:-1]
    ends = Rotation.from_matrix(np.stack([rot[0], rot[-1]]))
    ref = Slerp([0.0, 1.0], ends)(np.clip(u, 0.0, 1.0))
    return (ref.inv() * Rotation.from_matrix(rot[1:-1])).magnitude()


def _douglas_peucker(
    p: F64, tol: float, rot: F64 | None = None, angle_tol: float = np.inf, s: F64 | None = None
) -> NDArray[np.int64]:
    """Indices of (N, 3) points kept so the polyline deviates at most ``tol`` from all points.

    With ``rot`` (N, 3, 3), an interval is split too where its end orientations differ by
    more than ``angle_tol`` rad (at its middle sample), or where an inner sample's orientation
    is more than ``angle_tol`` from the slerp of the end orientations at its share of the
    arc-length parameter ``s`` (N,) (of the index where None): the orientation between kept
    waypoints, slerped as the controller does, then stays within ``angle_tol`` of the planned
    one, and consecutive kept waypoints differ by at most ``angle_tol``.
    """
    n = p.shape[0]
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        seg = p[j] - p[i]
        length = np.linalg.norm(seg)
        rel = p[i + 1 : j] - p[i]
        if length < 1e-12:
            dist = np.linalg.norm(rel, axis=1)
        else:
            u = seg / length
            t = np.clip(rel @ u, 0.0, length)
            dist = np.linalg.norm(rel - t[:, None] * u, axis=1)
        k = int(np.argmax(dist))
        m = -1
        if dist[k] > tol:
            m = i + 1 + k
        elif rot is not None and _rotation_angle(rot[i], rot[j]) > angle_tol:
            m = (i + j) // 2
        elif rot is not None:
            # every inner sample's orientation against the slerp of the interval's ends at
            # its share of the way: an orientation that swings out and back between ends that
            # agree is split too, as a position off the chord is
            dev = _slerp_deviation(rot[i : j + 1], s[i : j + 1] if s is not None else None)
            kk = int(np.argmax(dev))
            if dev[kk] > angle_tol:
                m = i + 1 + kk
        if m > 0:
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return np.flatnonzero(keep)


def resample(
    positions: ArrayLike,
    rotations: ArrayLike,
    chord_tolerance_m: float | None = 0.5e-3,
    spacing_m: float | None = None,
    curve: Literal["spline", "linear"] = "spline",
    angle_tolerance_rad: float = 0.05,
    max_spacing_m: float | None = None,
    keep: ArrayLike | None = None,
    breaks: ArrayLike | None = None,
) -> tuple[F64, F64]:
    """Resample a path by a chord tolerance or a fixed spacing; end points are kept.

    Parameters
    ----------
    positions, rotations:
        (N, 3) positions (m) and (N, 3, 3) orientations of the input waypoints.
    chord_tolerance_m:
        Largest distance between the output polyline and the underlying curve. 0.5 mm: a
        quarter of the paper's 2 mm contact-point error, so resampling adds no visible error.
    spacing_m:
        If given, samples at this fixed arc-length spacing instead (the tolerance is ignored).
    curve:
        The underlying curve through the input points: ``"spline"`` (cubic, C2, smooth joint
        motion) or ``"linear"`` (the polyline itself, never overshoots).
    angle_tolerance_rad:
        With the chord tolerance, also the largest orientation change between neighbouring
        output waypoints: 0.05 rad (3 degrees). On a curved part the tool turns while the
        position is nearly straight; without it a few long chords would each turn the wrist
        by many degrees in one linear move.
    max_spacing_m:
        With the chord tolerance, also the largest arc-length step between neighbouring output
        waypoints (an interval longer than this is split evenly); None: no bound. A straight
        stroke needs only its two end points by the tolerance, but the joints of a UR move
        along a curve between them, so the planner bounds the step (see
        :class:`~thermoteach_app.core.robot.planner.PlanConfig`).
    keep:
        Indices of input points that must be output waypoints (a stall where the tool dwells);
        with the chord tolerance only.
    breaks:
        Indices of input points where the curve has a corner (a vertex of
        :func:`~thermoteach_app.core.robot.corners.find_corners`): the spline is broken
        there (one spline per piece, meeting at the point), and the point is an output
        waypoint, with the chord tolerance and with a fixed spacing.

    With the chord tolerance and ``max_spacing_m``, the waypoints added to split a long
    interval take the slerp of its ends' orientations (as the controller moves between them),
    so they never turn more than the interval's ends do.

    Returns
    -------
    (M, 3) positions and (M, 3, 3) rotations.
    """
    p = np.array(positions, dtype=np.float64)
    r = np.array(rotations, dtype=np.float64)
    s = arc_length(p)
    keep_mask = np.concatenate([[True], np.diff(s) > 1e-9])
    p, r, s = p[keep_mask], r[keep_mask], s[keep_mask]
    if p.shape[0] < 2:
        return p.copy(), r.copy()
    total = s[-1]
    if spacing_m is None and (chord_tolerance_m is None or chord_tolerance_m <= 0):
        raise ValueError("resample needs a positive chord_tolerance_m or spacing_m")
    if spacing_m is not None and spacing_m <= 0:
        raise ValueError(f"spacing_m must be positive, got {spacing_m}")
    orig = np.cumsum(keep_mask) - 1  # input index -> index after dropping duplicates
    cut = np.zeros(0, dtype=np.int64)
    if breaks is not None:
        cut = np.unique(orig[np.asarray(breaks, dtype=np.int64).reshape(-1)])
        cut = cut[(cut > 0) & (cut < p.shape[0] - 1)]
    if curve not in ("spline", "linear"):
        raise ValueError(f"unknown curve {curve!r}; use 'spline' or 'linear'")
    bounds = np.concatenate([[0], cut, [p.shape[0] - 1]])
    pieces = []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        if curve == "spline" and b - a >= 2:
            pieces.append(_curve_through(s[a : b + 1], p[a : b + 1]))
        else:
            pieces.append(None)

    def at(t: F64) -> F64:
        t = np.asarray(t, dtype=np.float64)
        k = np.clip(np.searchsorted(s[bounds], t, side="right") - 1, 0, len(pieces) - 1)
        out = np.stack([np.interp(t, s, p[:, j]) for j in range(3)], axis=1)
        for i, spline in enumerate(pieces):
            if spline is not None and np.any(k == i):
                out[k == i] = spline(t[k == i])
        return out

    slerp = Slerp(s, Rotation.from_matrix(r))
    if spacing_m is not None:
        count = max(int(np.ceil(total / spacing_m)), 1)
        t = np.union1d(np.linspace(0.0, total, count + 1), s[cut])
        return at(t), slerp(t).as_matrix()
    # Dense samples (a fifth of the tolerance apart, at least the input points), then the
    # fewest of them whose polyline stays within the tolerance.
    step = max(chord_tolerance_m / 5.0, total / 200_000)
    t = np.union1d(np.linspace(0.0, total, int(np.ceil(total / step)) + 1), s)
    t = t[_douglas_peucker(at(t), chord_tolerance_m, slerp(t).as_matrix(), angle_tolerance_rad, t)]
    if keep is not None:
        kept = np.asarray(keep, dtype=np.int64).reshape(-1)
        t = np.union1d(t, s[orig[kept]])
    t = np.union1d(t, s[cut])
    rot = slerp(t)
    if max_spacing_m is not None:
        if not max_spacing_m > 0:
            raise ValueError(f"max_spacing_m must be positive, got {max_spacing_m}")
        t_sub = _subdivide(t, max_spacing_m)
        rot = Slerp(t, rot)(t_sub)
        t = t_sub
    return at(t), rot.as_matrix()


def _curve_through(s: F64, p: F64):  # noqa: ANN202 - a scipy interpolator
    """A C1 curve through (K, 3) points at parameters ``s``: modified Akima (``makima``).

    Unlike a natural cubic spline it does not overshoot where the points turn sharply (a
    spline through a zigzag's sparse samples at 80 mm/s swung 3 mm outside them, off the
    recorded stroke); 3 points get a natural cubic.
    """
    from scipy.interpolate import Akima1DInterpolator, CubicSpline

    if s.size < 4:
        return CubicSpline(s, p, bc_type="natural")
    return Akima1DInterpolator(s, p, axis=0, method="makima")


def _subdivide(t: F64, max_step: float) -> F64:
    """(M,) increasing parameters with every interval longer than ``max_step`` split evenly."""
    gap = np.diff(t)
    parts = np.maximum(np.ceil(gap / max_step - 1e-9).astype(np.int64), 1)
    if np.all(parts == 1):
        return t
    # sample j of interval i sits at t[i] + j * gap[i] / parts[i], j = 0..parts[i]-1
    start = np.repeat(t[:-1], parts)
    step = np.repeat(gap / parts, parts)
    j = np.arange(parts.sum()) - np.repeat(np.cumsum(parts) - parts, parts)
    return np.concatenate([start + j * step, t[-1:]])


def approach_retreat(
    positions: ArrayLike,
    rotations: ArrayLike,
    distance_m: float = 0.02,
    step_m: float = 0.005,
) -> tuple[F64, F64, NDArray[np.int8]]:
    """Add straight approach and retreat moves along the tool axis.

    The approach starts ``distance_m`` back along the first waypoint's tool z axis (outside the
    surface) and the retreat ends ``distance_m`` back from the last one, both in steps of at
    most ``step_m`` so that joint-space playback stays close to the straight line.

    Returns
    -------
    positions (M, 3), rotations (M, 3, 3), kinds (M,) int8: 0 approach, 1 contact, 2 retreat.
    """
    p = np.asarray(positions, dtype=np.float64)
    r = np.asarray(rotations, dtype=np.float64)
    kinds = np.ones(p.shape[0], dtype=np.int8)
    if distance_m <= 0:
        return p.copy(), r.copy(), kinds
    k = max(int(np.ceil(distance_m / step_m)), 1)
    back = np.linspace(distance_m, 0.0, k + 1)[:-1]  # distances of the approach points
    pre = p[0] - back[:, None] * r[0][:, 2]
    post = p[-1] - back[::-1, None] * r[-1][:, 2]
    pos = np.concatenate([pre, p, post])
    rot = np.concatenate([np.repeat(r[:1], k, axis=0), r, np.repeat(r[-1:], k, axis=0)])
    kinds = np.concatenate([np.zeros(k, np.int8), kinds, np.full(k, 2, np.int8)])
    return pos, rot, kinds
