"""Configuration of the simulated teaching cell: one frozen object, validated on creation."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from thermoteach_app.core.sensors.simulated.materials import MATERIALS
from thermoteach_app.core.sensors.simulated.motion import HAND_LEANS

OBJECTS = ("plate", "cylinder", "freeform")
STROKES = ("line", "arc", "zigzag", "spiral", "polyline")
MESH_SUFFIXES = (".stl", ".ply", ".obj", ".off")
#: The paper's cell: the 3D sensor 0.8 m in front of and 0.6 m above the object's centre, 1 m
#: away, its axis 53.13 degrees off the table's normal (rig.CellLayout's historical eye).
DEFAULT_VIEW_ANGLE_DEG = math.degrees(math.atan2(0.8, 0.6))
#: Largest supported view angle off the table's normal, degrees. Beyond the 3D sensor's grazing
#: limit (78 by default) a flat plate has no depth at all.
MAX_VIEW_ANGLE_DEG = 80.0

#: Fields held as tuples of floats and as (width, height) pixel sizes.
FLOAT_TUPLES = (
    "skin_rgb",
    "object_rgb",
    "stream_offsets_s",
    "rgb_offset_sensor_m",
    "thermal_offset_sensor_m",
)
SIZE_FIELDS = ("depth_size", "rgb_size", "thermal_size")
HOLD_FIELDS = ("pauses", "lifts")


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that defines one simulated stroke and how the cell's sensors record it.

    Attributes
    ----------
    object:
        ``"plate"`` (0.3 x 0.2 x 0.01 m flat plate), ``"cylinder"`` (a 0.3 m long segment of a
        0.15 m radius cylinder, crown 48 mm high), ``"freeform"`` (smooth bumps and a dip) or the
        path of an STL/PLY/OBJ/OFF mesh in metres (see ``mesh_scale``).
    mesh_scale:
        Factor applied to a loaded mesh's coordinates (0.001 for a mesh in millimetres).
    stroke:
        Path shape in the object's xy plane: ``"line"`` (along x), ``"arc"`` (120 degrees),
        ``"zigzag"`` (four legs), ``"spiral"`` (outward, 20 mm pitch: 1.25 turns for 0.15 m) or
        ``"polyline"``.
    polyline_object_m:
        For ``stroke="polyline"``: at least two (x, y) points in metres in the object frame
        (table frame, origin under the object's centre); the path length is the polyline's.
    length_m:
        Path length of the generated shapes; 0.15 m is the paper's straight stroke.
    speed_m_s:
        Fingertip speed along the surface; 30 mm/s is a calm teaching stroke (notes: 20 to 50).
    material:
        ``"abs"``, ``"pla"``, ``"wood"`` or ``"aluminium"`` (numbers in materials.py).
    ambient_c, object_c, skin_c:
        Room (and reflected) temperature, initial object temperature and finger skin
        temperature in degrees Celsius. 22 / 22 / 33 C give the notes' 29.5 C contact on ABS.
    seconds:
        Duration of the recording; None = hover, approach, stroke, lift-off and ``tail_s``.
    frame_rate_hz:
        Frames per second of the frame clock (the FLIR A35 allows up to 60); with no per-stream
        rate, every stream is captured on it (a hardware-triggered rig).
    depth_rate_hz, rgb_rate_hz, thermal_rate_hz:
        Capture rate of each stream in Hz (up to 120), or None (default: on the frame clock).
        An asynchronous rig is modelled by sample and hold: each frame carries each stream's
        latest image with that image's own capture time in ``Frame.timestamps`` (see
        ``SimulatedCell.capture``). The thermal rate may not be below the frame rate, so that
        ``Frame.time_s`` (the thermal time, the estimator's clock) strictly increases.
    seed:
        Seed of every random choice (pressure profile, noise); equal seeds give equal frames.
    finger_width_m:
        Diameter of the index finger (16 mm is an adult's; 12 to 22 mm for fingertip radii of 6 to
        11 mm). The whole hand is built around it (curled fingers and thumb scale with it).
    soft_fingertip:
        False (default): a rigid tip sphere pressed into the surface by the Hertz indentation
        a^2 / 2r (as before). True: the tip flattens under pressure, the part of its sphere below
        the surface becomes a flat disc on it of exactly the contact radius a, and no hand point
        lies below the surface.
    render_whole_forearm:
        False (default) keeps the historical renderer, whose per-frame image boxes bound the
        hand's vertices only: the forearm cylinder has vertices at its two ends, so its middle
        is not cast where it is seen from the side (at the default view about 20 % of the hand's
        depth pixels and most of the forearm in the thermal image are missing). True adds points
        along the hand's long edges to the boxes, so every pixel the hand covers is cast (the
        same pixels as casting the whole image); it changes the default frames, so it stays
        opt-in until the estimator's figures are re-measured with it.
    palm_scale:
        Factor on the palm's length (95 mm), width (85 mm) and thickness (30 mm); the curled
        fingers spread with the width and the wrist moves with the length (0.5 to 2).
    skin_rgb:
        Skin tone (0..1 per channel) of the RGB rendering.
    object_rgb:
        Colour of the object; None takes the material's.
    pressure:
        Mean finger pressure, normalized: 1 nominal, 0.5 a light touch, 1.5 a firm one (0.3 to
        2). It multiplies the pressure profile along the stroke: the contact patch's radius
        grows as pressure^(1/3) (Hertz contact), and so do the trace's width and the dwell; the
        trace's excess follows the contact quality (a light touch leaves a fainter trace).
    pressure_variation:
        Relative amplitude (0..1) of the non-uniform finger pressure along the stroke; 0.3 gives
        the paper's case of spots hotter than newer ones.
    contact_radius_m:
        Radius of the contact patch at nominal pressure (8 to 12 mm patch of a 16 mm finger).
        It scales as pressure^(1/3) (Hertz contact) and sets the dwell 2 a / v.
    trace_sigma0_m:
        Lateral standard deviation of a fresh trace at nominal pressure (notes: 3 to 5 mm; the
        upper end for a 16 mm finger); scales as pressure^(1/3).
    surface_loss_w_m2k:
        Loss of the warm spot to the room after lift-off, W/(m^2 K). A spot a few kelvin warm
        and a centimetre wide loses little by convection; 3 W/(m^2 K) reproduces the notes'
        decay values (3.7, 2.1, 0.94, 0.51 K at 0.5, 2, 10, 30 s on ABS) together with lateral
        diffusion. 0 means insulated.
    wall_thickness_m:
        Wall thickness for the depth conduction (the plate's 10 mm); the back is insulated.
    hover_s, approach_s, lift_s, tail_s:
        Hover before the approach, the descent onto the start point, the lift-off after the
        end point, and frames after lift-off (the estimator still sees the last trace).
    hover_height_m:
        Fingertip height above the surface while hovering.
    pauses:
        (arc length m, duration s) pairs: the finger rests on the surface at that arc length of
        the path for that long, pressure kept (the resting spot gets a longer dwell: hotter).
    lifts:
        (arc length m, duration s) pairs: the finger lifts off at that arc length to
        ``lift_height_m``, stays up, and touches down again at the same point to go on (no
        contact, no heat and no contact truth in between). Rising and falling each take
        ``min(lift_s, duration / 3)``.
    lift_height_m:
        Fingertip height above the surface during a lift (20 mm: clearly off the surface).
    rest_end_s:
        How long the finger rests at the path's end before the lift-off.
    finger_pitch_deg:
        Angle between the index finger and the surface (45 degrees: a pointing finger).
    hand_azimuth_deg:
        Direction from the fingertip to the wrist in the table plane, degrees from +x toward +y,
        for ``hand_lean="fixed"``. -30: the operator stands to the right of the object, slightly
        toward the sensors, so the hand occludes the contact area from the sensors.
    hand_lean:
        Where the wrist lies relative to the stroke: ``"fixed"`` (default: ``hand_azimuth_deg``
        whatever the stroke does), ``"along"`` (behind the finger: the finger is pulled),
        ``"against"`` (ahead of it: pushed), ``"left"`` / ``"right"`` (across the direction of
        travel, seen from above). The relative leans follow the stroke's tangent through a rate
        limiter (see ``motion.py``).
    hand_turn_rate_deg_s:
        Fastest turn of a relative lean, degrees per second (90: a calm hand catches up with a
        zigzag's 106 degree corner within 1.2 s instead of flipping round).
    sensor_view_angle_deg:
        Angle between the 3D sensor's (reversed) optical axis and the table's normal, degrees:
        0 looks straight down onto the work, up to 80. Default 53.13: the paper's cell (0.8 m in
        front of and 0.6 m above the object).
    sensor_azimuth_deg:
        Direction from the object's centre to the 3D sensor in the table plane, degrees from +x
        toward +y; -90 (default) puts it in front of the object behind the robot base.
    sensor_distance_m:
        Distance from the 3D sensor's optical centre to the object's centre (0.4 to 2.5 m;
        the paper's 1 m). The sensor always looks at the object's centre, 2 cm above the table;
        the robot base stays where it is whatever the sensor's placement.
    rgb_offset_sensor_m, thermal_offset_sensor_m:
        Positions of the RGB and thermal cameras on the sensor bar, in the 3D sensor's frame
        (x right, y down, z forward), metres; each camera is turned to look at the object.
        Default: 10 cm right and left of the 3D sensor, as on the paper's head.
    depth_size, rgb_size, thermal_size:
        Native image sizes (width, height) in pixels of the 3D sensor (1280 x 1024), the RGB
        camera (1280 x 1024) and the thermal camera (FLIR A35: 320 x 256; 640 x 512 for a
        VGA-class camera). The fields of view stay (40, 42 and 24 degrees horizontally, square
        pixels), so a larger size means finer pixels; ``thermal_psf_px`` stays in pixels.
    depth_scale, rgb_scale:
        Resolution factors on ``depth_size`` and ``rgb_size`` (same field of view) for fast
        tests and previews; the thermal camera keeps ``thermal_size``.
    depth_noise_m:
        Depth noise standard deviation at 1 m for a surface facing the sensor (GOBO class:
        0.1 to 0.2 mm); grows with z^2 and with the incidence angle.
    depth_dropout:
        Fraction of random missing depth pixels (matching failures of the stereo matcher).
    grazing_limit_deg:
        Incidence angle beyond which the 3D sensor reconstructs nothing.
    depth_edge_holes_px:
        Width in pixels of the band without depth on each side of the hand's silhouette where the
        depth jumps (a stereo matcher loses 1 to 3 px at depth discontinuities). 0 (default): no
        such holes (as before).
    stereo_baseline_m:
        Offset along the sensor's x axis of its second camera/projector; surface the second
        view cannot see has no depth (the shadow beside the finger).
    rgb_noise_dn:
        Read noise of the colour camera in 8-bit counts (shot noise is added on top).
    thermal_netd_k:
        Temporal noise of the thermal camera (FLIR A35: below 50 mK).
    thermal_psf_px:
        Standard deviation of the thermal optics' Gaussian point spread, pixels.
    thermal_count_k:
        Quantization step (FLIR TemperatureLinear 0.04 K per count, 14 bit).
    stream_offsets_s:
        Capture time offsets of the depth, RGB and thermal streams from the frame clock; each
        stream is rendered at its own time. Zero: a hardware-triggered rig.
    """

    object: str = "plate"
    mesh_scale: float = 1.0
    stroke: str = "line"
    polyline_object_m: tuple[tuple[float, float], ...] | None = None
    length_m: float = 0.15
    speed_m_s: float = 0.03
    material: str = "abs"
    ambient_c: float = 22.0
    object_c: float = 22.0
    skin_c: float = 33.0
    seconds: float | None = None
    frame_rate_hz: float = 10.0
    seed: int = 0
    finger_width_m: float = 0.016
    skin_rgb: tuple[float, float, float] = (0.87, 0.67, 0.55)
    object_rgb: tuple[float, float, float] | None = None
    pressure: float = 1.0
    pressure_variation: float = 0.3
    contact_radius_m: float = 0.005
    trace_sigma0_m: float = 0.005
    surface_loss_w_m2k: float = 3.0
    wall_thickness_m: float = 0.01
    hover_s: float = 0.5
    approach_s: float = 0.6
    lift_s: float = 0.6
    tail_s: float = 2.0
    hover_height_m: float = 0.04
    finger_pitch_deg: float = 45.0
    hand_azimuth_deg: float = -30.0
    depth_scale: float = 1.0
    rgb_scale: float = 1.0
    depth_noise_m: float = 0.00015
    depth_dropout: float = 0.003
    grazing_limit_deg: float = 78.0
    stereo_baseline_m: float = 0.15
    rgb_noise_dn: float = 2.0
    thermal_netd_k: float = 0.05
    thermal_psf_px: float = 1.0
    thermal_count_k: float = 0.04
    stream_offsets_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sensor_view_angle_deg: float = DEFAULT_VIEW_ANGLE_DEG
    sensor_azimuth_deg: float = -90.0
    sensor_distance_m: float = 1.0
    rgb_offset_sensor_m: tuple[float, float, float] = (0.10, 0.0, 0.0)
    thermal_offset_sensor_m: tuple[float, float, float] = (-0.10, 0.0, 0.0)
    depth_size: tuple[int, int] = (1280, 1024)
    rgb_size: tuple[int, int] = (1280, 1024)
    thermal_size: tuple[int, int] = (320, 256)
    hand_lean: str = "fixed"
    hand_turn_rate_deg_s: float = 90.0
    soft_fingertip: bool = False
    palm_scale: float = 1.0
    depth_edge_holes_px: int = 0
    render_whole_forearm: bool = False
    pauses: tuple[tuple[float, float], ...] = ()
    lifts: tuple[tuple[float, float], ...] = ()
    lift_height_m: float = 0.02
    rest_end_s: float = 0.0
    depth_rate_hz: float | None = None
    rgb_rate_hz: float | None = None
    thermal_rate_hz: float | None = None

    def __post_init__(self) -> None:
        if self.polyline_object_m is not None:
            try:
                pts = tuple((float(p[0]), float(p[1])) for p in self.polyline_object_m)
            except (TypeError, IndexError, ValueError) as exc:
                raise ValueError(
                    "SimulationConfig.polyline_object_m must be a sequence of (x, y) points in metres"
                ) from exc
            object.__setattr__(self, "polyline_object_m", pts)
        for name in HOLD_FIELDS:
            try:
                holds = tuple((float(p[0]), float(p[1])) for p in getattr(self, name))
                ok = all(len(p) == 2 for p in getattr(self, name))
            except (TypeError, IndexError, ValueError):
                ok = False
            if not ok:
                self._fail(name, "must be a sequence of (arc length m, duration s) pairs")
            object.__setattr__(self, name, holds)
        for name in FLOAT_TUPLES:
            v = getattr(self, name)
            if v is not None:
                try:
                    object.__setattr__(self, name, tuple(float(x) for x in v))
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"SimulationConfig.{name}={v!r}: must be a sequence of numbers") from exc
        for name in SIZE_FIELDS:
            v = getattr(self, name)
            try:
                size = tuple(v)
                ok = len(size) == 2 and all(
                    isinstance(x, int | np.integer) and not isinstance(x, bool) for x in size
                )
            except TypeError:
                ok = False
            if not ok:
                self._fail(name, "must be (width, height) in whole pixels")
            object.__setattr__(self, name, (int(size[0]), int(size[1])))
        self._validate()

    def _fail(self, name: str, problem: str) -> None:
        raise ValueError(f"SimulationConfig.{name}={getattr(self, name)!r}: {problem}")

    def _validate(self) -> None:  # noqa: C901 - a flat list of checks reads best
        if self.object not in OBJECTS:
            p = Path(self.object)
            if p.suffix.lower() not in MESH_SUFFIXES:
                self._fail("object", f"must be one of {OBJECTS} or a mesh file ({', '.join(MESH_SUFFIXES)})")
            if not p.is_file():
                self._fail("object", "mesh file does not exist")
        if self.stroke not in STROKES:
            self._fail("stroke", f"must be one of {STROKES}")
        if self.stroke == "polyline":
            if self.polyline_object_m is None or len(self.polyline_object_m) < 2:
                self._fail("polyline_object_m", "stroke='polyline' needs at least two (x, y) points")
            assert self.polyline_object_m is not None
            if not all(math.isfinite(c) for p in self.polyline_object_m for c in p):
                self._fail("polyline_object_m", "points must be finite")
        if self.material.lower() not in MATERIALS:
            self._fail("material", f"must be one of {sorted(MATERIALS)}")
        positive = {
            "mesh_scale": (0.0, 1e3),
            "length_m": (0.005, 2.0),
            "speed_m_s": (0.001, 1.0),
            "frame_rate_hz": (0.1, 60.0),
            "finger_width_m": (0.005, 0.04),
            "contact_radius_m": (0.0005, 0.02),
            "trace_sigma0_m": (0.0005, 0.03),
            "wall_thickness_m": (0.0005, 0.5),
            "hover_height_m": (0.005, 0.3),
            "depth_scale": (0.05, 2.0),
            "rgb_scale": (0.05, 2.0),
            "thermal_count_k": (1e-4, 1.0),
        }
        for name, (lo, hi) in positive.items():
            v = float(getattr(self, name))
            if not (math.isfinite(v) and lo < v <= hi):
                self._fail(name, f"must lie in ({lo}, {hi}]")
        non_negative = (
            "surface_loss_w_m2k",
            "hover_s",
            "approach_s",
            "lift_s",
            "tail_s",
            "depth_noise_m",
            "rgb_noise_dn",
            "thermal_netd_k",
            "thermal_psf_px",
        )
        for name in non_negative:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                self._fail(name, "must be a finite number >= 0")
        for name in ("ambient_c", "object_c", "skin_c"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and -40.0 <= v <= 80.0):
                self._fail(name, "must be a temperature in degrees Celsius between -40 and 80")
        if self.contact_radius_m >= self.finger_width_m / 2:
            self._fail(
                "contact_radius_m", f"must be smaller than the finger radius {self.finger_width_m / 2}"
            )
        if not (math.isfinite(float(self.pressure)) and 0.3 <= float(self.pressure) <= 2.0):
            self._fail("pressure", "must be a normalized pressure between 0.3 and 2 (1 = nominal)")
        for name in ("pressure_variation", "depth_dropout"):
            v = float(getattr(self, name))
            if not (0.0 <= v <= 1.0):
                self._fail(name, "must lie in [0, 1]")
        if not (0.0 < self.grazing_limit_deg < 90.0):
            self._fail("grazing_limit_deg", "must lie in (0, 90) degrees")
        if not (15.0 <= self.finger_pitch_deg <= 80.0):
            self._fail("finger_pitch_deg", "must lie in [15, 80] degrees")
        if not math.isfinite(self.hand_azimuth_deg):
            self._fail("hand_azimuth_deg", "must be finite")
        if not (0.0 < abs(self.stereo_baseline_m) <= 1.0):
            self._fail("stereo_baseline_m", "must be non-zero and at most 1 m")
        if self.seconds is not None and not (math.isfinite(self.seconds) and 0.0 < self.seconds <= 3600.0):
            self._fail("seconds", "must be None or in (0, 3600] s")
        if not isinstance(self.seed, int) or self.seed < 0:
            self._fail("seed", "must be a non-negative integer")
        for name in ("skin_rgb", "object_rgb"):
            v = getattr(self, name)
            if v is not None and (len(v) != 3 or not all(0.0 <= c <= 1.0 for c in v)):
                self._fail(name, "must be three numbers in [0, 1]")
        if len(self.stream_offsets_s) != 3 or not all(abs(x) <= 0.1 for x in self.stream_offsets_s):
            self._fail("stream_offsets_s", "must be three offsets (depth, rgb, thermal) of at most 0.1 s")
        self._validate_rig()
        self._validate_hand()
        self._validate_holds()

    def _validate_holds(self) -> None:
        for name in HOLD_FIELDS:
            for at, dur in getattr(self, name):
                if not (math.isfinite(at) and math.isfinite(dur) and at >= 0.0 and 0.0 < dur <= 60.0):
                    self._fail(name, "each needs an arc length >= 0 m and a duration in (0, 60] s")
                if name == "lifts" and at <= 0.0:
                    self._fail(name, "a lift must come after the touch-down (arc length > 0)")
                # Generated shapes have length_m on the surface; a polyline is checked by the cell.
                if self.stroke != "polyline" and (
                    at > self.length_m or (name == "lifts" and at >= self.length_m)
                ):
                    self._fail(name, f"{at:g} m lies beyond the stroke's length_m {self.length_m:g} m")
        if not (math.isfinite(self.lift_height_m) and 0.002 <= self.lift_height_m <= 0.3):
            self._fail("lift_height_m", "must lie in [0.002, 0.3] m")
        if not (math.isfinite(self.rest_end_s) and 0.0 <= self.rest_end_s <= 60.0):
            self._fail("rest_end_s", "must lie in [0, 60] s")
        for name in ("depth_rate_hz", "rgb_rate_hz", "thermal_rate_hz"):
            rate = getattr(self, name)
            if rate is None:
                continue
            if isinstance(rate, bool) or not (
                isinstance(rate, int | float) and math.isfinite(rate) and 0.1 <= rate <= 120.0
            ):
                self._fail(name, "must be None (the frame clock) or a rate in [0.1, 120] Hz")
        if self.thermal_rate_hz is not None and self.thermal_rate_hz < self.frame_rate_hz - 1e-9:
            self._fail(
                "thermal_rate_hz",
                f"must not be below frame_rate_hz {self.frame_rate_hz:g}: frames would repeat the thermal "
                "time, the estimator's clock",
            )

    def _validate_hand(self) -> None:
        if self.hand_lean not in HAND_LEANS:
            self._fail("hand_lean", f"must be one of {HAND_LEANS}")
        v = self.hand_turn_rate_deg_s
        if not (math.isfinite(v) and 0.0 < v <= 3600.0):
            self._fail("hand_turn_rate_deg_s", "must lie in (0, 3600] degrees per second")
        for name in ("soft_fingertip", "render_whole_forearm"):
            if not isinstance(getattr(self, name), bool):
                self._fail(name, "must be True or False")
        if not (math.isfinite(self.palm_scale) and 0.5 <= self.palm_scale <= 2.0):
            self._fail("palm_scale", "must lie in [0.5, 2]")
        px = self.depth_edge_holes_px
        if isinstance(px, bool) or not isinstance(px, int | np.integer) or not 0 <= px <= 10:
            self._fail("depth_edge_holes_px", "must be a whole number of pixels from 0 to 10")

    def _validate_rig(self) -> None:
        v = self.sensor_view_angle_deg
        if not (math.isfinite(v) and 0.0 <= v <= MAX_VIEW_ANGLE_DEG):
            self._fail(
                "sensor_view_angle_deg",
                f"must lie in [0, {MAX_VIEW_ANGLE_DEG:g}] degrees off the table's normal",
            )
        if not math.isfinite(self.sensor_azimuth_deg):
            self._fail("sensor_azimuth_deg", "must be finite")
        d = self.sensor_distance_m
        if not (math.isfinite(d) and 0.4 <= d <= 2.5):
            self._fail("sensor_distance_m", "must lie in [0.4, 2.5] m")
        for name in ("rgb_offset_sensor_m", "thermal_offset_sensor_m"):
            off = getattr(self, name)
            if len(off) != 3 or not all(math.isfinite(x) and abs(x) <= 0.5 for x in off):
                self._fail(name, "must be three coordinates (x, y, z) of at most 0.5 m")
        for name in SIZE_FIELDS:
            w, h = getattr(self, name)
            if not (8 <= w <= 8192 and 8 <= h <= 8192):
                self._fail(name, "must be (width, height) with 8 to 8192 pixels each")

    @property
    def is_mesh_file(self) -> bool:
        """Whether ``object`` names a mesh file rather than a built-in shape."""
        return self.object not in OBJECTS

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable dict (tuples become lists)."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = [list(x) if isinstance(x, tuple) else x for x in v]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SimulationConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"SimulationConfig: unknown fields {unknown}")
        kw = dict(d)
        if kw.get("polyline_object_m") is not None:
            kw["polyline_object_m"] = tuple(tuple(p) for p in kw["polyline_object_m"])
        for k in (*FLOAT_TUPLES, *SIZE_FIELDS):
            if kw.get(k) is not None:
                kw[k] = tuple(kw[k])
        for k in HOLD_FIELDS:
            if kw.get(k) is not None:
                kw[k] = tuple(tuple(p) for p in kw[k])
        return cls(**kw)
