"""A calibration session captured in the simulated cell (for the CLI, tests and demos)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.session import CalibrationSession, CalibrationView, TouchPointRecord
from thermoteach_app.core.frames import Rig


def simulated_session(
    n_views: int = 24,
    seed: int = 0,
    *,
    rgb_scale: float = 0.5,
    depth_scale: float = 0.5,
    n_touch_views: int = 3,
    touch_noise_m: float = 0.0001,
    board: ChessboardModel | None = None,
) -> tuple[CalibrationSession, Rig]:
    """A session of ``n_views`` simulated views with touch points on the first ``n_touch_views``.

    Returns the session and the true rig. ``rgb_scale`` and ``depth_scale`` shrink the RGB and
    3D-sensor images (same field of view) to keep it fast; the thermal camera keeps its size.
    """
    from thermoteach_app.core.sensors.simulated.chessboard import simulate_touch_points, simulate_views
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    board = board or ChessboardModel()
    rig = default_rig(depth_scale=depth_scale, rgb_scale=rgb_scale)
    views = simulate_views(rig, board, n_views, seed)
    session = CalibrationSession(board, rig.depth_camera)
    for k, v in enumerate(views):
        session.add_view(CalibrationView(f"view_{k:03d}", v.rgb, v.thermal_c, v.intensity, v.depth_m))
    for t in simulate_touch_points(rig, board, views[:n_touch_views], touch_noise_m, seed):
        session.touch_points.append(TouchPointRecord(f"view_{t.view:03d}", t.corner, t.p_base_m))
    return session, rig


#: How a simulated session places the board: following the coverage hints, or at random.
POSES = ("guided", "random")


def write_simulated_session(
    out_dir: str | Path, n_views: int = 24, seed: int = 0, poses: str = "random", **kwargs: float
) -> Path:
    """Write a simulated calibration session to ``out_dir``.

    ``poses`` is ``"guided"`` (the board goes where the coverage model asks, step by step as in
    the wizard: :func:`~thermoteach_app.core.calibration.guided.guided_session`) or
    ``"random"`` (random poses seen whole by all three sensors: the views miss the corners of
    the wider RGB image). Besides the session it writes ``truth.json`` (the true rig) and
    ``touch_pairs.csv`` (TCP positions in the base frame and the corners measured by the 3D
    sensor, metres) for ``thermoteach calibrate robot --pairs``.
    """
    if poses not in POSES:
        raise ValueError(f"poses must be one of {POSES}, got {poses!r}")
    if poses == "guided":
        from thermoteach_app.core.calibration.guided import guided_session

        session, rig, _ = guided_session(n_views, seed, **kwargs)  # type: ignore[arg-type]
    else:
        session, rig = simulated_session(n_views, seed, **kwargs)  # type: ignore[arg-type]
    out = session.save(out_dir)
    (out / "truth.json").write_text(json.dumps({"rig": rig.to_dict()}, indent=1))
    rows = ["base_x,base_y,base_z,sensor_x,sensor_y,sensor_z"]
    for t in session.touch_points:
        d = session.detections(t.view_id).board3d
        if d is None or d.corners_sensor is None:
            continue
        vals = np.concatenate([t.p_base_m, d.corners_sensor[t.corner]])
        rows.append(",".join(f"{x:.7f}" for x in vals))
    (out / "touch_pairs.csv").write_text("\n".join(rows) + "\n")
    return out


def write_simulated_hand_eye(
    out_dir: str | Path, n_views: int = 12, seed: int = 0, scale: float = 0.5
) -> Path:
    """A hand-eye session (board on the flange, a flange pose per view) and ``truth.json`` in ``out_dir``."""
    from thermoteach_app.core.sensors.simulated.chessboard import simulate_hand_eye
    from thermoteach_app.core.sensors.simulated.rig import default_rig

    board = ChessboardModel()
    rig = default_rig(depth_scale=scale, rgb_scale=scale)
    sim = simulate_hand_eye(rig, board, n_views, seed)
    session = CalibrationSession(board, rig.depth_camera)
    for k, v in enumerate(sim.views):
        session.add_view(
            CalibrationView(f"pose_{k:03d}", None, None, v.intensity, v.depth_m, v.T_base_flange)
        )
    out = session.save(out_dir)
    truth = {"rig": rig.to_dict(), "T_flange_board": sim.T_flange_board.to_dict()}
    (out / "truth.json").write_text(json.dumps(truth, indent=1))
    return out
