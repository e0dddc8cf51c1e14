"""From contact points to a robot path (paper section 7).

sensor-frame contact points and normals -> base frame (rig's ``T_base_sensor``) -> optional
smoothing (ends kept) -> tool orientation (tool z into the surface, smooth roll) -> resampling
(chord tolerance or fixed spacing, slerped orientations) -> approach/retreat along the tool
axis -> :class:`RobotPath` (joint solution on one IK branch).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from thermoteach_app.core.frames import BASE, SENSOR
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.robot.interpolate import approach_retreat, resample, smooth_series
from thermoteach_app.core.robot.kinematics import URModel, get_model
from thermoteach_app.core.robot.orientation import RollMode, tool_rotations
from thermoteach_app.core.robot.path import DEFAULT_SEED, RobotPath

if TYPE_CHECKING:
    from thermoteach_app.core.contact_path import ContactPath


@dataclass(frozen=True)
class PlanConfig:
    """How a contact path becomes a robot path.

    Attributes
    ----------
    smoothing_window:
        Moving-average window (points) over positions and normals, ends kept; 5 points averages
        the estimator's point-to-point jitter (the paper's step-length std is 3.5 mm) without
        cutting corners much at its 15 points per 15 cm. 0 or 1 turns smoothing off.
    roll_mode:
        ``"path"``: the tool x axis follows the direction of travel; ``"fixed"``: it keeps
        ``reference_x``. Path-following is the default: a tool that leads with one side (a
        nozzle, a brush) keeps doing so around curves.
    reference_x:
        Base-frame heading for ``"fixed"`` and the fallback heading.
    chord_tolerance_m:
        0.5 mm, see :func:`~thermoteach_app.core.robot.interpolate.resample`.
    spacing_m:
        Fixed resampling spacing instead of the tolerance (None: use the tolerance).
    max_spacing_m:
        With the tolerance, the longest step between waypoints: 10 mm. The tolerance alone
        leaves a straight 15 cm stroke as one segment, across which a UR5e's joints turn
        about 0.3 rad along a curve, not a line: the joint-space timing and playback then
        leave the straight line and the joint-jump check fails. At 10 mm a joint turns about
        0.02 rad per step and linear joint interpolation stays within about 0.05 mm of the
        Cartesian segment.
    curve:
        ``"spline"`` or ``"linear"`` underlying curve.
    approach_m:
        20 mm approach and retreat along the tool axis: clears a finger-scale bump on the part.
    tcp:
        ``set_tcp`` vector of the tool [x, y, z, rx, ry, rz] (m, rad); zero: the flange.
    q_seed:
        Joints (rad) near which the IK branch is chosen.
    """

    smoothing_window: int = 5
    roll_mode: RollMode = "path"
    reference_x: tuple[float, float, float] = (1.0, 0.0, 0.0)
    chord_tolerance_m: float = 0.5e-3
    spacing_m: float | None = None
    max_spacing_m: float | None = 0.01
    curve: Literal["spline", "linear"] = "spline"
    approach_m: float = 0.02
    tcp: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    q_seed: tuple[float, float, float, float, float, float] = DEFAULT_SEED


#: The default planning parameters.
DEFAULT_PLAN = PlanConfig()


def plan_robot_path(
    positions_sensor_m: ArrayLike,
    normals_sensor: ArrayLike,
    T_base_sensor: Transform,  # noqa: N803
    model: str | URModel = "ur5e",
    config: PlanConfig = DEFAULT_PLAN,
    source: dict | None = None,
) -> RobotPath:
    """Plan a robot path through contact points.

    Parameters
    ----------
    positions_sensor_m:
        (N, 3) contact points in time order, metres, sensor frame; N >= 2.
    normals_sensor:
        (N, 3) unit surface normals at them (out of the surface), sensor frame.
    T_base_sensor:
        The rig's pose of the sensor in the robot base frame.
    model:
        The arm.
    config:
        Planning parameters.
    source:
        Provenance stored with the path (recording, contact path file, calibration).
    """
    if (T_base_sensor.src, T_base_sensor.dst) != (SENSOR, BASE):
        raise ValueError(f"T_base_sensor must map sensor -> base, got {T_base_sensor.name}")
    p = T_base_sensor.apply(positions_sensor_m)
    nrm = T_base_sensor.apply_vectors(normals_sensor)
    if p.shape[0] < 2:
        raise ValueError(f"a robot path needs at least 2 contact points, got {p.shape[0]}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(nrm))):
        raise ValueError("contact positions and normals must be finite")
    if nrm.shape != p.shape:
        raise ValueError(f"normals have shape {nrm.shape}, positions {p.shape}")
    if config.smoothing_window >= 3:
        p = smooth_series(p, config.smoothing_window)
        nrm = smooth_series(nrm, config.smoothing_window)
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    rot = tool_rotations(nrm, p, config.roll_mode, config.reference_x)
    p, rot = resample(
        p, rot, config.chord_tolerance_m, config.spacing_m, config.curve, max_spacing_m=config.max_spacing_m
    )
    p, rot, kinds = approach_retreat(p, rot, config.approach_m)
    src = {"T_base_sensor": T_base_sensor.to_dict()}
    src.update(source or {})
    return RobotPath(get_model(model), p, rot, kinds, np.asarray(config.tcp), np.asarray(config.q_seed), src)


def plan_from_contact_path(
    contact_path: ContactPath,
    model: str | URModel = "ur5e",
    config: PlanConfig = DEFAULT_PLAN,
    contact_path_file: str | None = None,
) -> RobotPath:
    """:func:`plan_robot_path` on a :class:`~thermoteach_app.core.contact_path.ContactPath`."""
    source = {"recording": contact_path.recording, "contact_path": contact_path_file}
    return plan_robot_path(
        contact_path.positions_sensor_m,
        contact_path.normals_sensor,
        contact_path.T_base_sensor,
        model,
        config,
        source,
    )
