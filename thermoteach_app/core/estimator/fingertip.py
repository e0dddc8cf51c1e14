"""Touch and anchor from the fingertip's shape: a capsule fitted to the visible fingertip over the fitted surface.

The paper's anchor (section 5.1, :mod:`~thermoteach_app.core.estimator.anchors`) is the centroid
of the ring of object points 3 to 10 mm from the nearest hand point, and a touch is an object
point within 5 mm of the hand. Both depend on where the sensor looks from: seen along the
surface normal, the fingertip hides the contact, the nearest visible hand point lies at the
finger's equator, a finger radius (8 mm) above the surface, and the visible object points
nearest to it are 9 to 13 mm away; the ring's centroid is pulled by the occlusion shadow toward
the sensor (8 to 9 mm on the simulated cell at 53 degrees).

Here the hidden parts are extrapolated from what is seen, in the same way from any viewpoint:

1. The object surface around the hand is fitted (a plane, then a quadratic height field in the
   plane's frame, with robust reweighting), so that it extends under the finger where no point
   is seen.
2. The hand points' heights above that surface give the lowest part of the hand; the hand
   points within a few finger radii of it are the fingertip.
3. A capsule (the distal phalanx: a half-line axis from the tip sphere's centre ``c`` along
   ``u``, radius ``r``) is fitted to those points by robust least squares. Its radius is the
   finger's own, measured in each frame.
4. The gap between the capsule and the surface is the height of ``c`` minus ``r``: about zero
   when touching (negative for a soft fingertip flattened by pressure), the hover height when
   hovering. The anchor is the foot of ``c`` on the surface: where a sphere resting on the
   surface touches it, whatever the finger's lean and the sensor's viewpoint.

All lengths in metres, points in one frame (the sensor frame in the pipeline).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.geometry import as_points3

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class SurfacePatch:
    """A local quadratic height field: the object surface around the hand.

    Points are mapped to the patch frame (origin ``origin``, axes ``frame`` rows: two tangents
    and the normal ``n`` facing the hand); the surface is ``w = q(s, t)`` with
    ``q = c0 + c1 s + c2 t + c3 s^2 + c4 s t + c5 t^2``.

    Attributes
    ----------
    origin:
        (3,) metres.
    frame:
        (3, 3) rows: tangent s, tangent t, normal (unit, facing the hand).
    coeffs:
        (6,) the quadratic's coefficients (metres, 1/metre for the second order).
    rms_m:
        RMS residual of the inlier object points, metres.
    n_points:
        Number of object points of the fit.
    """

    origin: F64
    frame: F64
    coeffs: F64
    rms_m: float
    n_points: int

    def local(self, points: F64) -> F64:
        """(N, 3) points in the patch frame (s, t, w)."""
        return (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.origin) @ self.frame.T

    def surface_w(self, s: F64, t: F64) -> F64:
        """Height ``q(s, t)`` of the surface, metres."""
        c = self.coeffs
        return c[0] + c[1] * s + c[2] * t + c[3] * s * s + c[4] * s * t + c[5] * t * t

    def height(self, points: F64) -> F64:
        """(N,) height of points above the surface along the patch normal, metres."""
        q = self.local(points)
        return q[:, 2] - self.surface_w(q[:, 0], q[:, 1])

    def foot(self, point: F64) -> tuple[F64, F64]:
        """The surface point under ``point`` (3,) and the unit surface normal there (facing the hand).

        The foot is found by a few Newton steps on the quadratic (exact for a plane).
        """
        q = self.local(np.asarray(point, dtype=np.float64).reshape(1, 3))[0]
        c = self.coeffs
        s, t = q[0], q[1]
        for _ in range(5):
            w = self.surface_w(np.array(s), np.array(t))
            ws = c[1] + 2 * c[3] * s + c[4] * t
            wt = c[2] + c[4] * s + 2 * c[5] * t
            nrm = np.array([-ws, -wt, 1.0])
            nrm /= np.linalg.norm(nrm)
            # the foot of q on the surface lies along the local normal: q = foot + h * nrm
            h = (q[2] - w) * nrm[2]
            s_new, t_new = q[0] - h * nrm[0], q[1] - h * nrm[1]
            if abs(s_new - s) + abs(t_new - t) < 1e-9:
                s, t = s_new, t_new
                break
            s, t = s_new, t_new
        w = float(self.surface_w(np.array(s), np.array(t)))
        ws = c[1] + 2 * c[3] * s + c[4] * t
        wt = c[2] + c[4] * s + 2 * c[5] * t
        nrm = np.array([-ws, -wt, 1.0])
        nrm /= np.linalg.norm(nrm)
        foot_local = np.array([s, t, w])
        return self.origin + foot_local @ self.frame, nrm @ self.frame


def _quadratic_design(s: F64, t: F64) -> F64:
    return np.column_stack([np.ones_like(s), s, t, s * s, s * t, t * t])


def fit_surface_patch(
    points: NDArray[np.floating],
    toward: NDArray[np.floating],
    *,
    iterations: int = 3,
    outlier_k: float = 3.0,
    min_points: int = 20,
) -> SurfacePatch | None:
    """Fit a quadratic height field to object points around the hand.

    Parameters
    ----------
    points:
        (N, 3) object points, metres.
    toward:
        (3,) a point on the side of the surface the normal should face (the hand's centroid).
    iterations:
        Rounds of reweighting: points farther than ``outlier_k`` robust spreads (1.4826 MAD,
        at least 0.5 mm) from the surface are left out of the next round (mislabelled finger
        points, the edge of another surface).
    min_points:
        Fewer points (or fewer inliers) give None.

    Returns
    -------
    SurfacePatch or None
    """
    p = as_points3(points, "points", finite=True)
    if len(p) < min_points:
        return None
    origin = p.mean(axis=0)
    d = p - origin
    _, v = np.linalg.eigh(d.T @ d)
    n = v[:, 0]
    if float(np.dot(np.asarray(toward, dtype=np.float64) - origin, n)) < 0:
        n = -n
    t1 = v[:, 2]
    t2 = np.cross(n, t1)
    frame = np.stack([t1, t2, n])
    q = d @ frame.T
    # scale the tangent coordinates so that the quadratic's normal equations stay well conditioned
    keep = np.ones(len(p), dtype=bool)
    coeffs = np.zeros(6)
    rms = np.inf
    for _ in range(max(1, iterations)):
        if keep.sum() < min_points:
            return None
        a = _quadratic_design(q[keep, 0], q[keep, 1])
        coeffs, *_ = np.linalg.lstsq(a, q[keep, 2], rcond=None)
        r = q[:, 2] - _quadratic_design(q[:, 0], q[:, 1]) @ coeffs
        med = np.median(r[keep])
        spread = max(1.4826 * float(np.median(np.abs(r[keep] - med))), 5e-4)
        new_keep = np.abs(r - med) <= outlier_k * spread
        rms = float(np.sqrt(np.mean(r[keep] ** 2)))
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    return SurfacePatch(origin=origin, frame=frame, coeffs=coeffs, rms_m=rms, n_points=int(keep.sum()))


def _halfline_distance(points: F64, c: F64, u: F64) -> F64:
    """(N,) distance of points to the half-line ``c + lambda u``, ``lambda >= 0``."""
    d = points - c
    lam = np.maximum(d @ u, 0.0)
    return np.linalg.norm(d - lam[:, None] * u, axis=1)


def _cross(a: F64, b: F64) -> F64:
    """Cross product of two (3,) vectors (np.cross costs 20 times as much for one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _perpendicular_basis(u: F64) -> F64:
    """(2, 3) two unit vectors perpendicular to the unit vector ``u`` and to each other."""
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = _cross(u, a)
    t1 /= np.linalg.norm(t1)
    return np.stack([t1, _cross(u, t1)])


def fit_sphere(points: NDArray[np.floating]) -> tuple[F64, float] | None:
    """Algebraic least-squares sphere through (N, 3) points: centre (3,) and radius, metres.

    Solves ``|p|^2 = 2 p . c + k`` (linear in ``c`` and ``k = r^2 - |c|^2``), coordinates taken
    relative to the points' mean for conditioning. None for fewer than 4 points or a degenerate
    (planar) set.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) < 4:
        return None
    m = p.mean(axis=0)
    q = p - m
    a = np.column_stack([2.0 * q, np.ones(len(q))])
    b = np.sum(q * q, axis=1)
    sol, _, rank, _ = np.linalg.lstsq(a, b, rcond=None)
    if rank < 4:
        return None
    c = sol[:3]
    r2 = sol[3] + c @ c
    if not r2 > 0:
        return None
    return c + m, float(np.sqrt(r2))


@dataclass(frozen=True)
class CapsuleFit:
    """The distal phalanx fitted as a capsule.

    Attributes
    ----------
    center:
        (3,) centre of the tip sphere, metres.
    axis:
        (3,) unit axis from the tip toward the knuckle.
    radius_m:
        The finger's radius, metres.
    rms_m:
        RMS residual of the inlier points, metres.
    n_points:
        Points of the fit.
    """

    center: F64
    axis: F64
    radius_m: float
    rms_m: float
    n_points: int


def fit_capsule(
    points: NDArray[np.floating],
    *,
    center_guess: NDArray[np.floating],
    axis_guess: NDArray[np.floating],
    radius_guess_m: float,
    radius_bounds_m: tuple[float, float] = (0.003, 0.016),
    huber_m: float = 5e-4,
    iterations: int = 30,
    infinite: bool = False,
) -> CapsuleFit | None:
    """Fit a capsule (a half-line axis from a tip sphere's centre, and a radius) to points on a finger.

    The residual of a point is its distance to the half-line ``c + lambda u`` (``lambda >= 0``)
    minus ``r``: on the tip sphere for points in front of ``c``, on the cylinder behind it.
    Levenberg-Marquardt with Huber weights (``huber_m``: points farther than that from the
    surface, mislabelled or on another part of the hand, count linearly), over the centre (3),
    the axis (2 angles about the current axis) and the radius (clipped to its bounds), with an
    analytic Jacobian: about a millisecond for 400 points.

    Parameters
    ----------
    points:
        (N, 3) fingertip points, metres.
    center_guess, axis_guess, radius_guess_m:
        Start values: (3,) tip sphere centre, (3,) axis from the tip toward the knuckle, radius.
    radius_bounds_m:
        Allowed radius range, metres.
    huber_m:
        Huber threshold of the residuals, metres.
    iterations:
        Most Levenberg-Marquardt steps.
    infinite:
        Fit a cylinder (the axis a whole line) instead: the finger's side without its tip.

    Returns
    -------
    CapsuleFit or None (fewer than 10 points or no finite solution).
    """
    p = as_points3(points, "points", finite=True)
    if len(p) < 10:
        return None
    c = np.asarray(center_guess, dtype=np.float64).reshape(3).copy()
    u = np.asarray(axis_guess, dtype=np.float64).reshape(3)
    u = u / np.linalg.norm(u)
    lo_r, hi_r = radius_bounds_m
    r = float(np.clip(radius_guess_m, lo_r, hi_r))

    def evaluate(c: F64, u: F64, r: float) -> tuple[F64, F64, F64, F64]:
        d = p - c
        lam = d @ u
        on_cyl = np.ones(len(d), dtype=bool) if infinite else lam > 0
        e = d - np.where(on_cyl, lam, 0.0)[:, None] * u
        rho = np.maximum(np.linalg.norm(e, axis=1), 1e-12)
        return rho - r, e / rho[:, None], lam, on_cyl

    def robust_cost(res: F64) -> float:
        a = np.abs(res)
        return float(np.sum(np.where(a <= huber_m, 0.5 * a * a, huber_m * (a - 0.5 * huber_m))))

    res, n_e, lam, on_cyl = evaluate(c, u, r)
    cost = robust_cost(res)
    mu = 1e-3
    for _ in range(iterations):
        basis = _perpendicular_basis(u)
        jac = np.empty((len(p), 6))
        jac[:, :3] = -n_e
        jac[:, 3:5] = np.where(on_cyl, -lam, 0.0)[:, None] * (n_e @ basis.T)
        jac[:, 5] = -1.0
        a = np.abs(res)
        w = np.where(a <= huber_m, 1.0, huber_m / np.maximum(a, 1e-12))
        jtj = jac.T @ (w[:, None] * jac)
        jtr = jac.T @ (w * res)
        improved = False
        for _ in range(8):
            step = np.linalg.solve(jtj + mu * np.diag(np.diag(jtj) + 1e-12), -jtr)
            c_new = c + step[:3]
            u_new = u + step[3] * basis[0] + step[4] * basis[1]
            u_new /= np.linalg.norm(u_new)
            r_new = float(np.clip(r + step[5], lo_r, hi_r))
            res_new, n_new, lam_new, cyl_new = evaluate(c_new, u_new, r_new)
            cost_new = robust_cost(res_new)
            if cost_new <= cost:
                improved = True
                break
            mu *= 10.0
        if not improved:
            break
        converged = np.linalg.norm(step[:3]) < 1e-7 and abs(step[5]) < 1e-7
        c, u, r = c_new, u_new, r_new
        res, n_e, lam, on_cyl, cost = res_new, n_new, lam_new, cyl_new, cost_new
        mu = max(mu / 10.0, 1e-9)
        if converged:
            break
    if not (np.all(np.isfinite(c)) and np.isfinite(r)):
        return None
    inl = np.abs(res) < 3.0 * huber_m
    rms = float(np.sqrt(np.mean(res[inl] ** 2))) if inl.any() else float("inf")
    return CapsuleFit(center=c, axis=u, radius_m=r, rms_m=rms, n_points=int(inl.sum()))


@dataclass(frozen=True)
class Fingertip:
    """What one frame shows of the fingertip over the surface.

    Attributes
    ----------
    anchor:
        (3,) foot of the tip sphere's centre on the fitted surface, metres: the contact point of
        a sphere resting on the surface.
    normal:
        (3,) unit surface normal at the anchor (facing the hand).
    gap_m:
        Height of the tip sphere above the surface (centre height minus radius), metres;
        about 0 when touching, negative for a flattened soft fingertip.
    radius_m:
        The fitted finger radius, metres.
    center:
        (3,) tip sphere centre, metres.
    axis:
        (3,) unit finger axis (tip toward knuckle).
    fit_rms_m:
        RMS residual of the capsule fit, metres.
    n_tip_points:
        Hand points of the capsule fit.
    surface_rms_m:
        RMS residual of the surface fit, metres.
    """

    anchor: F64
    normal: F64
    gap_m: float
    radius_m: float
    center: F64
    axis: F64
    fit_rms_m: float
    n_tip_points: int
    surface_rms_m: float


#: The tip sphere's place on the axis: the least extended of those within this share of the
#: least cost (``_fit_fingertip_capsule``, step 2).
TIP_COST_TOLERANCE = 0.01


def _fit_fingertip_capsule(
    pts: F64,
    axes: list[F64],
    n_up: F64,
    viewpoint: F64,
    radius_guess_m: float,
    radius_bounds_m: tuple[float, float],
) -> CapsuleFit | None:
    """The capsule of the fingertip points: cylinder, then the tip's place on its axis, then all at once.

    A capsule fit started anywhere slides its tip sphere along the axis into local minima (the
    cylinder fits the points as well with the sphere a few millimetres further on). So:

    1. a cylinder (infinite axis) through the points behind the tip, started from each of
       ``axes`` on the line of the points moved a radius away from the viewpoint (the visible
       side of a finger faces the sensor, its axis lies beyond); the best cylinder whose radius
       lies inside the bounds and whose axis rises from the surface (normal ``n_up``) is kept;
    2. the tip sphere's centre searched on that axis (0.5 mm steps) for the least robust cost;
    3. the whole capsule refined from there, unless that turns the axis or slides the tip.

    Without a cylinder (a finger seen end-on) the sphere through the points at the front is
    the start.
    """
    lo_r, hi_r = radius_bounds_m
    best_cyl: CapsuleFit | None = None
    axis = axes[0]
    for a in axes:
        lam_a = (pts - pts.mean(axis=0)) @ a
        cyl_pts = pts[lam_a > lam_a.min() + radius_guess_m]
        if len(cyl_pts) < 20:
            continue
        mean = cyl_pts.mean(axis=0)
        away = mean - viewpoint
        away = away - (away @ a) * a
        norm = np.linalg.norm(away)
        offset = away / norm * radius_guess_m * 0.6 if norm > 0 else np.zeros(3)
        cyl = fit_capsule(
            cyl_pts,
            center_guess=mean + offset,
            axis_guess=a,
            radius_guess_m=radius_guess_m,
            radius_bounds_m=radius_bounds_m,
            infinite=True,
        )
        if cyl is None or not (lo_r * 1.01 < cyl.radius_m < hi_r * 0.99):
            continue
        if abs(float(cyl.axis @ n_up)) < 0.1:
            continue
        if best_cyl is None or cyl.rms_m < best_cyl.rms_m:
            best_cyl, axis = cyl, a
        if best_cyl.rms_m < 3e-4:
            break  # within twice the depth noise: the other starts would find the same cylinder
    lam = (pts - pts.mean(axis=0)) @ axis
    front = lam.min()
    start_center = None
    r0 = radius_guess_m
    u0 = axis
    if best_cyl is not None:
        cyl = best_cyl
        u0 = cyl.axis if float(cyl.axis @ n_up) > 0 else -cyl.axis
        r0 = cyl.radius_m
        # the axis point level with the frontmost point (projections relative to a point on
        # the axis: absolute coordinates a metre away would turn a milliradian into a millimetre)
        base = cyl.center + float(np.min((pts - cyl.center) @ u0)) * u0
        deltas = np.arange(-0.5 * r0, 2.0 * r0, 5e-4)
        costs = np.empty(len(deltas))
        for j, delta in enumerate(deltas):
            a = np.abs(_halfline_distance(pts, base + delta * u0, u0) - r0)
            costs[j] = float(np.sum(np.where(a <= 5e-4, 0.5 * a * a, 5e-4 * (a - 2.5e-4))))
        # where the points end on the cylinder (the tip's cap unseen) the cost is flat beyond
        # them: the least extended place within a hair of the least cost, not the farthest
        near_best = np.flatnonzero(costs <= costs.min() * (1.0 + TIP_COST_TOLERANCE) + 1e-12)
        start_center = base + float(deltas[near_best.max()]) * u0
    if start_center is None:
        cap = pts[lam <= front + radius_guess_m]
        sphere = fit_sphere(cap)
        if sphere is not None and radius_bounds_m[0] <= sphere[1] <= radius_bounds_m[1]:
            start_center, r0 = sphere
        else:
            start_center = pts[int(np.argmin(lam))] + radius_guess_m * axis
    refined = fit_capsule(
        pts, center_guess=start_center, axis_guess=u0, radius_guess_m=r0, radius_bounds_m=radius_bounds_m
    )
    start = _capsule_at(pts, start_center, u0, r0)
    if refined is None:
        return start
    # the refinement may not turn the axis over nor slide the tip along it (see above): the
    # searched start is kept where it did
    slid = abs(float((refined.center - start_center) @ u0)) > 0.5 * r0
    turned = float(refined.axis @ u0) < np.cos(np.deg2rad(20.0))
    return start if (slid or turned) else refined


def _capsule_at(pts: F64, center: F64, axis: F64, radius_m: float, huber_m: float = 5e-4) -> CapsuleFit:
    """A :class:`CapsuleFit` with given parameters and its residuals on ``pts``."""
    res = _halfline_distance(pts, center, axis) - radius_m
    inl = np.abs(res) < 3.0 * huber_m
    rms = float(np.sqrt(np.mean(res[inl] ** 2))) if inl.any() else float("inf")
    return CapsuleFit(center=center, axis=axis, radius_m=radius_m, rms_m=rms, n_points=int(inl.sum()))


def find_fingertip(
    object_points: NDArray[np.floating],
    hand_points: NDArray[np.floating],
    *,
    reach_m: float = 0.035,
    surface_radius_m: float = 0.03,
    tip_extent_radii: float = 2.5,
    radius_guess_m: float = 0.008,
    radius_bounds_m: tuple[float, float] = (0.003, 0.016),
    min_tip_points: int = 15,
    max_fit_rms_m: float = 0.0006,
    max_indent_m: float = 0.004,
    min_axis_rise: float = 0.1,
    viewpoint: NDArray[np.floating] | None = None,
    coarse_spacing_m: float = 0.002,
    near: NDArray[np.floating] | None = None,
    near_radius_m: float = 0.06,
    seed_reach_m: float = 0.02,
    max_seeds: int = 10,
    max_support_radii: float = 2.5,
) -> Fingertip | None:
    """Fit the surface around the hand and the fingertip's capsule over it (see the module docstring).

    Parameters
    ----------
    object_points:
        (N, 3) object points, metres.
    hand_points:
        (M, 3) hand points, metres, same frame.
    reach_m:
        Only object points within this distance of a hand point, and hand points within this
        distance of an object point, are looked at: a hand farther from the surface is not
        touching it. Default 35 mm: the fingertip's points reach 2.5 finger radii (28 mm for
        the largest finger) above its lowest point, which lies within a finger radius plus
        the touch gap of the surface for a touch.
    surface_radius_m:
        The surface is fitted to the object points within this distance of the lowest hand
        point's foot: 30 mm holds the finger's whole footprint and the surface beyond it on
        every side that is visible, and a cylinder of 150 mm radius deviates from a quadratic
        by under 0.1 mm there.
    tip_extent_radii:
        The fingertip's points are the hand points within this many finger radii (the guess,
        then the fitted one) of the lowest hand point: the tip sphere and the start of the
        distal phalanx (22 mm long), not the middle phalanx or the other fingers.
    radius_guess_m, radius_bounds_m:
        Start value and allowed range of the finger radius (adult index fingers: 6 to 11 mm).
    min_tip_points:
        Fewer fingertip points: None (the finger is mostly hidden or outside the view).
    max_fit_rms_m:
        A capsule fit with a larger RMS residual is not a fingertip: None. Default 0.6 mm: four
        times the depth noise; a finger is not an exact capsule (it tapers by 5 % over the
        distal phalanx).
    max_indent_m:
        A tip sphere deeper than this in the surface is a failed fit (its centre slid along
        the axis where the front of the fingertip is not seen): None. Default 4 mm: a pressed
        fingertip flattens by a^2 / (2 r), 1.6 mm for a 5 mm contact radius on an 8 mm finger,
        up to 3 mm under a hard press.
    min_axis_rise:
        The finger's axis must rise from the tip at least this much (the cosine of its angle
        to the surface normal; 0.1: six degrees above the surface), else the fit turned over.
    viewpoint:
        (3,) the 3D sensor's optical centre in the points' frame (the origin of the sensor
        frame; None: the origin): the visible side of the finger faces it, so its axis lies
        beyond the points.
    coarse_spacing_m:
        Cube edge of the coarse stage's thinning (2 mm).
    near, near_radius_m:
        Optional (3,) point (the last frame's anchor): only points in the box of half-width
        ``near_radius_m`` around it are looked at (the caller retries without it when nothing
        is found). Default 60 mm: the fingertip and the surface around it, however the hand
        moved in a frame.
    seed_reach_m, max_seeds:
        The places of the hand tried as the fingertip: linked groups of hand points within
        this distance of an object point (default 20 mm: a touching fingertip's visible points
        lie up to 1.6 finger radii from the nearest visible object point when the 3D sensor
        looks along the normal), nearest first, at most ``max_seeds`` of them (default 10).
    max_support_radii:
        The anchor must lie within this many fitted finger radii of an object point the surface
        was fitted to (default 2.5: 20 mm for an 8 mm finger). Seen along the normal the finger
        and the holes at its silhouette hide a disc of 1.2 to 2 radii around the contact; a
        surface extrapolated farther is not measured there (a hand whose points were labelled
        object, seen on a held-out-like recording as a "touch" 33 mm from any object point,
        85 mm off the stroke).

    Returns
    -------
    Fingertip or None
        None when no hand is near the object or the fits fail: not a guessed point.
    """
    from scipy.spatial import cKDTree

    from thermoteach_app.core.estimator._select import bounds, box_indices
    from thermoteach_app.core.estimator.candidates import voxel_subsample

    obj = as_points3(object_points, "object_points", finite=True)
    hand = as_points3(hand_points, "hand_points", finite=True)
    if near is not None and len(obj) and len(hand):
        c = np.asarray(near, dtype=np.float64).reshape(3)
        obj = obj[box_indices(obj, c - near_radius_m, c + near_radius_m)]
        hand = hand[box_indices(hand, c - near_radius_m, c + near_radius_m)]
    if len(obj) < 20 or len(hand) < min_tip_points:
        return None
    # Coarse stage on 2 mm cubes (a quadratic surface and the lowest part of the hand need no
    # more; the whole clouds have 10^5 and 10^4 points): the object points within reach of the
    # hand and the hand points within reach of the object.
    lo, hi = bounds(hand)
    oi = box_indices(obj, lo - reach_m, hi + reach_m)
    if oi.size < 20:
        return None
    o_sub = obj[oi][voxel_subsample(obj[oi], coarse_spacing_m)]
    h_sub = hand[voxel_subsample(hand, coarse_spacing_m)]
    dh, _ = cKDTree(o_sub).query(h_sub, k=1, distance_upper_bound=reach_m)
    ok = np.isfinite(dh)
    h_near, dh = h_sub[ok], dh[ok]
    if len(h_near) < 3:
        return None

    # The fingertip is the part of the hand nearest the object (a finger radius at most when it
    # touches; the palm and the forearm are centimetres above): the surface is fitted around it
    # only, so that a table under the forearm (which a segmentation may call object too) or
    # the object's edge does not bend it.
    def _tip_at(seed: F64) -> Fingertip | None:
        around = np.sum((o_sub - seed) ** 2, axis=1) <= (surface_radius_m + radius_bounds_m[1]) ** 2
        surface = o_sub[around]
        coarse = fit_surface_patch(surface, seed)
        if coarse is None:
            return None
        near_seed = np.sum((h_near - seed) ** 2, axis=1) <= (tip_extent_radii * radius_bounds_m[1]) ** 2
        low = h_near[near_seed][int(np.argmin(coarse.height(h_near[near_seed])))]
        foot, _ = coarse.foot(low)
        patch = (
            fit_surface_patch(surface[np.sum((surface - foot) ** 2, axis=1) <= surface_radius_m**2], low)
            or coarse
        )
        # Fine stage: all hand points around the lowest one
        extent = tip_extent_radii * radius_bounds_m[1]
        h_pts = hand[box_indices(hand, low - extent, low + extent)]
        heights = patch.height(h_pts)
        low = h_pts[int(np.argmin(heights))]

        def tip_points(radius: float) -> F64:
            sel = np.sum((h_pts - low) ** 2, axis=1) <= (tip_extent_radii * radius) ** 2
            pts = h_pts[sel]
            if len(pts) > 200:  # 200 points fit a capsule to 0.02 mm; more only cost time
                pts = pts[np.random.default_rng(0).choice(len(pts), 200, replace=False)]
            return pts

        pts = tip_points(radius_guess_m)
        if len(pts) < min_tip_points:
            return None
        n_up = patch.frame[2]
        # start directions of the finger's axis: the principal axis of the tip's points and of a
        # wider region (a partly hidden tip may not look elongated), and the surface normal
        axes = []
        for region in (pts, h_pts[np.sum((h_pts - low) ** 2, axis=1) <= (4.5 * radius_guess_m) ** 2]):
            if len(region) >= 3:
                d = region - region.mean(axis=0)
                axes.append(np.linalg.eigh(d.T @ d)[1][:, 2])
        axes.append(n_up)
        axes = [a if float(a @ n_up) >= 0 else -a for a in axes]
        fit = _fit_fingertip_capsule(
            pts,
            axes,
            n_up,
            np.zeros(3) if viewpoint is None else np.asarray(viewpoint, dtype=np.float64),
            radius_guess_m,
            radius_bounds_m,
        )
        if fit is None:
            return None
        again = tip_points(fit.radius_m)
        if len(again) >= min_tip_points and len(again) != len(pts):
            # the fingertip's extent in the fitted radius (a thin finger: fewer points)
            fit = (
                fit_capsule(
                    again,
                    center_guess=fit.center,
                    axis_guess=fit.axis,
                    radius_guess_m=fit.radius_m,
                    radius_bounds_m=radius_bounds_m,
                )
                or fit
            )
        if not fit.rms_m <= max_fit_rms_m:
            return None
        if float(fit.axis @ patch.frame[2]) < min_axis_rise:
            # the axis turned over (a partly seen fingertip fits a capsule pointing the other way):
            # a finger rises from its tip
            return None
        anchor, normal = patch.foot(fit.center)
        support = max_support_radii * fit.radius_m + coarse_spacing_m  # o_sub is on 2 mm cubes
        if not np.any(np.sum((surface - anchor) ** 2, axis=1) <= support**2):
            return None  # no surface seen within reach of the anchor: an extrapolation
        gap = float(np.dot(fit.center - anchor, normal)) - fit.radius_m
        if gap < -max_indent_m:
            # the tip sphere slid along the axis into the surface: a failed fit, not a deep press
            return None
        return Fingertip(
            anchor=anchor,
            normal=normal,
            gap_m=gap,
            radius_m=fit.radius_m,
            center=fit.center,
            axis=fit.axis,
            fit_rms_m=fit.rms_m,
            n_tip_points=fit.n_points,
            surface_rms_m=patch.rms_m,
        )

    # Several places of the hand may lie near points labelled object (a segmentation that calls
    # the forearm's edge, or the table under it, object): the hand points within
    # ``seed_reach_m`` of an object point are split into linked groups (steps of 3 cube edges),
    # and each group's nearest point is tried as the seed in order of distance; the first that
    # fits a fingertip wins. The reach is absolute, not relative to the nearest group: seen
    # from above, a touching fingertip's visible points lie 10-13 mm from the nearest visible
    # object point (it hides the contact itself), and a forearm resting near mislabelled table
    # points (0 mm) must not push the finger out of the seeds.
    from thermoteach_app.core.estimator._select import linked_roots

    close = np.flatnonzero(dh <= max(dh.min() + 0.01, seed_reach_m))
    roots = linked_roots(np.ascontiguousarray(h_near[close]), 3.0 * coarse_spacing_m)
    nearest = []  # (distance to the object, index of the group's nearest hand point)
    for r in np.unique(roots):
        members = close[roots == r]
        k = int(members[int(np.argmin(dh[members]))])
        nearest.append((float(dh[k]), k))
    for _, k in sorted(nearest)[:max_seeds]:
        seed = h_near[k]
        tip = _tip_at(seed)
        if tip is not None:
            return tip
    return None


__all__ = [
    "CapsuleFit",
    "Fingertip",
    "SurfacePatch",
    "find_fingertip",
    "fit_capsule",
    "fit_sphere",
    "fit_surface_patch",
]
