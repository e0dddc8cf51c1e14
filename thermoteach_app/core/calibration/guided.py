"""A calibration session captured by following the coverage model's hints on the simulated cell.

The simulated technician does what the wizard asks: for each step (RGB intrinsics, thermal
intrinsics, extrinsics of both cameras to the 3D sensor) it reads the next
:class:`~thermoteach_app.core.calibration.coverage.PoseSuggestion`, moves the board there (with
the small misses of a hand: a few degrees, a few per cent), lets the cell render the three
images, and keeps the view if the wizard accepts it. Touch points are taken on the first
extrinsics views, as the robot registration step does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.coverage import (
    CoverageConfig,
    CoverageModel,
    PoseSuggestion,
    nominal_camera,
)
from thermoteach_app.core.calibration.session import CalibrationSession, CalibrationView, TouchPointRecord
from thermoteach_app.core.frames import RGB, THERMAL, Rig
from thermoteach_app.core.geometry import CameraModel, Transform

#: Wizard steps that capture board views: (name, camera whose coverage guides it).
STEPS = (("rgb", RGB), ("thermal", THERMAL), ("extrinsics", THERMAL))
#: Share of the views each step gets when a total is asked for.
STEP_SHARE = {"rgb": 0.45, "thermal": 0.3, "extrinsics": 0.25}
#: Nominal horizontal fields of view (degrees) of the cell's lenses (datasheets), for the poses of coverage.
NOMINAL_HFOV_DEG = {RGB: 42.0, THERMAL: 24.0}


def board_rotation(tilt_lr_deg: float, tilt_ud_deg: float, roll_deg: float = 0.0) -> NDArray[np.float64]:
    """(3, 3) rotation ``R_cam_board`` of a board with the given tilts (module convention of ``coverage``).

    Roll 0 keeps the board's x axis in the camera's x-z plane (the board upright in the image).
    """
    n = np.array([np.tan(np.radians(tilt_lr_deg)), np.tan(np.radians(tilt_ud_deg)), -1.0])
    z = -n / np.linalg.norm(n)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.column_stack([x, y, z])
    c, s = np.cos(np.radians(roll_deg)), np.sin(np.radians(roll_deg))
    roll = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return r @ roll


def pose_for_suggestion(
    suggestion: PoseSuggestion,
    camera: CameraModel,
    T_sensor_cam: Transform,  # noqa: N803
    board: ChessboardModel,
    must_see: list[tuple[CameraModel, Transform]],
    roll_deg: float = 0.0,
    margin_px: float = 3.0,
) -> Transform | None:
    """Board pose ``T_sensor_board`` that puts the board where ``suggestion`` asks in ``camera``'s image.

    ``must_see`` lists (camera, ``T_cam_sensor``) that must each see the whole board: the
    board slides from the suggested pixel towards the image centre, then backs off, until
    they do. None when no such pose is found.
    """
    from thermoteach_app.core.sensors.simulated.chessboard import board_inside

    r = board_rotation(suggestion.tilt_lr_deg, suggestion.tilt_ud_deg, roll_deg)
    target = np.asarray(suggestion.centre_px, float)
    centre = np.array([(camera.width - 1) / 2.0, (camera.height - 1) / 2.0])
    from thermoteach_app.core.geometry import undistort_pixels

    for grow in (1.0, 1.1, 1.25, 1.4):
        for f in np.linspace(1.0, 0.0, 21):
            uv = centre + f * (target - centre)
            xy = undistort_pixels(uv[None], camera.K, camera.dist_array)[0]
            ray = np.array([xy[0], xy[1], 1.0])
            c_cam = ray / np.linalg.norm(ray) * suggestion.distance_m * grow
            t = c_cam - r @ board.center_m
            pose = T_sensor_cam @ Transform.from_rt(r, t, "board", camera.name)
            if all(board_inside(cam, t_cs @ pose, board, margin_px) for cam, t_cs in must_see):
                return Transform(pose.matrix, "board", "sensor")
    return None


@dataclass
class GuidedLog:
    """What the simulated technician did: per step, the hints followed and the refusals met."""

    hints: dict[str, list[str]] = field(default_factory=dict)
    refused: dict[str, list[str]] = field(default_factory=dict)
    complete: dict[str, bool] = field(default_factory=dict)
    missing: dict[str, list[str]] = field(default_factory=dict)


def step_counts(n_views: int) -> dict[str, int]:
    """Views per step for ``n_views`` in all (each step at least one)."""
    n_rgb = max(1, int(round(STEP_SHARE["rgb"] * n_views)))
    n_th = max(1, int(round(STEP_SHARE["thermal"] * n_views)))
    return {"rgb": n_rgb, "thermal": n_th, "extrinsics": max(1, n_views - n_rgb - n_th)}


def guided_session(
    n_views: int = 30,
    seed: int = 0,
    *,
    rgb_scale: float = 0.5,
    depth_scale: float = 0.5,
    n_touch_views: int = 3,
    touch_noise_m: float = 0.0001,
    board: ChessboardModel | None = None,
    coverage: CoverageConfig | None = None,
    rig: Rig | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[CalibrationSession, Rig, GuidedLog]:
    """A session of ``n_views`` views taken where the coverage model asks; returns it, the true rig and a log.

    The step shares are :data:`STEP_SHARE`; a step that reaches full coverage early keeps
    taking views at the suggested poses (varied tilts) until its share is used.
    """
    from thermoteach_app.core.sensors.simulated.chessboard import render_view, simulate_touch_points
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    board = board or ChessboardModel()
    rig = rig or default_rig(depth_scale=depth_scale, rgb_scale=rgb_scale)
    session = CalibrationSession(board, rig.depth_camera)
    rng = np.random.default_rng(seed)
    log = GuidedLog()
    cams = {RGB: (rig.rgb_camera, rig.T_sensor_rgb), THERMAL: (rig.thermal_camera, rig.T_sensor_thermal)}
    all_three = [
        (rig.rgb_camera, rig.T_rgb_sensor),
        (rig.thermal_camera, rig.T_thermal_sensor),
        (rig.depth_camera, Transform.identity("sensor", "sensor")),
    ]
    counts = step_counts(n_views)
    done = 0
    touch_views = []
    for step, cam_name in STEPS:
        cam, t_sensor_cam = cams[cam_name]
        nominal = nominal_camera(cam.width, cam.height, NOMINAL_HFOV_DEG[cam_name], cam_name)
        model = CoverageModel(nominal, board, coverage)
        must_see = all_three if step == "extrinsics" else [(cam, t_sensor_cam.inverse())]
        log.hints[step], log.refused[step] = [], []
        taken, tries = 0, 0
        while taken < counts[step] and tries < 6 * counts[step]:
            tries += 1
            sug = model.state().suggestion or _varied(model, rng)
            log.hints[step].append(sug.text)
            # A hand misses by a few degrees and a few per cent.
            jitter = PoseSuggestion(
                (
                    sug.centre_px[0] + rng.normal(0, 0.01 * cam.width),
                    sug.centre_px[1] + rng.normal(0, 0.01 * cam.height),
                ),
                sug.tilt_lr_deg + rng.normal(0, 3.0),
                sug.tilt_ud_deg + rng.normal(0, 3.0),
                sug.distance_m * (1 + rng.normal(0, 0.03)),
                sug.text,
            )
            pose = pose_for_suggestion(jitter, cam, t_sensor_cam, board, must_see, rng.uniform(-12, 12))
            if pose is None:
                log.refused[step].append(f"{sug.text}: no pose inside the images")
                continue
            view = render_view(rig, board, pose, rng)
            vid = f"{step}_{taken:03d}"
            session.add_view(CalibrationView(vid, view.rgb, view.thermal_c, view.intensity, view.depth_m))
            det = session.detections(vid)
            d = det.rgb if cam_name == RGB else det.thermal
            assert d is not None
            verdict = model.assess(d, check_motion=False)
            ok = verdict.accepted and (
                step != "extrinsics" or (det.board3d is not None and det.board3d.found)
            )
            if not ok:
                log.refused[step].append(verdict.reason or "the 3D sensor did not see the board")
                session.delete_view(vid)
                continue
            assert d.corners is not None
            model.add(vid, d.corners)
            taken += 1
            done += 1
            if step == "extrinsics" and len(touch_views) < n_touch_views:
                touch_views.append((vid, view))
            if progress is not None:
                progress(step, done, n_views)
        final = model.state()
        log.complete[step], log.missing[step] = final.complete, final.missing
    for t in simulate_touch_points(rig, board, [v for _, v in touch_views], touch_noise_m, seed):
        session.touch_points.append(TouchPointRecord(touch_views[t.view][0], t.corner, t.p_base_m))
    return session, rig, log


def _varied(model: CoverageModel, rng: np.random.Generator) -> PoseSuggestion:
    """Coverage complete: a random cell and tilt, so that extra views still differ."""
    cam, t = model.camera, model.cfg.tilt_target_deg
    u, v = rng.uniform(0.1, 0.9) * cam.width, rng.uniform(0.1, 0.9) * cam.height
    lr, ud = rng.uniform(-t, t), rng.uniform(-t, t)
    return PoseSuggestion(
        (u, v), lr, ud, model.distance_m * rng.uniform(0.85, 1.15), "coverage complete: any new pose"
    )
