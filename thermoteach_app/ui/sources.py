"""Where the app's frames come from: the simulated teaching cell (default), a recording or a device configuration.

Qt-free. Each opener returns a :class:`SourceSpec`: the open sensor, its one-line
description for the status bar and a ``reopen`` callable for Restart. The sensor modules are
imported inside the functions, so starting the app does not load the simulator when it
replays a recording, and an import problem becomes a message in a dialog.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from thermoteach_app.core.sensors.base import Sensor
from thermoteach_app.errors import InputFileError, ThermoTeachError

#: Kinds of source, as the status strip names them.
SIMULATED, RECORDING, DEVICES = "simulated cell", "recording", "real devices"
#: Strokes the simulated finger can perform on Record.
STROKE_PRESETS = ("line", "arc", "zigzag", "spiral")
#: The simulator's stroke for a path drawn over the RGB image (``SimulationConfig.stroke``).
DRAWN_STROKE = "polyline"


@dataclass(frozen=True)
class SourceSpec:
    """An opened source: ``sensor``, its status-bar ``description`` and ``reopen`` (fresh sensor from the start).

    ``kind`` is :data:`SIMULATED`, :data:`RECORDING` or :data:`DEVICES`; ``simulation`` the
    simulated cell's ``SimulationConfig`` (None for other kinds), from which Record makes a
    take; ``calibration`` the calibration file the source uses, if any; ``device_config`` the
    device configuration it came from, if any.
    """

    sensor: Sensor
    description: str
    reopen: Callable[[], Sensor] = field(repr=False)
    kind: str = SIMULATED
    simulation: Any = field(default=None, repr=False)
    calibration: Path | None = None
    device_config: Any = field(default=None, repr=False)


def _import_attr(module: str, name: str, what: str) -> Any:
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ThermoTeachError(
            f"{what} is not available in this installation ({module}.{name}: {exc})"
        ) from exc


#: Resolution factor of the simulated 3D sensor and RGB camera in the live view. Half size
#: (640 x 512) renders in about 0.1 s a frame on one core, so the simulator keeps up with its
#: 10 Hz; full size costs about 0.6 s a frame. The thermal camera is always native (320 x 256).
LIVE_VIEW_SCALE = 0.5


def simulated_cell_options(
    object_name: str | None = None,
    stroke: str | None = None,
    fps: float | None = None,
    scale: float = LIVE_VIEW_SCALE,
) -> dict[str, Any]:
    """Keyword arguments for ``SimulationConfig`` from the command-line options (only those given)."""
    options: dict[str, Any] = {"depth_scale": scale, "rgb_scale": scale}
    if object_name is not None:
        options["object"] = object_name
    if stroke is not None:
        options["stroke"] = stroke
    if fps is not None:
        options["frame_rate_hz"] = fps
    return options


def open_simulated_cell(
    object_name: str | None = None,
    stroke: str | None = None,
    fps: float | None = None,
    scale: float = LIVE_VIEW_SCALE,
) -> SourceSpec:
    """The simulated teaching cell, looping its stroke forever (the live view never runs dry).

    Parameters
    ----------
    object_name, stroke:
        ``SimulationConfig.object`` / ``.stroke``; None keeps the simulator's default.
    fps:
        Simulated frame rate (Hz); None keeps the simulator's default.
    scale:
        Resolution factor of the 3D sensor and the RGB camera.

    Raises
    ------
    ThermoTeachError
        If the simulator is not installed, or an option is not valid for it.
    """
    config_cls = _import_attr(
        "thermoteach_app.core.sensors.simulated.config", "SimulationConfig", "the simulated cell"
    )
    cell_cls = _import_attr(
        "thermoteach_app.core.sensors.simulated.cell", "SimulatedCell", "the simulated cell"
    )
    options = simulated_cell_options(object_name, stroke, fps, scale)
    try:
        config = config_cls(**options)
    except (TypeError, ValueError) as exc:
        raise ThermoTeachError(f"simulated cell: {exc}") from exc

    def reopen() -> Sensor:
        return cell_cls(config, looping=True)

    description = (
        f"simulated cell: {config.object}, {config.stroke} stroke, {config.frame_rate_hz:g} Hz (looping)"
    )
    return SourceSpec(reopen(), description, reopen, SIMULATED, config)


def open_simulated_take(
    base: Any, stroke: str, speed_m_s: float, polyline_object_m: Any = None, pressure: float = 1.0
) -> SourceSpec:
    """One take of the simulated finger: ``base`` (a ``SimulationConfig``) with ``stroke``, speed and pressure, played once.

    The cell renders hover, approach, the stroke, lift-off and a short tail, then ends, so
    that Record captures exactly one stroke. For ``stroke="polyline"`` (a drawn stroke, see
    :func:`map_drawing`) ``polyline_object_m`` holds its (x, y) points in metres in the object frame.
    ``pressure``: the finger's mean pressure, normalized (1 nominal; the simulator's ``pressure``).

    Raises
    ------
    ThermoTeachError
        If the stroke, polyline or speed is not valid for the simulator.
    """
    cell_cls = _import_attr(
        "thermoteach_app.core.sensors.simulated.cell", "SimulatedCell", "the simulated cell"
    )
    from dataclasses import replace

    changes: dict[str, Any] = {"stroke": stroke, "speed_m_s": float(speed_m_s), "pressure": float(pressure)}
    if stroke == DRAWN_STROKE:
        if polyline_object_m is None:
            raise ThermoTeachError("simulated take: no drawn stroke (draw one on the RGB image first)")
        changes["polyline_object_m"] = polyline_object_m
    try:
        config = replace(base, **changes)
    except (TypeError, ValueError) as exc:
        raise ThermoTeachError(f"simulated take: {exc}") from exc

    def reopen() -> Sensor:
        return cell_cls(config, looping=False)

    try:
        sensor = reopen()
    except ValueError as exc:  # a polyline that leaves the object: its message names the point
        raise ThermoTeachError(f"simulated take: {exc}") from exc
    name = "drawn" if stroke == DRAWN_STROKE else stroke
    description = (
        f"simulated cell: {config.object}, {name} stroke at {1e3 * config.speed_m_s:.0f} mm/s (take)"
    )
    return SourceSpec(sensor, description, reopen, SIMULATED, config)


def map_drawing(base: Any, pixels_rgb: Any, image_size: tuple[int, int]) -> Any:
    """A stroke drawn on the simulated cell's RGB image, mapped onto its work object.

    ``base`` is the cell's ``SimulationConfig``, ``pixels_rgb`` the (N, 2) drawn (column, row)
    pixels of an image of ``image_size`` (width, height). Returns the core ``DrawnStroke``
    (``polyline_object_m`` for :func:`open_simulated_take`, ``pixels_rgb`` for the overlay).
    A ray cast of the drawn pixels: milliseconds, fine on the GUI thread.

    Raises
    ------
    ThermoTeachError
        The drawing is too short, leaves the object or has too few points (the message says
        which), or the simulator is not installed.
    """
    mapper = _import_attr(
        "thermoteach_app.core.sensors.simulated.drawn", "drawn_stroke_for_config", "drawing a stroke"
    )
    return mapper(pixels_rgb, base, image_size)


def drawing_key(base: Any) -> Any:
    """What a drawing on the simulated cell ``base`` depends on (its object and RGB camera).

    A drawing stays valid while the key stays the same.
    """
    key = _import_attr("thermoteach_app.core.sensors.simulated.drawn", "drawing_key", "drawing a stroke")
    return key(base)


def open_recording(path: str | Path, loop: bool = True) -> SourceSpec:
    """Replay of the recording folder ``path`` (looping by default, for the live view).

    Raises
    ------
    ThermoTeachError
        ``InputFileError`` naming the file when the folder is missing or not a valid
        recording; a plain ``ThermoTeachError`` if replay is not installed.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise InputFileError(folder, "not a folder (a recording is a folder with metadata.json)")
    replay_cls = _find_replay_sensor()

    def reopen() -> Sensor:
        return replay_cls(folder, loop=loop)

    return SourceSpec(reopen(), f"recording {folder}", reopen, RECORDING)


def _find_replay_sensor() -> Any:
    for module in ("thermoteach_app.core.recording", "thermoteach_app.core.recording.replay"):
        try:
            return importlib.import_module(module).ReplaySensor
        except (ImportError, AttributeError):
            continue
    raise ThermoTeachError("recording replay is not available in this installation (no ReplaySensor)")


def open_device_config(path: str | Path) -> SourceSpec:
    """The sensor of a device configuration file (``docs/devices.md``); a simulated cell loops.

    Raises
    ------
    ThermoTeachError
        ``InputFileError`` naming the file and key of a bad configuration; a device or SDK
        problem of a real backend (message says what to install or check).
    """
    load = _import_attr("thermoteach_app.core.devices", "load_device_config", "device configuration")
    open_sensor = _import_attr("thermoteach_app.core.devices", "open_sensor", "device configuration")
    config = load(path)

    def reopen() -> Sensor:
        return open_sensor(config, looping=True)

    backend = config.sensor.backend
    kind = {"simulated": SIMULATED, "replay": RECORDING}.get(backend, DEVICES)
    real = config.sensor.realsense_thermal
    return SourceSpec(
        reopen(),
        f"{backend} sensor from {Path(path)}",
        reopen,
        kind,
        config.sensor.simulated if backend == "simulated" else None,
        None if real is None or real.calibration is None else Path(real.calibration),
        config,
    )
