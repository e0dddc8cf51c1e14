"""Path builders shared by the robot path tests (a uniquely named module: several test folders
have a conftest.py, so ``from conftest import`` would be ambiguous in a whole-suite run)."""

import numpy as np

from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path

#: The sensor 0.95 m above the table, looking straight down (optical frame rotated 180 degrees
#: about x), 0.45 m in front of the robot base.
T_BASE_SENSOR = Transform.from_rt(
    np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]), [0.0, 0.45, 0.95], "sensor", "base"
)


def stroke_sensor(n=15, length=0.15, z_table=0.05, wiggle=0.02):
    """Contact points of a gentle S stroke on a flat part, in the sensor frame, with normals."""
    t = np.linspace(0.0, 1.0, n)
    base = np.stack([-0.08 + length * t, 0.45 + wiggle * np.sin(2 * np.pi * t), np.full(n, z_table)], axis=1)
    normals_base = np.tile([0.0, 0.0, 1.0], (n, 1))
    inv = T_BASE_SENSOR.inverse()
    return inv.apply(base), inv.apply_vectors(normals_base)


def plan(positions_sensor, normals_sensor, **kw):
    return plan_robot_path(
        positions_sensor, normals_sensor, T_BASE_SENSOR, kw.pop("model", "ur5e"), PlanConfig(**kw)
    )
