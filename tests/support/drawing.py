"""An independent reference for strokes drawn on the simulated cell's RGB image: OpenCV's projection."""

from __future__ import annotations

import cv2
import numpy as np

from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.rig import CellLayout, SensorModels, default_rig
from thermoteach_app.core.sensors.simulated.scene import CYLINDER_RADIUS_M, PLATE_SIZE_M

LX, LY, LZ = PLATE_SIZE_M


def top_z(kind: str, y: np.ndarray) -> np.ndarray:
    """Height (m) of the object's top at y (m): the plate's flat top, the cylinder's closed form."""
    y = np.asarray(y, dtype=np.float64)
    if kind == "plate":
        return np.full_like(y, LZ)
    r = CYLINDER_RADIUS_M
    return LZ + np.sqrt(r**2 - y**2) - np.sqrt(r**2 - (LY / 2) ** 2)


def surface_points(kind: str, xy: np.ndarray) -> np.ndarray:
    """(N, 3) points on the object's top (table frame, m) above (N, 2) xy."""
    xy = np.asarray(xy, dtype=np.float64)
    return np.column_stack([xy, top_z(kind, xy[:, 1])])


def project_cv2(points_world: np.ndarray, config: SimulationConfig) -> np.ndarray:
    """(N, 2) RGB pixels of table-frame points by cv2.projectPoints with the cell's rig (distortion included)."""
    layout = CellLayout.from_config(config)
    rig = default_rig(layout, SensorModels.from_config(config), rgb_scale=config.rgb_scale)
    T_rgb_world = (layout.T_world_sensor @ rig.T_sensor_rgb).inverse()  # noqa: N806
    rvec, _ = cv2.Rodrigues(T_rgb_world.rotation)
    cam = rig.rgb_camera
    uv, _ = cv2.projectPoints(
        np.asarray(points_world, dtype=np.float64).reshape(-1, 1, 3),
        rvec,
        T_rgb_world.translation,
        cam.K,
        cam.dist_array,
    )
    return uv.reshape(-1, 2)
