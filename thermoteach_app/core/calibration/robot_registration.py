"""Registration of the 3D sensor in the robot's base frame: ``T_base_sensor``.

(a) Touch points: the TCP is jogged to points the sensor also measures (board corners); a
rigid fit (Kabsch/Umeyama without scale) gives the transform and its residual in mm.
(b) Hand-eye, board on the flange (eye-to-hand): OpenCV's ``calibrateRobotWorldHandEye``
(Shah) gives a closed-form start, refined by least squares on the board corners measured in
3D by the 3D sensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from thermoteach_app.core.calibration.board3d import kabsch
from thermoteach_app.core.calibration.intrinsics import CalibrationError
from thermoteach_app.core.frames import BASE, SENSOR
from thermoteach_app.core.geometry import Transform

FLANGE = "flange"
BOARD = "board"


@dataclass
class RegistrationResult:
    """``T_base_sensor`` with its quality.

    Attributes
    ----------
    T_base_sensor:
        Pose of the 3D sensor in the robot base frame.
    residuals_m:
        (N,) distance of each point (or corner) from its fitted position (m).
    method:
        ``"touch_points"``, ``"hand_eye"``, or ``"loaded"`` (from an earlier calibration file,
        whose residuals are known only by their summary).
    T_flange_board:
        Hand-eye only: the board's mount on the flange.
    summary_mm:
        (RMS, max) in mm where ``residuals_m`` is empty (a loaded registration); NaN when unknown.
    """

    T_base_sensor: Transform
    residuals_m: NDArray[np.float64]
    method: str
    T_flange_board: Transform | None = None
    summary_mm: tuple[float, float] | None = None

    @property
    def rms_mm(self) -> float:
        if len(self.residuals_m) == 0:
            return float(self.summary_mm[0]) if self.summary_mm else float("nan")
        return float(np.sqrt(np.mean(self.residuals_m**2))) * 1000.0

    @property
    def max_mm(self) -> float:
        if len(self.residuals_m) == 0:
            return float(self.summary_mm[1]) if self.summary_mm else float("nan")
        return float(np.max(self.residuals_m)) * 1000.0


def register_touch_points(
    p_sensor_m: NDArray[np.float64], p_base_m: NDArray[np.float64]
) -> RegistrationResult:
    """Rigid fit of (N, 3) sensor-frame points to the (N, 3) TCP positions in the base frame (m).

    Needs at least three points that are not on one line; four or more give a residual.
    """
    ps, pb = np.asarray(p_sensor_m, float), np.asarray(p_base_m, float)
    if ps.shape != pb.shape or ps.ndim != 2 or ps.shape[1] != 3:
        raise CalibrationError(f"touch points: sensor {ps.shape} and base {pb.shape} must both be (N, 3)")
    if len(ps) < 3:
        raise CalibrationError(f"touch points: {len(ps)} pairs given, need at least 3")
    if not (np.all(np.isfinite(ps)) and np.all(np.isfinite(pb))):
        raise CalibrationError("touch points: non-finite coordinates")
    try:
        r, t = kabsch(ps, pb)
    except ValueError as exc:
        raise CalibrationError(f"touch points: {exc}") from exc
    res = np.linalg.norm(ps @ r.T + t - pb, axis=1)
    return RegistrationResult(Transform.from_rt(r, t, SENSOR, BASE), res, "touch_points")


def _to_vec(t: Transform) -> NDArray[np.float64]:
    return np.concatenate([Rotation.from_matrix(t.rotation).as_rotvec(), t.translation])


def _from_vec(x: NDArray[np.float64], src: str, dst: str) -> Transform:
    return Transform.from_rotvec(x[:3], x[3:], src, dst)


def register_hand_eye(
    T_sensor_board: list[Transform],  # noqa: N803
    T_base_flange: list[Transform],  # noqa: N803
    board_points_m: NDArray[np.float64],
) -> RegistrationResult:
    """Hand-eye (eye-to-hand) registration from board poses measured by the 3D sensor.

    Parameters
    ----------
    T_sensor_board:
        Board pose per robot pose, from the 3D sensor (e.g. :func:`detect_board_3d`).
    T_base_flange:
        The robot's flange pose at each of those captures.
    board_points_m:
        (M, 3) board points (its inner corners) in the board frame, for the refinement.
    """
    import cv2

    if len(T_sensor_board) != len(T_base_flange):
        raise CalibrationError(
            f"hand-eye: {len(T_sensor_board)} board poses but {len(T_base_flange)} robot poses"
        )
    if len(T_sensor_board) < 3:
        raise CalibrationError(f"hand-eye: {len(T_sensor_board)} robot poses, need at least 3 (better 10)")
    # OpenCV's robot-world/hand-eye solves cTw wTb = cTg gTb. Eye-to-hand mapping: its
    # "camera" is our board (moves with the gripper), its "world" our static sensor.
    t_bs = [p.inverse() for p in T_sensor_board]
    t_fb = [p.inverse() for p in T_base_flange]
    r_b2w, t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
        [p.rotation for p in t_bs],
        [p.translation.reshape(3, 1) for p in t_bs],
        [p.rotation for p in t_fb],
        [p.translation.reshape(3, 1) for p in t_fb],
        method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    )
    t_sensor_base0 = Transform.from_rt(r_b2w, np.ravel(t_b2w), BASE, SENSOR)
    t_board_flange0 = Transform.from_rt(r_g2c, np.ravel(t_g2c), FLANGE, BOARD)
    pts = np.asarray(board_points_m, float)
    measured = np.stack([p.apply(pts) for p in T_sensor_board])

    def resid(x: NDArray[np.float64]) -> NDArray[np.float64]:
        t_sb = _from_vec(x[:6], BASE, SENSOR)
        t_fbd = _from_vec(x[6:], BOARD, FLANGE)
        pred = np.stack([(t_sb @ f @ t_fbd).apply(pts) for f in T_base_flange])
        return (pred - measured).ravel()

    x0 = np.concatenate([_to_vec(t_sensor_base0), _to_vec(t_board_flange0.inverse())])
    sol = least_squares(resid, x0, method="lm", xtol=1e-12, ftol=1e-12)
    t_sensor_base = _from_vec(sol.x[:6], BASE, SENSOR)
    t_flange_board = _from_vec(sol.x[6:], BOARD, FLANGE)
    res = np.linalg.norm(resid(sol.x).reshape(-1, 3), axis=1)
    return RegistrationResult(t_sensor_base.inverse(), res, "hand_eye", t_flange_board)
