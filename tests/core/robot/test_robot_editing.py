import numpy as np
import pytest

from thermoteach_app.core.robot.checks import CheckConfig
from thermoteach_app.core.robot.editing import (
    Delete,
    Insert,
    Move,
    Nudge,
    PathEditor,
    Resample,
    Smooth,
    Trim,
    nudge_directions,
)
from thermoteach_app.core.robot.errors import PathEditError


def test_undo_redo_restores_exact_paths_and_emits(good_path):
    ed = PathEditor(good_path)
    seen = []
    ed.changed.connect(seen.append)
    p0 = ed.path
    p1 = ed.execute(Nudge((5, 6), "normal", 0.002))
    p2 = ed.execute(Delete((3,)))
    assert len(p2) == len(p0) - 1
    assert ed.undo() is p1 and ed.undo() is p0
    assert not ed.can_undo and ed.can_redo
    assert ed.redo() is p1
    ed.execute(Trim(1, 10))  # a new command clears the redo stack
    assert not ed.can_redo
    assert len(seen) == 6 and seen[-1] is ed.path
    with pytest.raises(PathEditError):
        PathEditor(good_path).undo()


def test_nudge_moves_by_the_step_along_each_direction(good_path):
    dirs = nudge_directions(good_path)
    for name in ("normal", "path", "tangent"):
        moved = Nudge((4,), name, 0.001).apply(good_path)
        np.testing.assert_allclose(
            moved.positions_m[4] - good_path.positions_m[4], 0.001 * dirs[name][4], atol=1e-15
        )
        np.testing.assert_array_equal(moved.positions_m[5], good_path.positions_m[5])
    # the normal points out of the (flat, z-up) surface
    np.testing.assert_allclose(dirs["normal"][10], [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(np.einsum("ij,ij->i", dirs["path"], dirs["tangent"]), 0, atol=1e-12)


def test_trim_delete_insert_smooth_resample(good_path):
    n = len(good_path)
    assert len(Trim(2, n - 3).apply(good_path)) == n - 4
    with pytest.raises(PathEditError, match="at least 2"):
        Delete(tuple(range(n - 1))).apply(good_path)
    with pytest.raises(PathEditError, match="out of range"):
        Delete((n,)).apply(good_path)
    mid = 0.5 * (good_path.positions_m[8] + good_path.positions_m[9])
    ins = Insert(9, tuple(mid)).apply(good_path)
    assert len(ins) == n + 1
    np.testing.assert_allclose(ins.positions_m[9], mid)
    np.testing.assert_allclose(ins.tool_axes[9], good_path.tool_axes[8], atol=1e-9)
    sm = Smooth(5).apply(good_path)
    contact = np.flatnonzero(good_path.kinds == 1)
    np.testing.assert_allclose(sm.positions_m[contact[[0, -1]]], good_path.positions_m[contact[[0, -1]]])
    rs = Resample(spacing_m=0.002).apply(good_path)
    seg = np.linalg.norm(np.diff(rs.positions_m[rs.kinds == 1], axis=0), axis=1)
    assert seg.max() < 0.0021 and (rs.kinds == 0).sum() == (good_path.kinds == 0).sum()


def test_edit_that_breaks_a_passing_path_is_refused(good_path):
    cfg = CheckConfig(workspace_min_m=(-1, -1, 0.0), workspace_max_m=(1, 1, 1))
    ed = PathEditor(good_path, cfg)
    assert ed.report.ok
    with pytest.raises(PathEditError, match="workspace"):
        ed.execute(Nudge((10,), "normal", -0.09))  # into the table
    assert ed.path is good_path and not ed.can_undo


def test_move_puts_the_dragged_waypoint_on_the_target_and_shifts_the_selection_with_it(good_path):
    p = good_path.positions_m
    target = p[6] + np.array([0.003, -0.002, 0.0])
    moved = Move((5, 6, 7), 6, tuple(target)).apply(good_path)
    np.testing.assert_allclose(moved.positions_m[6], target, atol=1e-15)
    np.testing.assert_allclose(moved.positions_m[[5, 7]] - p[[5, 7]], [[0.003, -0.002, 0.0]] * 2, atol=1e-15)
    np.testing.assert_array_equal(moved.positions_m[8], p[8])
    np.testing.assert_array_equal(moved.rotations, good_path.rotations)  # the tool keeps its pose
    with pytest.raises(PathEditError, match="not among the selected"):
        Move((5,), 6, tuple(target)).apply(good_path)
    with pytest.raises(PathEditError, match="finite"):
        Move((6,), 6, (np.nan, 0.0, 0.0)).apply(good_path)
    with pytest.raises(PathEditError, match="not a drag"):
        Move((6,), 6, tuple(p[6] + 1.0)).apply(good_path)
