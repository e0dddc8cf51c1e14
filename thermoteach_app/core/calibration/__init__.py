"""Calibration of the RGB, thermal and 3D sensors and of the robot base (Qt-free back end).

Steps: board detection (:mod:`.detect`, :mod:`.board3d`, sub-pixel corners :mod:`.subpixel`),
intrinsics (:mod:`.intrinsics`), extrinsics relative to the 3D sensor (:mod:`.extrinsics`), robot base registration
(:mod:`.robot_registration`), the session a wizard drives (:mod:`.session`) and the
calibration file (:mod:`.calibration_file`).
"""

from thermoteach_app.core.calibration.board import BoardError, ChessboardModel, parse_board_size
from thermoteach_app.core.calibration.calibration_file import (
    CalibrationRecord,
    load_rig,
    read_calibration,
    write_calibration,
)
from thermoteach_app.core.calibration.intrinsics import CalibrationError
from thermoteach_app.core.calibration.session import CalibrationSession, CalibrationView, SessionResult

__all__ = [
    "BoardError",
    "CalibrationError",
    "CalibrationRecord",
    "CalibrationSession",
    "CalibrationView",
    "ChessboardModel",
    "SessionResult",
    "load_rig",
    "parse_board_size",
    "read_calibration",
    "write_calibration",
]
