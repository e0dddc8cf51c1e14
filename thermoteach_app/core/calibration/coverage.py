"""Where the calibration views went, what the next one should do, and whether a view is worth taking.

A Qt-free model over the detected corners of one camera's views, for the wizard and the guided
simulated session:

* a map of image cells the views' corners reached (``grid`` cells, row 0 at the top);
* bars (0..1) for the tilt of the board about the camera's vertical and horizontal axes and
  for the spread of distances, after ROS camera_calibration's X / Y / size / skew bars;
* the next pose, both in words ("cover the top right corner of the image") and as a
  :class:`PoseSuggestion` a simulated technician (or the wizard's "go to the suggested pose")
  can move the board to;
* view acceptance: a refused view names its reason (board not found, too little thermal
  contrast, blurred, moving, too similar to a view already taken).

Tilt convention, in the camera's optical frame (x right, y down, z forward): with ``n`` the
board's normal towards the camera, ``tilt_lr = atan2(n_x, -n_z)`` is positive when the board's
left edge is nearer the camera than its right edge, ``tilt_ud = atan2(n_y, -n_z)`` positive
when its top edge is nearer than its bottom edge. Angles in degrees, distances in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.detect import OK, Detection
from thermoteach_app.core.geometry import CameraModel, Transform

#: Acceptance codes beyond the detector's (``not_found``, ``too_cold``, ``blurred``, ``outside``).
MOVING = "moving"
TOO_SIMILAR = "too_similar"


@dataclass(frozen=True)
class CoverageConfig:
    """What counts as enough views of one camera.

    Attributes
    ----------
    grid:
        (columns, rows) of image cells in the coverage map. Default (5, 4): a board pushed
        into an image corner reaches the corner cell, which is where distortion is largest.
    min_points_per_cell:
        Corners (summed over views) a cell needs to count as covered. Default 4.
    tilt_target_deg:
        The views must reach this tilt each way about both axes. Default 25 degrees (OpenCV
        and ROS guides ask for 20 to 45; beyond about 45 the corners get unreliable).
    distance_span_m:
        The views' board distances must span at least this. Default 0.25 m.
    min_views:
        Fewest views a step needs before Next. Default 10.
    similar_frac:
        A view whose corners lie within this fraction of the image diagonal (mean distance)
        of a view already taken, ...
    similar_deg:
        ... and whose tilt differs from it by less than this (degrees), is too similar.
        Defaults 0.04 and 5 degrees.
    max_motion_px:
        A board whose corners moved more than this since the previous frame is moving
        (pixels). Default 0.7 px: motion blur and rolling shutter stay well below the 0.1 px
        corner precision the calibration needs.
    """

    grid: tuple[int, int] = (5, 4)
    min_points_per_cell: int = 4
    tilt_target_deg: float = 25.0
    distance_span_m: float = 0.25
    min_views: int = 10
    similar_frac: float = 0.04
    similar_deg: float = 5.0
    max_motion_px: float = 0.7


@dataclass(frozen=True)
class PoseSuggestion:
    """The next pose the coverage asks for, in the camera's frame.

    Attributes
    ----------
    centre_px:
        (u, v) pixel where the board's centre should appear.
    tilt_lr_deg, tilt_ud_deg:
        Wanted tilt (see the module's convention), degrees.
    distance_m:
        Wanted distance of the board's centre from the camera (m).
    text:
        The same in words for the technician.
    """

    centre_px: tuple[float, float]
    tilt_lr_deg: float
    tilt_ud_deg: float
    distance_m: float
    text: str


@dataclass
class CoverageState:
    """Coverage of one camera's views.

    Attributes
    ----------
    counts:
        (rows, cols) int, corners per image cell (row 0 at the top).
    covered:
        (rows, cols) bool, ``counts >= min_points_per_cell``.
    tilt_lr_deg, tilt_ud_deg, distance_m:
        (min, max) over the views; (0, 0) without views.
    bars:
        ``"cells"``, ``"tilt_lr"``, ``"tilt_ud"``, ``"distance"``, ``"views"`` -> 0..1.
    n_views:
        Views counted.
    complete:
        Every bar full.
    missing:
        What is still missing, one phrase per bar that is not full (empty when complete).
    suggestion:
        The next pose (None when complete).
    """

    counts: NDArray[np.int64]
    covered: NDArray[np.bool_]
    tilt_lr_deg: tuple[float, float]
    tilt_ud_deg: tuple[float, float]
    distance_m: tuple[float, float]
    bars: dict[str, float]
    n_views: int
    complete: bool
    missing: list[str] = field(default_factory=list)
    suggestion: PoseSuggestion | None = None

    @property
    def hint(self) -> str:
        return self.suggestion.text if self.suggestion is not None else "coverage complete"


@dataclass(frozen=True)
class Verdict:
    """Whether a view may be taken: ``code`` is ``"ok"`` or why not, ``reason`` a sentence for the technician."""

    code: str
    reason: str = ""

    @property
    def accepted(self) -> bool:
        return self.code == OK


def _cell_name(i: int, j: int, rows: int, cols: int) -> str:
    vert = "top" if i == 0 else "bottom" if i == rows - 1 else ""
    horiz = "left" if j == 0 else "right" if j == cols - 1 else ""
    if vert and horiz:
        return f"the {vert} {horiz} corner"
    if vert or horiz:
        side = vert or horiz
        along = j if vert else i
        n = cols if vert else rows
        pos = ["left part of ", "", "right part of "] if vert else ["upper part of ", "", "lower part of "]
        k = 0 if along < (n - 1) / 2 else 2 if along > (n - 1) / 2 else 1
        return f"the {pos[k]}{side} edge"
    return "the middle" if abs(i - (rows - 1) / 2) < 1 and abs(j - (cols - 1) / 2) < 1 else "the inner area"


def tilt_deg(T_cam_board: Transform) -> tuple[float, float]:  # noqa: N803
    """(tilt_lr, tilt_ud) of a board pose in degrees (see the module's convention)."""
    n = -T_cam_board.rotation[:, 2]
    return float(np.degrees(np.arctan2(n[0], -n[2]))), float(np.degrees(np.arctan2(n[1], -n[2])))


def board_pose(corners: NDArray[np.float64], board: ChessboardModel, camera: CameraModel) -> Transform:
    """``T_cam_board`` from (N, 2) corners px with ``camera`` (a nominal model will do for coverage)."""
    from thermoteach_app.core.calibration.extrinsics import solve_board_pose

    return solve_board_pose(corners, board, camera)


def cell_counts(
    corners: list[NDArray[np.float64]], image_size: tuple[int, int], grid: tuple[int, int]
) -> NDArray[np.int64]:
    """(rows, cols) number of corners (N, 2 px, summed over views) in each cell of a ``grid`` over ``image_size``."""
    w, h = image_size
    cols, rows = grid
    counts = np.zeros((rows, cols), np.int64)
    for c in corners:
        c = np.asarray(c, float).reshape(-1, 2)
        j = np.clip((c[:, 0] / w * cols).astype(int), 0, cols - 1)
        i = np.clip((c[:, 1] / h * rows).astype(int), 0, rows - 1)
        np.add.at(counts, (i, j), 1)
    return counts


def _span_bar(lo: float, hi: float, target: float) -> float:
    """How much of [-target, +target] the range [lo, hi] reaches: each side counts half."""
    return float(0.5 * min(1.0, max(0.0, -lo) / target) + 0.5 * min(1.0, max(0.0, hi) / target))


def coverage_state(
    corners: list[NDArray[np.float64]],
    poses: list[Transform],
    camera: CameraModel,
    cfg: CoverageConfig | None = None,
    distance_m: float = 1.0,
) -> CoverageState:
    """Coverage of views: corners (N, 2) px and poses ``T_cam_board`` per view, in ``camera``'s image.

    ``distance_m`` is the working distance (m) the suggestions start from.
    """
    cfg = cfg or CoverageConfig()
    if len(corners) != len(poses):
        raise ValueError(f"{len(corners)} corner sets but {len(poses)} poses")
    size = (camera.width, camera.height)
    counts = cell_counts(corners, size, cfg.grid)
    covered = counts >= cfg.min_points_per_cell
    tilts = np.array([tilt_deg(p) for p in poses]).reshape(-1, 2)
    dists = np.array([np.linalg.norm(p.translation) for p in poses])
    lr = (float(tilts[:, 0].min()), float(tilts[:, 0].max())) if len(poses) else (0.0, 0.0)
    ud = (float(tilts[:, 1].min()), float(tilts[:, 1].max())) if len(poses) else (0.0, 0.0)
    dr = (float(dists.min()), float(dists.max())) if len(poses) else (0.0, 0.0)
    t = cfg.tilt_target_deg
    bars = {
        "cells": float(covered.mean()),
        "tilt_lr": _span_bar(*lr, t),
        "tilt_ud": _span_bar(*ud, t),
        "distance": float(min(1.0, (dr[1] - dr[0]) / cfg.distance_span_m)) if len(poses) else 0.0,
        "views": float(min(1.0, len(poses) / cfg.min_views)),
    }
    missing = []
    if bars["cells"] < 1:
        missing.append(f"{int((~covered).sum())} of {covered.size} image cells not reached")
    if bars["tilt_lr"] < 1 or bars["tilt_ud"] < 1:
        missing.append(f"tilts of {t:.0f} degrees each way not reached")
    if bars["distance"] < 1:
        missing.append(f"distances span {100 * (dr[1] - dr[0]):.0f} cm of {100 * cfg.distance_span_m:.0f} cm")
    if bars["views"] < 1:
        missing.append(f"{len(poses)} of {cfg.min_views} views")
    state = CoverageState(counts, covered, lr, ud, dr, bars, len(poses), not missing, missing)
    state.suggestion = None if state.complete else suggest(state, camera, cfg, distance_m)
    return state


def _tilt_phrase(lr: float, ud: float) -> str:
    parts = []
    if lr > 0:
        parts.append(f"left edge {lr:.0f} degrees towards the camera")
    elif lr < 0:
        parts.append(f"right edge {-lr:.0f} degrees towards the camera")
    if ud > 0:
        parts.append(f"top edge {ud:.0f} degrees towards the camera")
    elif ud < 0:
        parts.append(f"bottom edge {-ud:.0f} degrees towards the camera")
    return ", ".join(parts) if parts else "facing the camera"


#: Suggested tilts overshoot the target by this factor: the tilt measured with a nominal camera
#: (no distortion) comes out a few degrees short, and a hand does not hit the angle exactly.
TILT_OVERSHOOT = 1.25


def _wanted_tilt(state: CoverageState, target: float) -> tuple[float, float]:
    """The tilt the bars need most: the side of the axis reached least; alternating the axes."""
    ask = TILT_OVERSHOOT * target
    needs = [
        (max(0.0, target + state.tilt_lr_deg[0]), (-ask, 0.0)),
        (max(0.0, target - state.tilt_lr_deg[1]), (ask, 0.0)),
        (max(0.0, target + state.tilt_ud_deg[0]), (0.0, -ask)),
        (max(0.0, target - state.tilt_ud_deg[1]), (0.0, ask)),
    ]
    need, tilt = max(needs, key=lambda x: x[0])
    if need > 0:
        return tilt
    # All reached: keep the views varied (one of four tilts, in turn).
    k = state.n_views % 4
    return [
        (0.6 * target, 0.6 * target),
        (-0.6 * target, 0.6 * target),
        (0.6 * target, -0.6 * target),
        (-0.6 * target, -0.6 * target),
    ][k]


def suggest(
    state: CoverageState, camera: CameraModel, cfg: CoverageConfig | None = None, distance_m: float = 1.0
) -> PoseSuggestion:
    """The next pose: the emptiest cell first (corners before edges before the middle), then tilts, then distance."""
    cfg = cfg or CoverageConfig()
    rows, cols = state.covered.shape
    w, h = camera.width, camera.height
    lr, ud = _wanted_tilt(state, cfg.tilt_target_deg)
    d = distance_m
    if state.bars["distance"] < 1 and state.n_views >= 2:
        lo, hi = state.distance_m
        # alternate near and far of the working distance
        d = hi + cfg.distance_span_m if (lo + hi) / 2 < distance_m else lo - cfg.distance_span_m
        d = float(np.clip(d, 0.5 * distance_m, 1.5 * distance_m))
    if not state.covered.all():
        i_c, j_c = (rows - 1) / 2, (cols - 1) / 2
        cand = [(i, j) for i in range(rows) for j in range(cols) if not state.covered[i, j]]
        i, j = min(cand, key=lambda c: (state.counts[c], -np.hypot((c[0] - i_c) / rows, (c[1] - j_c) / cols)))
        u, v = (j + 0.5) * w / cols, (i + 0.5) * h / rows
        text = f"cover {_cell_name(i, j, rows, cols)} of the image, board {_tilt_phrase(lr, ud)}"
        return PoseSuggestion((float(u), float(v)), lr, ud, d, text)
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    if state.bars["tilt_lr"] < 1 or state.bars["tilt_ud"] < 1:
        return PoseSuggestion(centre, lr, ud, d, f"tilt the board: {_tilt_phrase(lr, ud)}")
    if state.bars["distance"] < 1:
        word = "closer to" if d < (state.distance_m[0] + state.distance_m[1]) / 2 else "farther from"
        return PoseSuggestion(centre, lr, ud, d, f"move the board {word} the camera (about {d:.2f} m)")
    # Only the number of views is short: spread the rest over the cells reached least.
    i, j = np.unravel_index(int(np.argmin(state.counts)), state.counts.shape)
    u, v = (j + 0.5) * w / cols, (i + 0.5) * h / rows
    more = max(0, cfg.min_views - state.n_views)
    text = f"{more} more view{'s' if more != 1 else ''}: next near {_cell_name(int(i), int(j), rows, cols)}, board {_tilt_phrase(lr, ud)}"
    return PoseSuggestion((float(u), float(v)), lr, ud, d, text)


def motion_px(corners: NDArray[np.float64], previous: NDArray[np.float64] | None) -> float:
    """Largest corner displacement (px) since the previous frame's detection (inf without one)."""
    if previous is None or np.shape(previous) != np.shape(corners):
        return float("inf")
    return float(np.max(np.linalg.norm(np.asarray(corners) - np.asarray(previous), axis=1)))


def assess_view(
    detection: Detection,
    camera: CameraModel,
    board: ChessboardModel,
    taken: list[tuple[NDArray[np.float64], Transform]],
    previous: NDArray[np.float64] | None = None,
    cfg: CoverageConfig | None = None,
    check_motion: bool = True,
) -> Verdict:
    """Whether a detected view may join the views ``taken`` ((corners (N, 2) px, pose ``T_cam_board``) each).

    ``previous`` is the corners of the previous live frame (motion check; skipped when
    ``check_motion`` is False, e.g. for a still image). The detector's own failure reason
    (not found, too cold, blurred, outside) comes first.
    """
    cfg = cfg or CoverageConfig()
    if not detection.found:
        return Verdict(detection.code, detection.reason)
    assert detection.corners is not None
    c = detection.corners
    if check_motion:
        m = motion_px(c, previous)
        if m > cfg.max_motion_px:
            why = "no earlier frame to compare" if not np.isfinite(m) else f"corners moved {m:.1f} px"
            return Verdict(MOVING, f"board moving ({why}, limit {cfg.max_motion_px:.1f} px): hold it still")
    if taken:
        diag = float(np.hypot(camera.width, camera.height))
        tilt = np.array(tilt_deg(board_pose(c, board, camera)))
        for k, (ck, pk) in enumerate(taken):
            sep = float(np.mean(np.linalg.norm(c - ck, axis=1))) / diag
            dtilt = float(np.max(np.abs(tilt - np.array(tilt_deg(pk)))))
            if sep < cfg.similar_frac and dtilt < cfg.similar_deg:
                return Verdict(
                    TOO_SIMILAR,
                    f"too similar to view {k + 1} (corners {100 * sep:.1f}% of the image apart, tilt "
                    f"{dtilt:.0f} degrees apart): move or tilt the board",
                )
    return Verdict(OK)


class CoverageModel:
    """The views of one camera and their coverage; holds parameters and delegates to the functions.

    Parameters
    ----------
    camera:
        A model of the camera for the board poses (a nominal one from the image size and the
        lens's field of view will do: coverage needs tilts to a few degrees).
    board, cfg, distance_m:
        The board, the coverage targets and the working distance (m).
    """

    def __init__(
        self,
        camera: CameraModel,
        board: ChessboardModel,
        cfg: CoverageConfig | None = None,
        distance_m: float = 1.0,
    ) -> None:
        self.camera = camera
        self.board = board
        self.cfg = cfg or CoverageConfig()
        self.distance_m = distance_m
        self.views: dict[str, tuple[NDArray[np.float64], Transform]] = {}

    def add(self, view_id: str, corners: NDArray[np.float64]) -> None:
        c = np.asarray(corners, float).reshape(-1, 2)
        self.views[view_id] = (c, board_pose(c, self.board, self.camera))

    def remove(self, view_id: str) -> None:
        self.views.pop(view_id, None)

    def state(self) -> CoverageState:
        items = list(self.views.values())
        return coverage_state(
            [c for c, _ in items], [p for _, p in items], self.camera, self.cfg, self.distance_m
        )

    def assess(
        self, detection: Detection, previous: NDArray[np.float64] | None = None, check_motion: bool = True
    ) -> Verdict:
        return assess_view(
            detection, self.camera, self.board, list(self.views.values()), previous, self.cfg, check_motion
        )


def nominal_camera(width: int, height: int, hfov_deg: float, name: str) -> CameraModel:
    """A distortion-free camera of the given image size and horizontal field of view (degrees)."""
    return CameraModel.from_fov(width, height, np.deg2rad(hfov_deg), name, dist=())
