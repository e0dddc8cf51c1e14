"""The Edit page's summary of a take names where the robot path lifts off (offscreen Qt)."""

import numpy as np

from thermoteach_app.core.geometry import Transform
from thermoteach_app.core.robot.planner import PlanConfig, plan_robot_path
from thermoteach_app.core.teach_processing import EditModel, TakeResult
from thermoteach_app.ui.edit_page import summary_lines


def test_the_summary_says_where_the_tool_lifts_off():
    t_base_sensor = Transform.from_rt(np.diag([1.0, -1.0, -1.0]), [0.45, 0.0, 1.05], "sensor", "base")
    t = np.arange(20) * 0.1
    line = np.column_stack([-0.06 + 0.03 * t, np.full(20, 0.45), np.full(20, 0.05)])
    times = np.concatenate([t, t + t[-1] + 1.5])  # lifted for 1.5 s, then 40 mm to the side
    base = np.vstack([line, line + [0.0, 0.04, 0.0]])
    inv = t_base_sensor.inverse()
    path = plan_robot_path(
        inv.apply(base),
        inv.apply_vectors(np.tile([0.0, 0.0, 1.0], (40, 1))),
        t_base_sensor,
        "ur5e",
        PlanConfig(),
        times_s=times,
        frame_indices=np.arange(40) * 2,
    )
    model = EditModel()
    model.set(TakeResult(None, path, None, None))
    lines = summary_lines(model)
    gap_mm = 1000 * np.linalg.norm(base[20] - base[19])
    assert "2 stroke(s)" in lines[0]
    assert lines[1] == (
        f"Lift-off after frame 38, before frame 40 (1.50 s, {gap_mm:.1f} mm without a contact point): "
        "was the finger lifted there?"
    )
