"""From contact points to a robot path (paper section 7).

sensor-frame contact points and normals -> base frame (rig's ``T_base_sensor``) -> outliers
removed (kept in the path's provenance) -> strokes split at lift-offs -> per stroke: stalls and
near-duplicates merged -> sharp corners found and their vertices put in -> smoothing (ends and
corners kept) -> tool orientation (tool z into the surface,
smooth roll with a bounded rate) -> resampling (chord tolerance or fixed spacing, slerped
orientations) -> approach/retreat along the tool axis -> strokes joined by transfer moves ->
:class:`RobotPath` (joint solution on one IK branch).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from thermoteach_app.core.frames import BASE, SENSOR
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.robot.corners import DEFAULT_CORNERS, CornerConfig, find_corners
from thermoteach_app.core.robot.interpolate import approach_retreat, resample, smooth_curve, smooth_series
from thermoteach_app.core.robot.kinematics import URModel, get_model
from thermoteach_app.core.robot.orientation import RollMode, bound_rates, smooth_over_length, tool_rotations
from thermoteach_app.core.robot.outliers import DEFAULT_OUTLIERS, OutlierConfig, flag_outliers, robust_normals
from thermoteach_app.core.robot.path import APPROACH, DEFAULT_SEED, RobotPath
from thermoteach_app.core.robot.segments import merge_stalls, split_segments

if TYPE_CHECKING:
    from thermoteach_app.core.contact_path import ContactPath

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PlanConfig:
    """How a contact path becomes a robot path.

    Attributes
    ----------
    smoothing_window:
        Moving-average window (points) over positions (ends kept) and normals (the window
        shrinking at the ends, which are averaged too); 5 points averages
        the estimator's point-to-point jitter (the paper's step-length std is 3.5 mm) without
        cutting corners much at its 15 points per 15 cm. 0 or 1 turns smoothing off.
    smoothing_max_m:
        The window never spans more than this along the stroke (fewer points where they are
        sparse): 25 mm, five points 5 mm apart (50 mm/s at 10 Hz). The smoothing is a local
        quadratic (:func:`~thermoteach_app.core.robot.interpolate.smooth_curve`), which follows a
        circle to third order, so the span costs no corner of a curve; a window that would
        come down to 3 points is no smoothing at all: a 3-point fit is a line, which pulls a
        curve inward by its curvature times a third of the spacing squared (0.8 mm on a 10 mm
        radius sampled every 5 mm, the corpus's spirals), more than the estimator's jitter it
        would average (0.3 mm). Before: 12 mm, when the points scattered 1 mm (on the stroke
        corpus, classical labels, with ``smoothing_max_turn_rad``: 38 -> 38 strokes within 2 mm
        max, 33 -> 37 within 1 mm p95; truth labels 41 -> 40 and 38 -> 38).
    smoothing_max_turn_rad:
        Where the window's two half-chords meet at more than this angle (0.9 rad, 52 degrees),
        the window shrinks there, down to no smoothing (``smooth_curve``): a tight turn sampled
        sparsely is no smooth curve to a quadratic (a 10 mm radius every 5 mm: 0.8 mm inside
        it with five points, 0.08 mm with the bound). The chords, not the single steps, so
        that a quarter resolution's 1-2 mm jitter does not switch its smoothing off. None: the
        window as it is.
    roll_mode:
        ``"travel"`` (alias ``"path"``): the tool x axis follows the direction of travel where
        the finger moves reliably, held through stalls, blended through corners
        (:func:`~thermoteach_app.core.robot.orientation.tool_rotations`); ``"fixed"``: a
        constant roll ``roll_offset_rad`` about the tool axis from ``reference_x``.
        Travel-following is the default: a tool that leads with one side (a nozzle, a brush)
        keeps doing so around curves.
    reference_x:
        Base-frame heading for ``"fixed"`` and the fallback heading.
    roll_offset_rad:
        ``"fixed"``: the roll about the tool axis from ``reference_x`` projected onto the
        tangent plane, radians.
    roll_window_m:
        Arc length over which the direction of travel is measured: 15 mm.
    max_roll_rate_rad_m:
        Largest roll rate along the path: 1 degree per millimetre (17.5 rad/m), so that at
        the default contact speed of 50 mm/s wrist 3 turns at most 0.87 rad/s, inside the
        teaching joint speed of 1 rad/s. A sharper turn of the stroke is blended over
        ``turn / rate`` of path.
    normal_smoothing_m:
        After the moving average, the normals are smoothed again over arc length with a
        Gaussian of this standard deviation (6 mm; a local linear fit, see
        :func:`~thermoteach_app.core.robot.orientation.smooth_over_length`): the
        estimator's normals jitter by a degree or two from point to point on a flat plate,
        which tilts the tool back and forth and, at a corner where the tool also rolls, turns
        the wrists faster than the joint speed allows at ``--speed``. Over +-6 mm the
        corpus's cylinder (150 mm radius) turns by 2.3 degrees either side, which a symmetric
        average keeps centred. 0 or None: off; off too with ``smoothing_window`` below 3.
    max_tilt_rate_rad_m:
        Largest rate at which the tool axis tilts along the path: half a degree per millimetre
        (8.7 rad/m), above the corpus's most curved surfaces (the 150 mm radius cylinder turns
        its normal at 6.7 rad/m, the free-form bump at about 8) and well under the estimator's
        normal jitter (2.5 degrees over 0.8 mm). With a 150 mm tool a tilt turns the arm's
        joints about 1.5 times as fast as the tool, so that at 50 mm/s the wrists stay within
        the teaching joint speed of 1 rad/s together with the roll. The roll and tilt bounds
        are applied again over the waypoints' own travel after resampling
        (:func:`~thermoteach_app.core.robot.orientation.bound_rates`). None: unbounded.
    merge_radius_m:
        Consecutive contact points within this radius of their centroid become one point
        (:func:`~thermoteach_app.core.robot.segments.merge_stalls`): 1.5 mm.
    dwell:
        Where the finger rested at least ``min_dwell_s``, stop there (blend 0) and wait as long
        as it rested (``sleep`` in URScript); False: pass through without stopping.
    min_dwell_s:
        0.5 s: shorter pauses are a slow finger, not a deliberate rest.
    max_gap_s, max_gap_m:
        A gap between consecutive contact points longer than this in time (0.5 s) or space
        (20 mm) is a lift-off: the strokes on either side are planned separately, joined by a
        retreat, a transfer and an approach (:func:`~thermoteach_app.core.robot.segments.split_segments`).
    remove_outliers:
        Remove the points :func:`~thermoteach_app.core.robot.outliers.flag_outliers` flags
        (with ``outliers``' thresholds) before planning; they are listed in the path's
        ``source["outliers"]``. Also replace the normals that disagree with their neighbours'
        (:func:`~thermoteach_app.core.robot.outliers.robust_normals`), listed in
        ``source["normals_replaced"]``.
    chord_tolerance_m:
        0.5 mm, see :func:`~thermoteach_app.core.robot.interpolate.resample`.
    spacing_m:
        Fixed resampling spacing instead of the tolerance (None: use the tolerance).
    max_spacing_m:
        With the tolerance, the longest step between waypoints: 10 mm. The tolerance alone
        leaves a straight 15 cm stroke as one segment, across which a UR5e's joints turn
        about 0.3 rad along a curve, not a line: the joint-space timing and playback then
        leave the straight line and the joint-jump check fails. At 10 mm a joint turns about
        0.02 rad per step and linear joint interpolation stays within about 0.05 mm of the
        Cartesian segment.
    curve:
        ``"spline"`` or ``"linear"`` underlying curve.
    corners:
        How sharp corners are found (:func:`~thermoteach_app.core.robot.corners.find_corners`);
        None: none are. At a corner the vertex where the two sides' lines meet replaces the
        estimator's point on the rounded corner, the positions are smoothed on each side on
        its own and the spline is broken there: a finger's corner stays a corner instead of
        being cut by 2-4 mm (the stroke corpus's zigzags and polylines).
    approach_m:
        20 mm approach and retreat along the tool axis: clears a finger-scale bump on the part.
    tcp:
        ``set_tcp`` vector of the tool [x, y, z, rx, ry, rz] (m, rad); zero: the flange.
    q_seed:
        Joints (rad) near which the IK branch is chosen.
    """

    smoothing_window: int = 5
    smoothing_max_m: float = 0.025
    smoothing_max_turn_rad: float | None = 0.9
    roll_mode: RollMode = "travel"
    reference_x: tuple[float, float, float] = (1.0, 0.0, 0.0)
    roll_offset_rad: float = 0.0
    roll_window_m: float = 0.015
    max_roll_rate_rad_m: float = float(np.radians(1.0) / 1e-3)
    normal_smoothing_m: float | None = 0.006
    max_tilt_rate_rad_m: float | None = float(np.radians(0.5) / 1e-3)
    merge_radius_m: float = 0.0015
    dwell: bool = False
    min_dwell_s: float = 0.5
    max_gap_s: float | None = 0.5
    max_gap_m: float | None = 0.02
    remove_outliers: bool = True
    outliers: OutlierConfig = DEFAULT_OUTLIERS
    chord_tolerance_m: float = 0.5e-3
    spacing_m: float | None = None
    max_spacing_m: float | None = 0.01
    curve: Literal["spline", "linear"] = "spline"
    corners: CornerConfig | None = DEFAULT_CORNERS
    approach_m: float = 0.02
    tcp: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    q_seed: tuple[float, float, float, float, float, float] = DEFAULT_SEED


#: The default planning parameters.
DEFAULT_PLAN = PlanConfig()


def _smoothing_points(p: F64, config: PlanConfig) -> int:
    """The smoothing window in points: ``smoothing_window``, spanning at most ``smoothing_max_m``; 1 below 5."""
    if config.smoothing_window < 3 or p.shape[0] < 3:
        return 1
    spacing = float(np.median(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    if spacing <= 0:
        return int(config.smoothing_window)
    span = int(config.smoothing_max_m / spacing)  # steps the window may cover
    window = int(min(config.smoothing_window, 2 * (span // 2) + 1))
    return window if window >= 5 else 1  # 3 points: a line through them, biased on a curve


def _plan_stroke(
    t: F64 | None, p: F64, nrm: F64, config: PlanConfig
) -> tuple[F64, F64, NDArray[np.int8], F64]:
    """Waypoints (positions, rotations, kinds, dwell) of one stroke, approach and retreat included."""
    times = t if t is not None else np.arange(p.shape[0], dtype=np.float64)
    merged = merge_stalls(times, p, nrm, config.merge_radius_m)
    p, nrm, tm, dur = merged.positions_m, merged.normals, merged.times_s, merged.duration_s
    breaks = np.zeros(0, dtype=np.int64)
    if config.corners is not None:
        p, nrm, tm, dur, breaks = _put_in_corners(p, nrm, tm, dur, config.corners)
    dwell = np.where(dur >= config.min_dwell_s, dur, 0.0) if config.dwell else None
    window = _smoothing_points(p, config)
    if window >= 3:
        bounds = np.concatenate([[0], breaks, [p.shape[0] - 1]])
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            p[a : b + 1] = smooth_curve(p[a : b + 1], window, config.smoothing_max_turn_rad)
        nrm = smooth_series(nrm, window, ends="shrink")  # an end normal is no fixed point
        if config.normal_smoothing_m:
            nrm = smooth_over_length(nrm, p, config.normal_smoothing_m)
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    rot = tool_rotations(
        nrm,
        p,
        config.roll_mode,
        config.reference_x,
        times_s=tm if t is not None else None,
        roll_offset_rad=config.roll_offset_rad,
        window_m=config.roll_window_m,
        max_roll_rate_rad_m=config.max_roll_rate_rad_m,
    )
    # where the finger rested: a waypoint (with the dwell, if any), the roll held around it
    keep = np.flatnonzero(dur >= config.min_dwell_s)
    if p.shape[0] >= 2:
        p_in = p
        p, rot = resample(
            p,
            rot,
            config.chord_tolerance_m,
            config.spacing_m,
            config.curve,
            max_spacing_m=config.max_spacing_m,
            keep=keep if config.spacing_m is None else None,
            breaks=breaks,
        )
        travel = config.roll_mode in ("travel", "path")
        hold = [int(np.argmin(np.linalg.norm(p - p_in[k], axis=1))) for k in keep]
        rot = bound_rates(
            rot, p, config.max_tilt_rate_rad_m, config.max_roll_rate_rad_m if travel else None, hold
        )
        if dwell is not None:
            # the dwell goes to the waypoint at the stall's point
            out = np.zeros(p.shape[0])
            for k in np.flatnonzero(dwell > 0):
                j = int(np.argmin(np.linalg.norm(p - p_in[k], axis=1)))
                out[j] = dwell[k]
            dwell = out
    pos, rot, kinds = approach_retreat(p, rot, config.approach_m)
    dw = np.zeros(pos.shape[0])
    if dwell is not None:
        first = int(np.argmax(kinds == 1))
        dw[first : first + dwell.shape[0]] = dwell
    return pos, rot, kinds, dw


def _put_in_corners(
    p: F64, nrm: F64, tm: F64, dur: F64, config: CornerConfig
) -> tuple[F64, F64, F64, F64, NDArray[np.int64]]:
    """The stroke's points with each sharp corner's vertex put in; the vertices' indices.

    The point on the rounded corner, if any, is taken out; the curve breaks at the vertices.

    A vertex gets the time halfway between its neighbours', their mean normal and no dwell.
    """
    corners = find_corners(p, config)
    if not corners:
        return p.copy(), nrm, tm, dur, np.zeros(0, dtype=np.int64)
    pos, nr, ts, du, br = [], [], [], [], []
    start = 0
    for c in corners:
        a, b = c.last_before, c.first_after
        pos.append(p[start : a + 1])
        nr.append(nrm[start : a + 1])
        ts.append(tm[start : a + 1])
        du.append(dur[start : a + 1])
        br.append(sum(len(x) for x in pos))
        v = nrm[a] + nrm[b]
        pos.append(c.vertex[None])
        nr.append((v / np.linalg.norm(v))[None])
        ts.append(np.array([0.5 * (tm[a] + tm[b])]))
        du.append(np.zeros(1))
        start = b
    pos.append(p[start:])
    nr.append(nrm[start:])
    ts.append(tm[start:])
    du.append(dur[start:])
    breaks = np.asarray(br, dtype=np.int64)
    return np.concatenate(pos), np.concatenate(nr), np.concatenate(ts), np.concatenate(du), breaks


def _transfer(p0: F64, r0: F64, p1: F64, r1: F64, step_m: float, angle_rad: float = 0.05) -> tuple[F64, F64]:
    """Intermediate poses (exclusive of both ends) of a straight move, steps of at most ``step_m``."""
    dist = float(np.linalg.norm(p1 - p0))
    ang = float(Rotation.from_matrix(r0.T @ r1).magnitude())
    k = max(int(np.ceil(dist / step_m)), int(np.ceil(ang / angle_rad)), 1)
    u = np.linspace(0.0, 1.0, k + 1)[1:-1]
    pos = p0 + u[:, None] * (p1 - p0)
    rot = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([r0, r1])))(u).as_matrix()
    return pos, rot.reshape(-1, 3, 3)


def plan_robot_path(
    positions_sensor_m: ArrayLike,
    normals_sensor: ArrayLike,
    T_base_sensor: Transform,  # noqa: N803
    model: str | URModel = "ur5e",
    config: PlanConfig = DEFAULT_PLAN,
    source: dict | None = None,
    times_s: ArrayLike | None = None,
    frame_indices: ArrayLike | None = None,
    surface_distance_m: ArrayLike | None = None,
) -> RobotPath:
    """Plan a robot path through contact points.

    Parameters
    ----------
    positions_sensor_m:
        (N, 3) contact points in time order, metres, sensor frame; N >= 2.
    normals_sensor:
        (N, 3) unit surface normals at them (out of the surface), sensor frame.
    T_base_sensor:
        The rig's pose of the sensor in the robot base frame.
    model:
        The arm.
    config:
        Planning parameters.
    source:
        Provenance stored with the path (recording, contact path file, calibration).
    times_s:
        (N,) capture times, seconds, increasing. Without them there is no outlier test, no cut
        at a pause in time and no stall detection by speed (the points are taken as equally
        spaced in time).
    frame_indices:
        (N,) frame of each point, to name the outliers' frames.
    surface_distance_m:
        (N,) distance of each point to its frame's fused surface (see
        :func:`~thermoteach_app.core.robot.outliers.flag_outliers`), or None.

    Returns
    -------
    The :class:`RobotPath`. ``source`` gains ``outliers`` (one entry per removed point: index,
    frame, time, sensor-frame position, reason), ``normals_replaced`` (frame and time of each
    point whose normal was replaced by its neighbours'), ``strokes`` (the number of strokes),
    ``lifts`` (per lift-off between two strokes: the frames of the contact points before and
    after it, the time and the distance between them), and
    ``contact_points_base_m`` / ``contact_strokes`` (the kept contact points in the base frame
    and the stroke of each), which the ``off_surface`` check compares the path with.
    """
    if (T_base_sensor.src, T_base_sensor.dst) != (SENSOR, BASE):
        raise ValueError(f"T_base_sensor must map sensor -> base, got {T_base_sensor.name}")
    p_sensor = np.asarray(positions_sensor_m, dtype=np.float64)
    p = T_base_sensor.apply(p_sensor)
    nrm = T_base_sensor.apply_vectors(normals_sensor)
    if p.shape[0] < 2:
        raise ValueError(f"a robot path needs at least 2 contact points, got {p.shape[0]}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(nrm))):
        raise ValueError("contact positions and normals must be finite")
    if nrm.shape != p.shape:
        raise ValueError(f"normals have shape {nrm.shape}, positions {p.shape}")
    n = p.shape[0]
    t = None if times_s is None else np.asarray(times_s, dtype=np.float64).reshape(n)
    frames = np.arange(n) if frame_indices is None else np.asarray(frame_indices).reshape(n)
    outliers: list[dict[str, Any]] = []
    keep = np.ones(n, dtype=bool)
    if config.remove_outliers and t is not None:
        flags = flag_outliers(t, p, surface_distance_m, config.outliers)
        keep = flags.inlier
        outliers = [
            {
                "index": int(i),
                "frame_index": int(frames[i]),
                "t": float(t[i]),
                "position_sensor_m": [float(v) for v in p_sensor[i]],
                "reason": str(flags.reasons[i]),
            }
            for i in flags.indices()
        ]
    if keep.sum() < 2:
        raise ValueError(f"only {int(keep.sum())} of {n} contact points are plausible; no path to plan")
    p, nrm = p[keep], nrm[keep]
    t = None if t is None else t[keep]
    kept_frames = frames[keep]
    normals_replaced: list[dict[str, Any]] = []
    if config.remove_outliers and t is not None:
        nrm, replaced = robust_normals(t, nrm, config.outliers)
        normals_replaced = [
            {"frame_index": int(kept_frames[i]), "t": float(t[i])} for i in np.flatnonzero(replaced)
        ]
    strokes = split_segments(t, p, config.max_gap_s, config.max_gap_m)
    parts = [_plan_stroke(None if t is None else t[ix], p[ix], nrm[ix], config) for ix in strokes]
    pos, rot, kinds, dwell = parts[0]
    for nxt in parts[1:]:
        mid_p, mid_r = _transfer(pos[-1], rot[-1], nxt[0][0], nxt[1][0], config.max_spacing_m or 0.01)
        pos = np.concatenate([pos, mid_p, nxt[0]])
        rot = np.concatenate([rot, mid_r, nxt[1]])
        kinds = np.concatenate([kinds, np.full(len(mid_p), APPROACH, np.int8), nxt[2]])
        dwell = np.concatenate([dwell, np.zeros(len(mid_p)), nxt[3]])
    src: dict[str, Any] = {"T_base_sensor": T_base_sensor.to_dict()}
    src.update(source or {})
    src["outliers"] = outliers
    src["normals_replaced"] = normals_replaced
    src["strokes"] = len(strokes)
    src["lifts"] = [
        {
            "after_frame": int(kept_frames[a[-1]]),
            "before_frame": int(kept_frames[b[0]]),
            "gap_s": None if t is None else float(t[b[0]] - t[a[-1]]),
            "gap_m": float(np.linalg.norm(p[b[0]] - p[a[-1]])),
        }
        for a, b in zip(strokes[:-1], strokes[1:], strict=True)
    ]
    src["contact_points_base_m"] = p.tolist()
    src["contact_strokes"] = np.concatenate([np.full(len(ix), k) for k, ix in enumerate(strokes)]).tolist()
    return RobotPath(
        get_model(model),
        pos,
        rot,
        kinds,
        np.asarray(config.tcp),
        np.asarray(config.q_seed),
        src,
        dwell_s=dwell,
    )


def plan_from_contact_path(
    contact_path: ContactPath,
    model: str | URModel = "ur5e",
    config: PlanConfig = DEFAULT_PLAN,
    contact_path_file: str | None = None,
    surface_distance_m: ArrayLike | None = None,
) -> RobotPath:
    """:func:`plan_robot_path` on a :class:`~thermoteach_app.core.contact_path.ContactPath`."""
    source = {"recording": contact_path.recording, "contact_path": contact_path_file}
    return plan_robot_path(
        contact_path.positions_sensor_m,
        contact_path.normals_sensor,
        contact_path.T_base_sensor,
        model,
        config,
        source,
        times_s=contact_path.times_s,
        frame_indices=contact_path.frame_indices,
        surface_distance_m=surface_distance_m,
    )
