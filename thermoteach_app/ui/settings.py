"""The app's persisted settings (QSettings) and where teaching sessions go (QStandardPaths).

The organisation and application names are set once, by :func:`configure_application`, before
any ``QSettings()`` is made; tests point QSettings at a temporary folder (tests/ui/conftest.py),
so they never read or write the user's settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QCoreApplication, QSettings, QStandardPaths

from thermoteach_app.core.cell_status import DEFAULT_MAX_AGE_DAYS, RobotInfo
from thermoteach_app.core.robot.kinematics import UR_MODELS
from thermoteach_app.core.robot.timing import RobotLimits
from thermoteach_app.core.thermal_display import ThermalRange

ORGANIZATION = "ThermoTeach"
APPLICATION = "ThermoTeach"

THERMAL_MODE = "thermal/mode"
THERMAL_FIXED_LO = "thermal/fixed_lo_c"
THERMAL_FIXED_HI = "thermal/fixed_hi_c"
THERMAL_SPAN = "thermal/trace_span_k"
SESSIONS_ROOT = "sessions/root"
RECENT_SESSIONS = "sessions/recent"
TEACH_STROKE = "teach/stroke"
TEACH_SPEED = "teach/speed_mm_s"
TEACH_PRESSURE = "teach/pressure"
CALIBRATION_FILE = "calibration/file"
CALIBRATION_MAX_AGE = "calibration/max_age_days"
MAX_RECENT = 8


def configure_application(app: QCoreApplication) -> None:
    """Set the organisation and application names QSettings and QStandardPaths use (once, at start)."""
    app.setOrganizationName(ORGANIZATION)
    app.setApplicationName(APPLICATION)


def _float(settings: QSettings, key: str, default: float) -> float:
    try:
        return float(settings.value(key, default))
    except (TypeError, ValueError):
        return default


def load_thermal_range(settings: QSettings | None = None) -> ThermalRange:
    """The saved thermal display range; the default (trace mode) when none is saved or it is invalid."""
    s = settings or QSettings()
    d = ThermalRange()
    try:
        return ThermalRange(
            mode=str(s.value(THERMAL_MODE, d.mode)),
            fixed_c=(_float(s, THERMAL_FIXED_LO, d.fixed_c[0]), _float(s, THERMAL_FIXED_HI, d.fixed_c[1])),
            trace_span_k=_float(s, THERMAL_SPAN, d.trace_span_k),
        )
    except ValueError:
        return d


def save_thermal_range(setting: ThermalRange, settings: QSettings | None = None) -> None:
    """Save the thermal display range."""
    s = settings or QSettings()
    s.setValue(THERMAL_MODE, setting.mode)
    s.setValue(THERMAL_FIXED_LO, setting.fixed_c[0])
    s.setValue(THERMAL_FIXED_HI, setting.fixed_c[1])
    s.setValue(THERMAL_SPAN, setting.trace_span_k)


def default_sessions_root() -> Path:
    """``<AppDataLocation>/sessions``: the user's data folder for the app (e.g. ~/.local/share/ThermoTeach/ThermoTeach)."""
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".thermoteach") / "sessions"


def sessions_root(settings: QSettings | None = None) -> Path:
    """Where new teaching sessions are created: the saved choice, else :func:`default_sessions_root`."""
    s = settings or QSettings()
    value = s.value(SESSIONS_ROOT, "")
    return Path(str(value)) if value else default_sessions_root()


def recent_sessions(settings: QSettings | None = None) -> list[Path]:
    """The recently opened or recorded session folders, newest first."""
    s = settings or QSettings()
    value = s.value(RECENT_SESSIONS, [])
    items = [value] if isinstance(value, str) else list(value or [])
    return [Path(str(v)) for v in items if v]


def add_recent_session(folder: Path, settings: QSettings | None = None) -> None:
    """Put ``folder`` first in the recent sessions (at most :data:`MAX_RECENT`)."""
    s = settings or QSettings()
    items = [p for p in recent_sessions(s) if p != folder]
    s.setValue(RECENT_SESSIONS, [str(p) for p in [folder, *items][:MAX_RECENT]])


def max_calibration_age_days(settings: QSettings | None = None) -> float:
    """Age (days) beyond which the status strip flags the calibration (default 30)."""
    return _float(settings or QSettings(), CALIBRATION_MAX_AGE, DEFAULT_MAX_AGE_DAYS)


# -- the robot ------------------------------------------------------------------------------
ROBOT_MODEL = "robot/model"
ROBOT_BACKEND = "robot/backend"
ROBOT_HOST = "robot/host"
ROBOT_TCP = "robot/tcp"
ROBOT_SPEED = "robot/contact_speed_mm_s"
ROBOT_FIRST_RUN = "robot/first_run_percent"
#: Backends the app can run a path on.
ROBOT_BACKENDS = ("simulated", "ur-rtde")
DEFAULT_CONTACT_SPEED_MM_S = 50.0
#: The first run of a path at a quarter of its speed (the core's FIRST_RUN_SPEED_SCALE).
DEFAULT_FIRST_RUN_PERCENT = 25.0


@dataclass(frozen=True)
class RobotSettings:
    """The robot as the technician set it up (Settings > Robot).

    Attributes
    ----------
    model, backend, host:
        Arm model (``ur5e``), ``simulated`` or ``ur-rtde``, and the controller's address.
    tcp:
        (6,) the tool on the flange [x, y, z, rx, ry, rz] (m, axis-angle rad), or None when
        it was never set: the app then never runs a path on a real arm (a zero TCP would
        drive the flange itself onto the part).
    contact_speed_mm_s:
        TCP speed along the contact part (the export's and run's ``speed``).
    first_run_percent:
        Speed of the first run of a path, percent of the planned speed.
    """

    model: str = "ur5e"
    backend: str = "simulated"
    host: str = ""
    tcp: tuple[float, ...] | None = None
    contact_speed_mm_s: float = DEFAULT_CONTACT_SPEED_MM_S
    first_run_percent: float = DEFAULT_FIRST_RUN_PERCENT

    @property
    def tcp_configured(self) -> bool:
        return self.tcp is not None and any(abs(v) > 0 for v in self.tcp)

    def info(self) -> RobotInfo:
        """The status strip's :class:`~thermoteach_app.core.cell_status.RobotInfo`."""
        return RobotInfo(
            model=self.model, backend=self.backend, host=self.host or None, tcp=self.tcp
        )

    def limits(self) -> RobotLimits:
        """Motion limits with this contact speed (free moves never slower than it)."""
        d = RobotLimits()
        v = self.contact_speed_mm_s * 1e-3
        return RobotLimits(
            tcp_speed_m_s=max(d.tcp_speed_m_s, v),
            tcp_accel_m_s2=d.tcp_accel_m_s2,
            joint_speed_rad_s=d.joint_speed_rad_s,
            joint_accel_rad_s2=d.joint_accel_rad_s2,
            contact_speed_m_s=v,
        )


def _tcp(value: object) -> tuple[float, ...] | None:
    items = value.split(",") if isinstance(value, str) else list(value or [])  # type: ignore[call-overload]
    try:
        tcp = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        return None
    return tcp if len(tcp) == 6 and all(math.isfinite(v) for v in tcp) else None


def load_robot_settings(settings: QSettings | None = None) -> RobotSettings:
    """The saved robot settings; the defaults for anything missing or invalid."""
    s = settings or QSettings()
    d = RobotSettings()
    model = str(s.value(ROBOT_MODEL, d.model)).lower()
    backend = str(s.value(ROBOT_BACKEND, d.backend))
    speed = _float(s, ROBOT_SPEED, d.contact_speed_mm_s)
    first = _float(s, ROBOT_FIRST_RUN, d.first_run_percent)
    return RobotSettings(
        model=model if model in UR_MODELS else d.model,
        backend=backend if backend in ROBOT_BACKENDS else d.backend,
        host=str(s.value(ROBOT_HOST, "") or ""),
        tcp=_tcp(s.value(ROBOT_TCP, "")),
        contact_speed_mm_s=speed if 1.0 <= speed <= 1000.0 else d.contact_speed_mm_s,
        first_run_percent=first if 1.0 <= first <= 100.0 else d.first_run_percent,
    )


def save_robot_settings(robot: RobotSettings, settings: QSettings | None = None) -> None:
    """Save the robot settings."""
    s = settings or QSettings()
    s.setValue(ROBOT_MODEL, robot.model)
    s.setValue(ROBOT_BACKEND, robot.backend)
    s.setValue(ROBOT_HOST, robot.host)
    s.setValue(ROBOT_TCP, "" if robot.tcp is None else ",".join(repr(float(v)) for v in robot.tcp))
    s.setValue(ROBOT_SPEED, robot.contact_speed_mm_s)
    s.setValue(ROBOT_FIRST_RUN, robot.first_run_percent)
