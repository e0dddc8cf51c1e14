"""The operator's hand: a pointing index finger, curled fingers, thumb, palm and forearm.

The hand is rigid and built in its own frame ``hand``: origin at the centre of the fingertip
sphere, +x along the index finger toward the knuckle and wrist, +z away from the work surface
(the back of the hand), y = z x x. A pose ``T_world_hand`` places it; rays are mapped into the
hand frame, so its ray casting scene is built once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import Label
from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.sensors.simulated.scene import Mesh, capsule, cylinder_between, merge, sphere

F64 = NDArray[np.float64]
HAND = "hand"


@dataclass(frozen=True)
class HandShape:
    """Dimensions of the hand model (adult hand, metres).

    Attributes
    ----------
    finger_radius_m:
        Radius of the index finger's distal phalanx (half the configured finger width).
    phalanges_m:
        Lengths of the distal, middle and proximal phalanges of the index finger.
    palm_m:
        Palm length (along the finger), width and thickness.
    forearm_radius_m, forearm_length_m:
        The wrist and forearm as a cylinder.
    """

    finger_radius_m: float = 0.008
    phalanges_m: tuple[float, float, float] = (0.022, 0.026, 0.042)
    palm_m: tuple[float, float, float] = (0.095, 0.085, 0.030)
    forearm_radius_m: float = 0.028
    forearm_length_m: float = 0.14


def make_hand(shape: HandShape, rgb: tuple[float, float, float]) -> Mesh:
    """The hand mesh in the ``hand`` frame (see module docstring)."""
    r = shape.finger_radius_m
    d1, d2, d3 = shape.phalanges_m
    knuckle_x = d1 + d2 + d3
    parts: list[Mesh] = []
    x = np.array([1.0, 0.0, 0.0])
    parts += capsule(0 * x, d1 * x, r, r * 1.05)
    parts += capsule(d1 * x, (d1 + d2) * x, r * 1.05, r * 1.12)
    parts += capsule((d1 + d2) * x, knuckle_x * x, r * 1.12, r * 1.2)
    pl, pw, pt = shape.palm_m
    # The palm: a flattened ellipsoid behind the knuckles, the index finger along its edge.
    palm = sphere(1.0, np.zeros(3), 16)
    palm.vertices = palm.vertices * np.array([pl / 2, pw / 2, pt / 2]) + np.array(
        [knuckle_x + pl / 2 - 0.01, -pw / 2 + r, 0.004]
    )
    parts.append(palm)
    # Middle, ring and little finger curled under the palm (toward the surface, -z).
    for k, y in enumerate((-0.021, -0.040, -0.058)):
        base = np.array([knuckle_x - 0.002, y, -0.004])
        mid = base + np.array([-0.010, 0.0, -0.026 + 0.003 * k])
        tip = mid + np.array([0.022, 0.0, -0.006])
        rf = r * (1.1 - 0.08 * k)
        parts += capsule(base, mid, rf)
        parts += capsule(mid, tip, rf * 0.95)
    # Thumb folded along the index finger's side.
    t0 = np.array([knuckle_x + 0.045, 0.010, -0.010])
    t1 = np.array([knuckle_x + 0.005, 0.022, -0.022])
    t2 = np.array([knuckle_x - 0.020, 0.016, -0.024])
    parts += capsule(t0, t1, r * 1.3)
    parts += capsule(t1, t2, r * 1.15)
    # Wrist and forearm continue the palm.
    w0 = np.array([knuckle_x + pl - 0.015, -pw / 2 + r, 0.004])
    parts.append(
        cylinder_between(w0, w0 + np.array([shape.forearm_length_m, 0.0, 0.01]), shape.forearm_radius_m)
    )
    return merge("hand", parts, Label.HAND, rgb)


def hand_pose(tip_center_world: F64, normal_world: F64, azimuth_rad: float, pitch_rad: float) -> Transform:
    """Pose ``T_world_hand`` of the hand with its fingertip sphere centred at ``tip_center_world``.

    Parameters
    ----------
    tip_center_world:
        (3,) m, fingertip sphere centre.
    normal_world:
        (3,) outward unit normal of the surface under the fingertip.
    azimuth_rad:
        Direction from fingertip toward the wrist in the table plane (from +x toward +y).
    pitch_rad:
        Angle between the finger axis and the surface's tangent plane.
    """
    n = np.asarray(normal_world, float)
    n = n / np.linalg.norm(n)
    b = np.array([np.cos(azimuth_rad), np.sin(azimuth_rad), 0.0])
    b = b - (b @ n) * n
    if np.linalg.norm(b) < 1e-6:
        b = np.cross(n, [0.0, 1.0, 0.0])
    b /= np.linalg.norm(b)
    ax = np.cos(pitch_rad) * b + np.sin(pitch_rad) * n
    az = n - (n @ ax) * ax
    az /= np.linalg.norm(az)
    ay = np.cross(az, ax)
    return Transform.from_rt(np.column_stack([ax, ay, az]), tip_center_world, HAND, "world")


def skin_temperature_c(points_hand: F64, skin_c: float) -> F64:
    """Skin temperature (N,) degrees Celsius at hand-frame points (N, 3) m.

    The fingertip is at ``skin_c`` (it has just been cooled by the object); the skin warms
    toward the palm by 1 K over 0.12 m, as a thermal image of a hand shows.
    """
    return skin_c + np.clip(points_hand[:, 0] / 0.12, 0.0, 1.0) * 1.0
