"""The path under edit: selection, commands, merged nudges, undo/redo and the atomic autosave."""

import numpy as np
import pytest

from thermoteach_app.core.path_edit import DEFAULT_STEP_M, PathEditSession
from thermoteach_app.core.robot.editing import Composite, Nudge, PathEditor, nudge_directions
from thermoteach_app.core.robot.errors import PathEditError
from thermoteach_app.core.robot.pathjson import load_robot_path
from thermoteach_app.core.teach_session import TeachSession


def test_merge_last_folds_two_edits_into_one_undo_step(good_path):
    ed = PathEditor(good_path)
    p0 = ed.path
    # three nudges of the editor's default step (0.5 mm): the waypoints here lie 3.1-5 mm apart
    ed.execute(Nudge((4,), "path", 0.0005))
    ed.execute(Nudge((4,), "path", 0.0005))
    ed.merge_last()
    ed.execute(Nudge((4,), "path", 0.0005))
    ed.merge_last()
    assert ed.undo_count == 1
    moved = ed.path
    np.testing.assert_allclose(
        moved.positions_m[4] - p0.positions_m[4], 0.0015 * nudge_directions(p0)["path"][4], atol=1e-6
    )
    assert ed.undo() is p0 and not ed.can_undo
    again = ed.redo()
    np.testing.assert_array_equal(again.positions_m, moved.positions_m)
    merged = ed._undo[-1][0]
    assert isinstance(merged, Composite) and len(merged.commands) == 3
    with pytest.raises(PathEditError):
        PathEditor(good_path).merge_last()


def test_refuse_failing_is_a_choice(good_path):
    far = Nudge((5,), "normal", 0.02)  # 20 mm off the surface: off_surface fails
    with pytest.raises(PathEditError, match="refused"):
        PathEditor(good_path).execute(far)
    ed = PathEditor(good_path, refuse_failing=False)
    ed.execute(far)
    assert not ed.report.ok and 5 in ed.report.failing_indices


def test_session_selection_commands_and_autosave(good_path, tmp_path):
    session = TeachSession.create(tmp_path)
    es = PathEditSession(good_path, session=session)
    seen, sel = [], []
    es.changed.connect(lambda p, r: seen.append((p, r)))
    es.selection_changed.connect(sel.append)
    assert es.step_m == DEFAULT_STEP_M == 0.5e-3
    with pytest.raises(PathEditError, match="select"):
        es.nudge_command("path", 1)
    es.select([3])
    es.select([7, 99], extend=True)  # out of range ignored
    assert es.selection == (3, 7) and sel == [(3,), (3, 7)]
    es.execute(es.nudge_command("normal", -1))
    assert len(seen) == 1 and es.saves == 1
    saved = load_robot_path(session.robot_path_file)
    np.testing.assert_allclose(saved.positions_m, es.path.positions_m, atol=1e-9)
    assert session.robot_path is es.path
    n = len(es.path)
    es.execute(es.insert_command())  # between 7 and 8
    assert len(es.path) == n + 1 and es.selection == (8,)
    es.select([2, 10])
    es.execute(es.trim_command())
    assert len(es.path) == 9 and es.selection == (0, 8)
    es.select([4])
    es.execute(es.delete_command())
    assert len(es.path) == 8 and es.selection == ()
    es.undo()
    assert len(es.path) == 9
    es.redo()
    assert len(es.path) == 8
    assert len(load_robot_path(session.robot_path_file)) == 8  # saved after undo/redo too
    es.execute(es.smooth_command())
    es.execute(es.resample_command())
    assert es.failing() == [] and es.waypoint_ok().all()


def test_a_failed_autosave_keeps_the_previous_file(good_path, tmp_path, monkeypatch):
    session = TeachSession.create(tmp_path)
    es = PathEditSession(good_path, session=session)
    es.select([6])
    es.execute(es.nudge_command("path", 1))
    # a waypoint lifted 0.1 m at a time off the part until it has no joint solution: that path
    # cannot be saved, and the file keeps the last one that could
    lifts = 0
    while es.path.reachable.all():
        before = session.robot_path_file.read_bytes()
        es.execute(Nudge((6,), "normal", 0.1))
        lifts += 1
        assert lifts < 15
    assert es.save_problem is not None and "not saved" in es.save_problem
    assert session.robot_path_file.read_bytes() == before
    assert "not saved" in session.log_file.read_text()
    assert any("unreachable" in reasons for _, reasons in es.failing())
    # a disk error while writing: the previous file stays too
    for _ in range(lifts):
        es.undo()
    before = session.robot_path_file.read_bytes()
    import thermoteach_app.core.robot.pathjson as pathjson

    def full_disk(path, document):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pathjson, "write_json_atomic", full_disk)
    es.execute(es.nudge_command("path", 1))
    assert "No space left" in es.save_problem
    assert session.robot_path_file.read_bytes() == before


def test_with_robot_and_export(good_path, tmp_path):
    from thermoteach_app.core.path_edit import export_path, with_robot
    from thermoteach_app.core.robot.errors import PathCheckError
    from thermoteach_app.core.robot.timing import RobotLimits
    from thermoteach_app.core.robot.urscript import urscript_program

    assert with_robot(good_path) is good_path
    tool = with_robot(good_path, "ur10e", (0, 0, 0.1, 0, 0, 0))
    assert tool.model.name == "ur10e" and tool.tcp[2] == 0.1
    np.testing.assert_array_equal(tool.positions_m, good_path.positions_m)
    assert not np.allclose(tool.joints, good_path.joints)
    limits = RobotLimits(contact_speed_m_s=0.03)
    files = export_path(tool, tmp_path / "p.script", "urscript", "my path!", limits)
    assert files == [tmp_path / "p.script"]
    assert files[0].read_text() == urscript_program(tool, "my path!", limits=limits)
    assert "def my_path_():" in files[0].read_text()
    (j,) = export_path(tool, tmp_path / "p.json", "json", limits=limits)
    back = load_robot_path(j)
    np.testing.assert_allclose(back.positions_m, tool.positions_m, atol=1e-9)
    bad = with_robot(Nudge((5,), "normal", 0.02).apply(good_path))
    with pytest.raises(PathCheckError):
        export_path(bad, tmp_path / "bad.script")
    assert not (tmp_path / "bad.script").exists()
