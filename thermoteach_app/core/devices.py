"""Which sensor and robot the program talks to: a typed configuration read from a TOML file.

Schema (every key optional; no file at all means the simulated cell and the simulated arm)::

    [sensor]
    backend = "simulated"            # "simulated" | "replay" | "realsense-thermal"

    [sensor.simulated]               # any SimulationConfig field, e.g.
    object = "plate"                 # a mesh path is relative to this file's folder
    depth_scale = 0.5

    [sensor.replay]
    path = "recordings/take1"        # required; relative to this file's folder
    loop = false
    realtime = false

    [sensor.realsense-thermal]
    calibration = "rig.yaml"         # needed to fuse (the thermal camera's pose); not for the guided calibration
    serial = ""                      # RealSense serial; "" = first found
    depth_width = 848
    depth_height = 480
    colour_width = 1280
    colour_height = 720
    fps = 30
    max_skew_s = 0.01
    timeout_s = 2.0

    [sensor.realsense-thermal.thermal]
    source = "gige"                  # "gige" (harvesters + GenTL) | "uvc" (OpenCV, Y16)
    cti = "/opt/spinnaker/lib/spinnaker-gentl/Spinnaker_GenTL.cti"   # gige: required
    serial = ""                      # gige: camera serial; "" = first found
    resolution_k = 0.04              # K per count (gige 0.04, uvc 0.01)
    device = 0                       # uvc: index or "/dev/videoN"
    width = 160                      # uvc frame size
    height = 120

    [sensor.realsense-thermal.thermal.nodes]   # gige: GenICam features written at connect
    PixelFormat = "Mono14"

    [robot]
    backend = "simulated"            # "simulated" | "ur-rtde" | "script"
    model = "ur5e"
    host = "192.168.1.10"            # required for ur-rtde and script
    port = 30002                     # script: the controller's secondary interface
    tcp = [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]   # the tool on the flange: x, y, z (m), rx, ry, rz (rad)

Every mistake (unknown key or backend, wrong type, missing required key) raises
:class:`~thermoteach_app.errors.InputFileError` naming the file and the key. Loading connects to
nothing; :func:`open_sensor` and :func:`open_robot` build (and, for the sensor, connect) the
configured backend, importing its SDK only then.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from thermoteach_app.core.sensors.base import Sensor
from thermoteach_app.core.sensors.simulated.config import OBJECTS, SimulationConfig
from thermoteach_app.errors import InputFileError

SENSOR_BACKENDS = ("simulated", "replay", "realsense-thermal")
THERMAL_SOURCES = ("gige", "uvc")
ROBOT_BACKENDS = ("simulated", "ur-rtde", "script")


@dataclass(frozen=True)
class ReplayConfig:
    """``[sensor.replay]``: a recording folder played as a live sensor (path absolute after loading)."""

    path: Path
    loop: bool = False
    realtime: bool = False


@dataclass(frozen=True)
class ThermalConfig:
    """``[sensor.realsense-thermal.thermal]``.

    Defaults: a FLIR A35 over GigE Vision in 14-bit TemperatureLinear, 0.04 K per count (its high
    resolution mode); a UVC camera is a Lepton 3.5 (160 x 120) at 0.01 K per count (centikelvin).
    """

    source: str = "gige"
    cti: str | None = None
    serial: str | None = None
    resolution_k: float | None = None
    device: int | str = 0
    width: int = 160
    height: int = 120
    nodes: tuple[tuple[str, Any], ...] | None = None

    @property
    def kelvin_per_count(self) -> float:
        """The resolution, defaulting per source (GigE A35 0.04 K, UVC centikelvin 0.01 K)."""
        if self.resolution_k is not None:
            return self.resolution_k
        return 0.04 if self.source == "gige" else 0.01


@dataclass(frozen=True)
class RealSenseThermalConfig:
    """``[sensor.realsense-thermal]``: the real head (see ``RealSensorHead`` for the meaning).

    Defaults are the RealSense D4xx's best depth mode (848 x 480) with 1280 x 720 colour at
    30 Hz, and a 10 ms skew limit (below half the 30 Hz interval, above the A35's 60 Hz jitter).
    """

    calibration: Path | None
    serial: str | None = None
    depth_size: tuple[int, int] = (848, 480)
    colour_size: tuple[int, int] = (1280, 720)
    fps: int = 30
    max_skew_s: float = 0.01
    timeout_s: float = 2.0
    thermal: ThermalConfig = field(default_factory=ThermalConfig)


@dataclass(frozen=True)
class SensorConfig:
    """``[sensor]``: the backend and its section (the simulated cell by default)."""

    backend: str = "simulated"
    simulated: SimulationConfig = field(default_factory=SimulationConfig)
    replay: ReplayConfig | None = None
    realsense_thermal: RealSenseThermalConfig | None = None


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: the simulated UR5e by default; a real arm needs ``host``.

    ``tcp`` is the tool centre point on the flange, ``[x, y, z, rx, ry, rz]`` in metres and
    axis-angle radians as ``set_tcp`` takes it; None: not configured (``thermoteach run``
    then needs ``--tcp``).
    """

    backend: str = "simulated"
    model: str = "ur5e"
    host: str | None = None
    port: int = 30002
    tcp: tuple[float, float, float, float, float, float] | None = None


@dataclass(frozen=True)
class DeviceConfig:
    """The whole device configuration; ``source`` is the file it was read from (None: defaults)."""

    sensor: SensorConfig = field(default_factory=SensorConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    source: Path | None = None


_MISSING = object()


class _Section:
    """One TOML table being read: typed access by key, unknown keys reported at the end."""

    def __init__(self, path: Path, name: str, data: Any) -> None:
        if not isinstance(data, dict):
            raise InputFileError(path, f"{name}: must be a table, got {type(data).__name__}")
        self.path, self.name, self.data = path, name, data
        self.used: set[str] = set()

    def fail(self, key: str, problem: str) -> InputFileError:
        return InputFileError(self.path, f"{self.name}.{key}: {problem}")

    def get(self, key: str, kinds: tuple[type, ...], default: Any = _MISSING, what: str = "") -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.fail(key, f"missing{what}")
            return default
        v = self.data[key]
        # TOML booleans are ints to Python: never accept one where a number is meant, or vice versa.
        ok = isinstance(v, kinds) and not (isinstance(v, bool) and bool not in kinds)
        if not ok:
            names = " or ".join("number" if k is float else k.__name__ for k in kinds)
            raise self.fail(key, f"must be {names}, got {v!r}")
        return float(v) if float in kinds and isinstance(v, int) and not isinstance(v, bool) else v

    def choice(self, key: str, options: tuple[str, ...], default: str) -> str:
        v = self.get(key, (str,), default)
        if v not in options:
            raise self.fail(key, f"unknown backend {v!r}; choose one of {', '.join(options)}")
        return v

    def positive(self, key: str, default: float) -> float:
        v = self.get(key, (float, int), default)
        if not v > 0:
            raise self.fail(key, f"must be positive, got {v}")
        return float(v)

    def size(self, key: str, default: int) -> int:
        v = self.get(key, (int,), default)
        if v <= 0:
            raise self.fail(key, f"must be a positive integer, got {v}")
        return int(v)

    def finish(self, *subtables: str) -> None:
        unknown = sorted(set(self.data) - self.used - set(subtables))
        if unknown:
            raise self.fail(
                unknown[0], f"unknown key (known: {', '.join(sorted(self.used | set(subtables)))})"
            )


def _resolve(base: Path, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else (base / p)


def _simulation(path: Path, data: Any) -> SimulationConfig:
    sec = _Section(path, "sensor.simulated", data)
    kw: dict[str, Any] = {}
    for f in fields(SimulationConfig):
        if f.name not in sec.data:
            continue
        t = str(f.type)
        kinds: tuple[type, ...]
        if "tuple" in t:
            kinds = (list,)
        elif t.startswith("float"):
            kinds = (float, int)
        elif t.startswith("int"):
            kinds = (int,)
        else:
            kinds = (str,)
        v = sec.get(f.name, kinds)
        if f.name == "object" and v not in OBJECTS:
            v = str(_resolve(path.parent, v))
        kw[f.name] = v
    sec.finish()
    try:
        return SimulationConfig.from_dict(kw)
    except (TypeError, ValueError) as exc:
        msg = str(exc).removeprefix("SimulationConfig.")
        raise InputFileError(path, f"sensor.simulated.{msg}") from None


def _thermal(path: Path, data: Any) -> ThermalConfig:
    sec = _Section(path, "sensor.realsense-thermal.thermal", data)
    source = sec.get("source", (str,), "gige")
    if source not in THERMAL_SOURCES:
        raise sec.fail(
            "source", f"unknown thermal camera source {source!r}; choose one of {', '.join(THERMAL_SOURCES)}"
        )
    cti = sec.get("cti", (str,), None)
    if source == "gige" and not cti:
        raise sec.fail("cti", "missing (the GenTL producer .cti file of the GigE camera's SDK)")
    res = sec.get("resolution_k", (float, int), None)
    if res is not None and not res > 0:
        raise sec.fail("resolution_k", f"must be positive kelvin per count, got {res}")
    nodes = sec.get("nodes", (dict,), None)
    if nodes is not None:
        bad = [k for k, v in nodes.items() if not isinstance(v, str | int | float | bool)]
        if bad:
            raise InputFileError(
                path, f"sensor.realsense-thermal.thermal.nodes.{bad[0]}: must be a plain value"
            )
    cfg = ThermalConfig(
        source=source,
        cti=str(_resolve(path.parent, cti)) if cti else None,
        serial=sec.get("serial", (str,), "") or None,
        resolution_k=None if res is None else float(res),
        device=sec.get("device", (int, str), 0),
        width=sec.size("width", 160),
        height=sec.size("height", 120),
        nodes=None if nodes is None else tuple(nodes.items()),
    )
    sec.finish()
    return cfg


def _realsense_thermal(path: Path, data: Any) -> RealSenseThermalConfig:
    sec = _Section(path, "sensor.realsense-thermal", data)
    calib = sec.get("calibration", (str,), "", what=" (the rig calibration file: see docs/calibration.md)")
    cfg = RealSenseThermalConfig(
        calibration=_resolve(path.parent, calib) if calib else None,
        serial=sec.get("serial", (str,), "") or None,
        depth_size=(sec.size("depth_width", 848), sec.size("depth_height", 480)),
        colour_size=(sec.size("colour_width", 1280), sec.size("colour_height", 720)),
        fps=sec.size("fps", 30),
        max_skew_s=sec.positive("max_skew_s", 0.01),
        timeout_s=sec.positive("timeout_s", 2.0),
        thermal=_thermal(path, sec.data.get("thermal", {})),
    )
    sec.finish("thermal")
    return cfg


def _robot(path: Path, data: Any) -> RobotConfig:
    from thermoteach_app.core.robot.kinematics import UR_MODELS

    sec = _Section(path, "robot", data)
    backend = sec.choice("backend", ROBOT_BACKENDS, "simulated")
    model = sec.get("model", (str,), "ur5e").lower()
    if model not in UR_MODELS:
        raise sec.fail("model", f"unknown robot model {model!r}; known: {', '.join(UR_MODELS)}")
    host = sec.get("host", (str,), None) or None
    if backend != "simulated" and host is None:
        raise sec.fail("host", f"missing (the controller's address, required for backend {backend!r})")
    port = sec.size("port", 30002)
    tcp = sec.get("tcp", (list,), None)
    if tcp is not None:
        if len(tcp) != 6 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in tcp
        ):
            raise sec.fail("tcp", f"must be 6 finite numbers [x, y, z, rx, ry, rz] (m, rad), got {tcp!r}")
        tcp = tuple(float(v) for v in tcp)
        if max(abs(v) for v in tcp[:3]) > 1.0:
            raise sec.fail("tcp", f"offset {tcp[:3]} m is more than 1 m from the flange")
    sec.finish()
    return RobotConfig(backend=backend, model=model, host=host, port=port, tcp=tcp)


def parse_device_config(data: dict[str, Any], path: Path) -> DeviceConfig:
    """The configuration of a parsed TOML document ``data`` read from ``path`` (for error messages)."""
    unknown = sorted(set(data) - {"sensor", "robot"})
    if unknown:
        raise InputFileError(path, f"{unknown[0]}: unknown section (known: robot, sensor)")
    sec = _Section(path, "sensor", data.get("sensor", {}))
    backend = sec.choice("backend", SENSOR_BACKENDS, "simulated")
    sections = {"simulated", "replay", "realsense-thermal"}
    simulated = _simulation(path, sec.data.get("simulated", {}))
    replay = None
    if "replay" in sec.data or backend == "replay":
        r = _Section(path, "sensor.replay", sec.data.get("replay", {}))
        where = r.get("path", (str,), what=" (the recording folder to play)")
        replay = ReplayConfig(
            _resolve(path.parent, where), r.get("loop", (bool,), False), r.get("realtime", (bool,), False)
        )
        r.finish()
    real = None
    if "realsense-thermal" in sec.data or backend == "realsense-thermal":
        real = _realsense_thermal(path, sec.data.get("realsense-thermal", {}))
    sec.finish(*sections)
    sensor = SensorConfig(backend=backend, simulated=simulated, replay=replay, realsense_thermal=real)
    return DeviceConfig(sensor=sensor, robot=_robot(path, data.get("robot", {})), source=path)


def load_device_config(path: str | Path | None) -> DeviceConfig:
    """Read a device configuration file; None gives the defaults (simulated sensor and arm).

    Raises
    ------
    InputFileError
        The file is missing, not TOML, or a key is unknown, of the wrong type or missing.
    """
    if path is None:
        return DeviceConfig()
    p = Path(path)
    try:
        with open(p, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise InputFileError(p, "device configuration file not found") from None
    except OSError as exc:
        raise InputFileError(p, f"cannot read the device configuration ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(p, f"not a valid TOML file: {exc}") from None
    return parse_device_config(data, p)


def open_sensor(
    config: DeviceConfig | None = None,
    *,
    looping: bool = False,
    realsense_module: Any = None,
    harvester_factory: Callable[[], Any] | None = None,
    capture_factory: Callable[[int | str, int], Any] | None = None,
) -> Sensor:
    """Open the configured sensor (a real head is connected before it is returned).

    Parameters
    ----------
    config:
        The configuration; None: the defaults (the simulated cell).
    looping:
        For the simulated cell: start the stroke again after its end (the app's live view).
    realsense_module, harvester_factory, capture_factory:
        Stand-ins for the SDKs (tests); default: the real SDKs, imported on connect.
    """
    cfg = (config or DeviceConfig()).sensor
    if cfg.backend == "simulated":
        from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

        return SimulatedCell(cfg.simulated, looping=looping)
    if cfg.backend == "replay":
        from thermoteach_app.core.recording.replay import ReplaySensor

        assert cfg.replay is not None
        return ReplaySensor(cfg.replay.path, loop=cfg.replay.loop, realtime=cfg.replay.realtime)
    from thermoteach_app.core.sensors.real import RealSensorHead

    real = cfg.realsense_thermal
    assert real is not None
    if real.calibration is None:
        from thermoteach_app.core.sensors.real import DeviceError

        raise DeviceError(
            "[sensor.realsense-thermal] has no calibration file: the fusion needs the thermal camera's "
            'pose; run the guided calibration (Calibrate > Guided calibration) and set calibration = "FILE"'
        )
    depth_colour, thermal = _real_cameras(real, False, realsense_module, harvester_factory, capture_factory)
    head = RealSensorHead(
        depth_colour, thermal, real.calibration, max_skew_s=real.max_skew_s, timeout_s=real.timeout_s
    )
    head.connect()
    return head


def _real_cameras(
    real: RealSenseThermalConfig,
    infrared: bool,
    realsense_module: Any,
    harvester_factory: Callable[[], Any] | None,
    capture_factory: Callable[[int | str, int], Any] | None,
) -> tuple[Any, Any]:
    """The RealSense and the thermal camera of ``[sensor.realsense-thermal]`` (not connected)."""
    from thermoteach_app.core.sensors.real import (
        GigEThermalCamera,
        RealSenseCamera,
        ThermalCamera,
        UvcThermalCamera,
    )

    th = real.thermal
    thermal: ThermalCamera
    if th.source == "gige":
        assert th.cti is not None
        nodes = None if th.nodes is None else dict(th.nodes)
        thermal = GigEThermalCamera(
            th.cti,
            serial=th.serial,
            resolution_k=th.kelvin_per_count,
            node_settings=nodes,
            harvester_factory=harvester_factory,
        )
    else:
        thermal = UvcThermalCamera(
            th.device,
            width=th.width,
            height=th.height,
            resolution_k=th.kelvin_per_count,
            capture_factory=capture_factory,
        )
    depth_colour = RealSenseCamera(
        real.serial,
        depth_size=real.depth_size,
        colour_size=real.colour_size,
        fps=real.fps,
        rs_module=realsense_module,
        infrared=infrared,
    )
    return depth_colour, thermal


def open_calibration_source(
    config: DeviceConfig | None = None,
    *,
    realsense_module: Any = None,
    harvester_factory: Callable[[], Any] | None = None,
    capture_factory: Callable[[int | str, int], Any] | None = None,
) -> Any:
    """The guided calibration's live source for the configured sensor, not yet connected.

    ``realsense-thermal``: a :class:`~thermoteach_app.core.calibration.real_source.RealCalibrationSource`
    over the same cameras as :func:`open_sensor` (the RealSense with its infrared image);
    ``simulated``: None (the wizard's simulated calibration cell stands in).

    Raises
    ------
    ValueError
        ``replay``: a recording holds no views of the board to calibrate from.
    """
    cfg = (config or DeviceConfig()).sensor
    if cfg.backend == "simulated":
        return None
    if cfg.backend == "replay":
        raise ValueError(
            'the guided calibration needs live cameras: [sensor] backend is "replay" (a recording); '
            'use "realsense-thermal", or the simulated cell'
        )
    from thermoteach_app.core.calibration.real_source import RealCalibrationSource

    real = cfg.realsense_thermal
    assert real is not None
    depth_colour, thermal = _real_cameras(real, True, realsense_module, harvester_factory, capture_factory)
    return RealCalibrationSource(depth_colour, thermal, timeout_s=real.timeout_s)


def open_robot(
    config: DeviceConfig | None = None, *, control_factory: Any = None, receive_factory: Any = None
) -> Any:
    """Build the configured arm, not connected (its ``connect()`` imports ur_rtde).

    Returns a ``SimulatedUR`` or ``URRtdeRobot`` (both :class:`~thermoteach_app.core.robot.base.Robot`),
    or for backend ``"script"`` a ``URScriptSender``, which only sends URScript programs.
    """
    cfg = (config or DeviceConfig()).robot
    if cfg.backend == "simulated":
        from thermoteach_app.core.robot.simulated import SimulatedUR

        return SimulatedUR(cfg.model)
    assert cfg.host is not None
    if cfg.backend == "ur-rtde":
        from thermoteach_app.core.robot.ur_rtde_backend import URRtdeRobot

        return URRtdeRobot(cfg.host, control_factory=control_factory, receive_factory=receive_factory)
    from thermoteach_app.core.robot.script_sender import URScriptSender

    return URScriptSender(cfg.host, cfg.port)


__all__ = [
    "DeviceConfig",
    "RealSenseThermalConfig",
    "ReplayConfig",
    "RobotConfig",
    "SensorConfig",
    "ThermalConfig",
    "load_device_config",
    "open_robot",
    "open_sensor",
    "parse_device_config",
]
