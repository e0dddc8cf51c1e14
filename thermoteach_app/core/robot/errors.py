"""Errors of the robot path layer; all are :class:`~thermoteach_app.errors.ThermoTeachError`."""

from __future__ import annotations

from typing import TYPE_CHECKING

from thermoteach_app.errors import InputFileError, ThermoTeachError

if TYPE_CHECKING:
    from thermoteach_app.core.robot.checks import CheckReport


class RobotError(ThermoTeachError):
    """Base of the robot path and robot execution errors."""


class RobotModelError(RobotError):
    """An unknown robot model name."""


class PathEditError(RobotError):
    """An edit operation would leave the path invalid; the message says why."""


class PathCheckError(RobotError):
    """A path failed its checks; it must not be exported for execution nor sent.

    Attributes
    ----------
    report:
        The full :class:`~thermoteach_app.core.robot.checks.CheckReport`.
    """

    def __init__(self, report: CheckReport) -> None:
        self.report = report
        super().__init__(f"path failed its checks: {report.summary()}")


class RobotConnectionError(RobotError):
    """The robot cannot be reached, or the connection was lost."""


class ProtectiveStopError(RobotError):
    """The controller stopped the robot (protective stop, emergency stop or safeguard stop)."""


class RobotPathFileError(InputFileError):
    """A robot path JSON file is missing, malformed, or has invalid values."""
