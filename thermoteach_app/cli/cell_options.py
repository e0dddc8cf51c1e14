"""Options of ``thermoteach simulate`` that configure the simulated cell: sensor placement, images, hand.

Every option is parsed here (not by argparse's ``type=``), so that a bad value is one line naming
the flag; its default is left to :class:`SimulationConfig` (the help text quotes it), and a value
the configuration refuses is reported under the flag's name too.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.motion import HAND_LEANS

_DEFAULTS = {f.name: f.default for f in fields(SimulationConfig)}


class CellOptionError(ValueError):
    """A cell option's value that cannot be used; the message starts with the flag."""


@dataclass(frozen=True)
class _Option:
    flag: str
    field: str
    parse: Callable[[str], Any]
    metavar: str
    help: str


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError("is not a number") from None


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError("is not a whole number") from None


def _numbers(count: int) -> Callable[[str], tuple[float, ...]]:
    def parse(text: str) -> tuple[float, ...]:
        parts = text.split(",")
        if len(parts) != count:
            raise ValueError(f"needs {count} comma-separated numbers")
        return tuple(_number(p) for p in parts)

    return parse


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise ValueError("must be WIDTHxHEIGHT in pixels, e.g. 640x512")
    return int(m.group(1)), int(m.group(2))


def _finger_radius(text: str) -> float:
    """The finger's width (m, what the configuration holds) from a fingertip radius in metres."""
    r = _number(text)
    if not (0.0025 < r <= 0.02):
        raise ValueError("must lie in (0.0025, 0.02] m (a fingertip radius in metres)")
    return 2.0 * r


def _hold(text: str) -> tuple[float, float]:
    parts = text.split(":")
    if len(parts) != 2:
        raise ValueError("must be AT_M:DURATION_S, e.g. 0.05:1.0")
    return _number(parts[0]), _number(parts[1])


def _lean(text: str) -> str:
    if text not in HAND_LEANS:
        raise ValueError(f"must be one of {', '.join(HAND_LEANS)}")
    return text


def _fmt(v: Any) -> str:
    if isinstance(v, tuple) and len(v) == 2 and all(isinstance(x, int) for x in v):
        return f"{v[0]}x{v[1]}"
    if isinstance(v, tuple):
        return ",".join(f"{x:g}" for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _d(field: str) -> str:
    return _fmt(_DEFAULTS[field])


OPTIONS: tuple[_Option, ...] = (
    _Option(
        "--view-angle",
        "sensor_view_angle_deg",
        _number,
        "DEG",
        "angle of the 3D sensor's view off the table's normal, 0 (straight down) to 80 degrees "
        f"(default: {_d('sensor_view_angle_deg')}, the paper's cell)",
    ),
    _Option(
        "--sensor-azimuth",
        "sensor_azimuth_deg",
        _number,
        "DEG",
        "direction from the object to the sensor head in the table plane, degrees from +x toward +y "
        f"(default: {_d('sensor_azimuth_deg')}: in front of the object, behind the robot)",
    ),
    _Option(
        "--sensor-distance",
        "sensor_distance_m",
        _number,
        "M",
        f"distance from the 3D sensor to the object's centre, 0.4 to 2.5 m (default: {_d('sensor_distance_m')})",
    ),
    _Option(
        "--rgb-offset",
        "rgb_offset_sensor_m",
        _numbers(3),
        "X,Y,Z",
        f"RGB camera position on the bar in the 3D sensor's frame, m (default: {_d('rgb_offset_sensor_m')})",
    ),
    _Option(
        "--thermal-offset",
        "thermal_offset_sensor_m",
        _numbers(3),
        "X,Y,Z",
        "thermal camera position on the bar in the 3D sensor's frame, m; a leading minus needs the "
        f"= form, --thermal-offset=-0.1,0,0 (default: {_d('thermal_offset_sensor_m')})",
    ),
    _Option(
        "--depth-size",
        "depth_size",
        _size,
        "WxH",
        f"native size of the 3D sensor's image, before --resolution-scale (default: {_d('depth_size')})",
    ),
    _Option(
        "--rgb-size",
        "rgb_size",
        _size,
        "WxH",
        f"native size of the RGB image, before --resolution-scale (default: {_d('rgb_size')})",
    ),
    _Option(
        "--thermal-size",
        "thermal_size",
        _size,
        "WxH",
        f"size of the thermal image, same 24 degree lens (default: {_d('thermal_size')}, FLIR A35)",
    ),
    _Option(
        "--hand-lean",
        "hand_lean",
        _lean,
        "|".join(HAND_LEANS),
        "where the wrist lies: fixed (at the table azimuth -30 degrees), along (behind the finger: "
        "pulled), against (ahead: pushed), left or right of the direction of travel "
        f"(default: {_d('hand_lean')})",
    ),
    _Option(
        "--hand-turn-rate",
        "hand_turn_rate_deg_s",
        _number,
        "DEG_PER_S",
        f"fastest turn of a relative lean at a corner (default: {_d('hand_turn_rate_deg_s')})",
    ),
    _Option(
        "--finger-radius",
        "finger_width_m",
        _finger_radius,
        "M",
        f"fingertip radius in metres, e.g. 0.006 to 0.011 (default: {_DEFAULTS['finger_width_m'] / 2:g})",
    ),
    _Option(
        "--contact-radius",
        "contact_radius_m",
        _number,
        "M",
        "radius of the contact patch at nominal pressure, smaller than the fingertip "
        f"(default: {_d('contact_radius_m')})",
    ),
    _Option(
        "--pressure",
        "pressure",
        _number,
        "F",
        "mean finger pressure, normalized: 1 nominal, 0.5 light, 1.5 firm; 0.3 to 2 "
        f"(default: {_d('pressure')})",
    ),
    _Option(
        "--palm-scale",
        "palm_scale",
        _number,
        "F",
        f"factor on the palm's size, 0.5 to 2 (default: {_d('palm_scale')})",
    ),
    _Option(
        "--skin-rgb",
        "skin_rgb",
        _numbers(3),
        "R,G,B",
        f"skin colour, 0 to 1 per channel (default: {_d('skin_rgb')})",
    ),
    _Option(
        "--object-rgb",
        "object_rgb",
        _numbers(3),
        "R,G,B",
        "colour of the work object, 0 to 1 per channel (default: the material's)",
    ),
    _Option(
        "--depth-edge-holes",
        "depth_edge_holes_px",
        _integer,
        "PX",
        "pixels without depth on each side of the hand's silhouette where the depth jumps, as a "
        f"stereo matcher loses them, 0 to 10 (default: {_d('depth_edge_holes_px')})",
    ),
)

#: Options of the stroke's timeline; --pause and --lift may be given several times.
TIMELINE_OPTIONS: tuple[_Option, ...] = (
    _Option(
        "--pause",
        "pauses",
        _hold,
        "AT_M:DURATION_S",
        "the finger rests on the surface at this arc length for this long, pressure kept; repeatable "
        "(default: none)",
    ),
    _Option(
        "--lift",
        "lifts",
        _hold,
        "AT_M:DURATION_S",
        "the finger lifts off at this arc length for this long (--lift-height) and touches down "
        "again at the same point; repeatable (default: none)",
    ),
    _Option(
        "--lift-height",
        "lift_height_m",
        _number,
        "M",
        f"fingertip height above the surface during a --lift (default: {_d('lift_height_m')})",
    ),
    _Option(
        "--rest-end",
        "rest_end_s",
        _number,
        "S",
        f"the finger rests at the stroke's end this long before the lift-off (default: {_d('rest_end_s')})",
    ),
)
_REPEATABLE = {"pauses", "lifts"}

#: Per-stream capture rates (sample and hold on the frame clock of --fps/--frame-rate).
RATE_OPTIONS: tuple[_Option, ...] = tuple(
    _Option(
        f"--{stream}-rate",
        f"{stream}_rate_hz",
        _number,
        "HZ",
        f"capture rate of the {label}; each frame carries its latest image with that image's own "
        "timestamp (default: the frame rate, all streams captured together)"
        + ("; not below the frame rate" if stream == "thermal" else ""),
    )
    for stream, label in (("depth", "3D sensor"), ("rgb", "RGB camera"), ("thermal", "thermal camera"))
)

#: The flag of each configuration field set by an option here.
FLAG_OF_FIELD = {o.field: o.flag for o in (*OPTIONS, *TIMELINE_OPTIONS, *RATE_OPTIONS)} | {
    "soft_fingertip": "--soft-fingertip",
    "render_whole_forearm": "--whole-forearm",
}


def _dest(flag: str) -> str:
    return "cell_" + flag.lstrip("-").replace("-", "_")


def add_cell_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the cell's options (each defaults to :class:`SimulationConfig`'s value)."""
    rig = parser.add_argument_group("sensor head and images")
    hand = parser.add_argument_group("hand")
    for o in RATE_OPTIONS:
        rig.add_argument(o.flag, dest=_dest(o.flag), default=None, metavar=o.metavar, help=o.help)
    timeline = parser.add_argument_group("stroke timeline")
    for o in TIMELINE_OPTIONS:
        repeat = o.field in _REPEATABLE
        timeline.add_argument(
            o.flag,
            dest=_dest(o.flag),
            default=None,
            action="append" if repeat else "store",
            metavar=o.metavar,
            help=o.help,
        )
    for o in OPTIONS:
        group = rig if o.field in _RIG_FIELDS else hand
        group.add_argument(o.flag, dest=_dest(o.flag), default=None, metavar=o.metavar, help=o.help)
    tip = hand.add_mutually_exclusive_group()
    tip.add_argument(
        "--soft-fingertip",
        dest="cell_soft_fingertip",
        action="store_true",
        default=None,
        help="the fingertip flattens on the surface under pressure (a flat patch of the contact radius)",
    )
    tip.add_argument(
        "--rigid-fingertip",
        dest="cell_soft_fingertip",
        action="store_false",
        help="a rigid fingertip sphere pressed into the surface (default)",
    )
    rig.add_argument(
        "--whole-forearm",
        dest="cell_render_whole_forearm",
        action="store_true",
        default=None,
        help="render all of the forearm (the default renderer misses its middle where it is seen "
        "from the side; off by default so that recordings stay as before)",
    )


_RIG_FIELDS = {
    "sensor_view_angle_deg",
    "sensor_azimuth_deg",
    "sensor_distance_m",
    "rgb_offset_sensor_m",
    "thermal_offset_sensor_m",
    "depth_size",
    "rgb_size",
    "thermal_size",
    "depth_edge_holes_px",
}


def cell_config_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`SimulationConfig` fields the given options set (options left out are absent).

    Raises
    ------
    CellOptionError
        An option's text cannot be parsed; the message starts with the flag.
    """
    kw: dict[str, Any] = {}
    for o in (*OPTIONS, *TIMELINE_OPTIONS, *RATE_OPTIONS):
        given = getattr(args, _dest(o.flag), None)
        if given is None:
            continue
        texts = given if o.field in _REPEATABLE else [given]
        values = []
        for text in texts:
            try:
                values.append(o.parse(str(text)))
            except ValueError as exc:
                raise CellOptionError(f"{o.flag} {text}: {exc}") from None
        kw[o.field] = tuple(values) if o.field in _REPEATABLE else values[0]
    for name in ("soft_fingertip", "render_whole_forearm"):
        v = getattr(args, "cell_" + name, None)
        if v is not None:
            kw[name] = bool(v)
    return kw


_CONFIG_ERROR = re.compile(r"SimulationConfig\.(\w+)=(.*?): (.*)", re.DOTALL)


def build_config(args: argparse.Namespace, **base: Any) -> SimulationConfig:
    """The configuration of ``base`` fields and the cell options; a refused cell option names its flag.

    Raises
    ------
    ValueError
        A bad value (a :class:`CellOptionError`, starting with the flag, for the options here).
    """
    kw = cell_config_kwargs(args)
    try:
        return SimulationConfig(**base, **kw)
    except ValueError as exc:
        m = _CONFIG_ERROR.match(str(exc))
        if m is None:
            raise
        name, problem = m.group(1), m.group(3)
        if name == "contact_radius_m" and name not in kw and "finger_width_m" in kw:
            given = getattr(args, _dest("--finger-radius"))
            raise CellOptionError(
                f"--finger-radius {given}: the fingertip must be larger than the contact patch "
                f"(radius {_DEFAULTS['contact_radius_m']:g} m; see --contact-radius)"
            ) from None
        if name not in kw:
            raise
        flag = FLAG_OF_FIELD[name]
        given = getattr(args, _dest(flag), None)
        if isinstance(given, list):
            given = " ".join(f"{flag} {g}" for g in given)[len(flag) + 1 :]
        shown = f" {given}" if isinstance(given, str) else ""
        raise CellOptionError(f"{flag}{shown}: {problem}") from None
