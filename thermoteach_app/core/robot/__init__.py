"""Robot path: from contact points to a checked, timed UR path; export and execution (Qt-free).

contact points (sensor frame) -> :func:`plan_robot_path` -> :class:`RobotPath` (base frame,
joints on one IK branch) -> :func:`check_path` / :class:`PathEditor` -> URScript, JSON, or a
:class:`Robot` (``SimulatedUR`` by default; ``URRtdeRobot``, ``URScriptSender`` for a real arm).
"""

from thermoteach_app.core.robot.base import Robot, RobotState
from thermoteach_app.core.robot.checks import CheckConfig, CheckReport, Failure, check_path
from thermoteach_app.core.robot.editing import Delete, Insert, Nudge, PathEditor, Resample, Smooth, Trim
from thermoteach_app.core.robot.errors import PathCheckError, PathEditError, RobotError, RobotPathFileError
from thermoteach_app.core.robot.kinematics import (
    UR_MODELS,
    URModel,
    forward_kinematics,
    get_model,
    inverse_kinematics,
    solve_path_ik,
)
from thermoteach_app.core.robot.orientation import estimate_normals, tool_rotations
from thermoteach_app.core.robot.path import RobotPath
from thermoteach_app.core.robot.pathjson import load_robot_path, save_robot_path
from thermoteach_app.core.robot.planner import PlanConfig, plan_from_contact_path, plan_robot_path
from thermoteach_app.core.robot.simulated import SimulatedUR
from thermoteach_app.core.robot.timing import JointTrajectory, RobotLimits, time_parameterize
from thermoteach_app.core.robot.urscript import sanitize_program_name, urscript_program, urscript_programs

__all__ = [
    "UR_MODELS",
    "CheckConfig",
    "CheckReport",
    "Delete",
    "Failure",
    "Insert",
    "JointTrajectory",
    "Nudge",
    "PathCheckError",
    "PathEditError",
    "PathEditor",
    "PlanConfig",
    "Resample",
    "Robot",
    "RobotError",
    "RobotLimits",
    "RobotPath",
    "RobotPathFileError",
    "RobotState",
    "SimulatedUR",
    "Smooth",
    "Trim",
    "URModel",
    "check_path",
    "estimate_normals",
    "forward_kinematics",
    "get_model",
    "inverse_kinematics",
    "load_robot_path",
    "plan_from_contact_path",
    "plan_robot_path",
    "sanitize_program_name",
    "save_robot_path",
    "solve_path_ik",
    "time_parameterize",
    "tool_rotations",
    "urscript_program",
    "urscript_programs",
]
