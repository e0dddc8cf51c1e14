"""The robot path being edited in the Edit step: edits, selection, nudge step, checks, autosave (Qt-free).

:class:`PathEditSession` is the model the 3D editor is a view of. It wraps a
:class:`~thermoteach_app.core.robot.editing.PathEditor` (the undoable core commands), holds the
selected waypoints and the nudge step, and after every edit, undo and redo it re-runs the
checks (the editor does) and saves the path into the teaching session, atomically: a save that
fails (a waypoint left unreachable, a full disk) leaves the previous ``robot_path.json`` as it
was and says so in ``save_problem`` and the session's log.

Events (psygnal): ``changed(path, report)`` after an edit, undo or redo;
``selection_changed(indices)`` with the sorted tuple of selected waypoints.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig, CheckReport
from thermoteach_app.core.robot.editing import (
    Composite,
    Delete,
    EditCommand,
    Insert,
    Move,
    Nudge,
    NudgeDirection,
    PathEditor,
    Resample,
    Smooth,
    Trim,
)
from thermoteach_app.core.robot.errors import PathEditError
from thermoteach_app.core.robot.path import RobotPath

#: The nudge step of the toolbar: 0.5 mm, a sixth of the estimator's contact accuracy.
DEFAULT_STEP_M = 0.5e-3


def failing_reasons(report: CheckReport | None) -> dict[int, list[str]]:
    """Waypoint index -> its failures as ``"check: detail"``, in path order."""
    out: dict[int, list[str]] = {}
    if report is not None:
        for f in report.failures:
            out.setdefault(int(f.index), []).append(f"{f.check}: {f.detail}")
    return dict(sorted(out.items()))


def waypoint_ok(report: CheckReport | None, n: int) -> NDArray[np.bool_]:
    """(n,) True where the waypoint passes every check."""
    ok = np.ones(n, dtype=bool)
    if report is not None and not report.ok:
        idx = report.failing_indices
        ok[idx[idx < n]] = False
    return ok


class PathEditSession:
    """One take's robot path under edit.

    Parameters
    ----------
    path:
        The planned (or saved) robot path.
    session:
        The :class:`~thermoteach_app.core.teach_session.TeachSession` the path is autosaved
        into (``robot_path.json``); None: nothing is saved.
    check_config:
        Thresholds of the checks.
    step_m:
        Nudge step (m), 0.5 mm by default.
    autosave:
        Save after every change here (True), or leave it to the caller, who calls
        :meth:`save` (a UI saves on a worker thread: writing the JSON takes 50-100 ms, longer
        than an edit may keep the window busy); ``dirty`` tells that the file is behind.

    Edits that make waypoints fail are let through (the waypoints turn red, export and run
    refuse the path until it passes again): an operator repairing a path may pass through a
    failing state.
    """

    changed = Signal(object, object)
    selection_changed = Signal(object)

    def __init__(
        self,
        path: RobotPath,
        session: Any = None,
        check_config: CheckConfig = DEFAULT_CHECKS,
        step_m: float = DEFAULT_STEP_M,
        autosave: bool = True,
    ) -> None:
        self.editor = PathEditor(path, check_config, refuse_failing=False)
        self.autosave = autosave
        #: The path changed since the last save.
        self.dirty = False
        self.session = session
        self.check_config = check_config
        self.step_m = float(step_m)
        self._selection: tuple[int, ...] = ()
        #: Why the last autosave failed (None: the file holds the current path, or no session).
        self.save_problem: str | None = None
        self.saves = 0

    # -- state ---------------------------------------------------------------------------
    @property
    def path(self) -> RobotPath:
        return self.editor.path

    @property
    def report(self) -> CheckReport:
        return self.editor.report

    @property
    def selection(self) -> tuple[int, ...]:
        return self._selection

    def failing(self) -> list[tuple[int, str]]:
        """(waypoint, "check: detail; ...") of every failing waypoint, in path order."""
        return [(i, "; ".join(r)) for i, r in failing_reasons(self.report).items()]

    def waypoint_ok(self) -> NDArray[np.bool_]:
        return waypoint_ok(self.report, len(self.path))

    # -- selection -----------------------------------------------------------------------
    def select(self, indices: Any, extend: bool = False) -> None:
        """Select waypoints (``extend``: add them to the selection, as Shift does)."""
        n = len(self.path)
        new = {int(i) for i in np.asarray(indices, dtype=np.int64).reshape(-1) if 0 <= int(i) < n}
        if extend:
            new |= set(self._selection)
        self._set_selection(tuple(sorted(new)))

    def clear_selection(self) -> None:
        self._set_selection(())

    def _set_selection(self, sel: tuple[int, ...]) -> None:
        if sel != self._selection:
            self._selection = sel
            self.selection_changed.emit(sel)

    def _need_selection(self, what: str) -> tuple[int, ...]:
        if not self._selection:
            raise PathEditError(f"{what}: select one or more waypoints first (click, or drag a box)")
        return self._selection

    # -- commands ------------------------------------------------------------------------
    def nudge_command(self, direction: NudgeDirection, sign: float) -> Nudge:
        """A nudge of the selection by one step (``sign`` +1 or -1) along ``direction``."""
        return Nudge(self._need_selection("nudge"), direction, float(np.sign(sign)) * self.step_m)

    def move_command(self, anchor: int, target_m: Any) -> Move:
        """Move the selection by the offset that puts waypoint ``anchor`` (selected) on ``target_m``."""
        t = np.asarray(target_m, dtype=np.float64).reshape(3)
        return Move(self._need_selection("drag"), int(anchor), (float(t[0]), float(t[1]), float(t[2])))

    def delete_command(self) -> Delete:
        return Delete(self._need_selection("delete"))

    def trim_command(self) -> Trim:
        sel = self._need_selection("trim")
        if len(sel) < 2:
            raise PathEditError("trim: select the first and the last waypoint to keep (Shift-click, or a box)")
        return Trim(sel[0], sel[-1])

    def insert_command(self) -> Insert:
        """A waypoint halfway between the last selected one and the next (the previous at the end)."""
        sel = self._need_selection("insert")
        i = sel[-1]
        p = self.path.positions_m
        j = i + 1 if i + 1 < len(p) else i - 1
        if j < 0:
            raise PathEditError("insert: the path has a single waypoint")
        mid = 0.5 * (p[i] + p[j])
        return Insert(max(i, j), (float(mid[0]), float(mid[1]), float(mid[2])))

    @staticmethod
    def smooth_command(window: int = 5) -> Smooth:
        return Smooth(window)

    @staticmethod
    def resample_command(chord_tolerance_m: float = 0.5e-3) -> Resample:
        return Resample(chord_tolerance_m)

    # -- edits ---------------------------------------------------------------------------
    def execute(self, command: EditCommand) -> RobotPath:
        """Apply ``command`` (raises :class:`PathEditError`, path unchanged, if it cannot be applied)."""
        before = len(self.path)
        path = self.editor.execute(command)
        self._after_change(self._selection_after(command, before))
        return path

    def merge_last(self) -> None:
        """Fold the last two edits into one undo step (a held arrow key)."""
        self.editor.merge_last()

    def undo(self) -> RobotPath:
        path = self.editor.undo()
        self._after_change(self._selection)
        return path

    def redo(self) -> RobotPath:
        path = self.editor.redo()
        self._after_change(self._selection)
        return path

    def _selection_after(self, command: EditCommand, before: int) -> tuple[int, ...]:
        sel = self._selection
        if isinstance(command, Composite) and command.commands:
            command = command.commands[-1]
        if isinstance(command, Insert):
            return (command.index,)
        if isinstance(command, Trim):
            return tuple(i - command.first for i in sel if command.first <= i <= command.last)
        if isinstance(command, Delete | Resample):
            return ()
        return sel

    def _after_change(self, selection: tuple[int, ...]) -> None:
        n = len(self.path)
        s = self.session
        if s is not None:
            s.robot_path, s.check_report = self.path, self.report
            self.dirty = True
            if self.autosave:
                self.save()
        self.changed.emit(self.path, self.report)
        self._set_selection(tuple(i for i in selection if i < n))

    def save(self, path: RobotPath | None = None) -> str | None:
        """Save ``path`` (default: the current one) into the session atomically; returns the problem or None.

        Safe to call from a worker thread with a path taken in the GUI thread (paths are
        immutable). A failed save leaves the previous file as it was.
        """
        s = self.session
        if s is None:
            return None
        from thermoteach_app.core.robot.pathjson import save_robot_path

        target = self.path if path is None else path
        try:
            save_robot_path(s.robot_path_file, target)
        except (ValueError, OSError) as exc:
            self.save_problem = (
                f"edited path not saved ({exc}); {s.robot_path_file.name} keeps the last path that could be saved"
            )
            s.log(self.save_problem)
        else:
            self.save_problem = None
            self.saves += 1
        if target is self.path:
            self.dirty = False
        return self.save_problem

    def _autosave(self) -> None:
        self.save()

def with_robot(path: RobotPath, model: Any = None, tcp: Any = None) -> RobotPath:
    """The same TCP path for another arm or tool: the joints solved again (new IK branch).

    The taught poses of the tool stay where they are; only the flange (and so the joint
    solution and its checks) moves with a new TCP. ``None`` keeps the path's own.
    """
    from dataclasses import replace

    from thermoteach_app.core.robot.kinematics import get_model

    new_model = path.model if model is None else get_model(model)
    new_tcp = path.tcp if tcp is None else np.asarray(tcp, dtype=np.float64).reshape(6)
    if new_model.name == path.model.name and np.allclose(new_tcp, path.tcp, atol=1e-12):
        return path
    return replace(path, model=new_model, tcp=new_tcp, branch=None)


#: Export formats: name -> file suffix.
EXPORT_FORMATS = {"urscript": ".script", "json": ".json"}


def export_path(
    path: RobotPath,
    file: Any,
    fmt: str = "urscript",
    name: str | None = None,
    limits: Any = None,
    check_config: CheckConfig = DEFAULT_CHECKS,
) -> list[Any]:
    """Write a path that passes its checks as URScript or robot path JSON; returns the files written.

    A path that fails raises :class:`~thermoteach_app.core.robot.errors.PathCheckError`
    before anything is written. A URScript program longer than the controller takes is
    split into parts ``NAME.script``, ``NAME_2.script`` ... (see
    :func:`~thermoteach_app.core.robot.urscript.urscript_programs`). Every file is written
    atomically: a failed write leaves any earlier file as it was.
    """
    from pathlib import Path

    from thermoteach_app.core.fileio import write_text_atomic
    from thermoteach_app.core.robot.errors import PathCheckError
    from thermoteach_app.core.robot.pathjson import save_robot_path
    from thermoteach_app.core.robot.timing import DEFAULT_LIMITS
    from thermoteach_app.core.robot.urscript import urscript_programs

    if fmt not in EXPORT_FORMATS:
        raise ValueError(f"export format must be one of {', '.join(EXPORT_FORMATS)}, got {fmt!r}")
    lim = DEFAULT_LIMITS if limits is None else limits
    report = path.check(check_config)
    if not report.ok:
        raise PathCheckError(report)
    out = Path(file)
    if fmt == "json":
        save_robot_path(out, path, path.trajectory(lim), lim)
        return [out]
    programs = urscript_programs(path, name, lim, check_config=check_config)
    files = [out] + [out.with_name(f"{out.stem}_{i + 1}{out.suffix}") for i in range(1, len(programs))]
    for f, text in zip(files, programs, strict=True):
        write_text_atomic(f, text)
    return files
