"""The QUndoStack side of the editor: one QUndoCommand per user action over a core edit.

The core's :class:`~thermoteach_app.core.path_edit.PathEditSession` does the edit and keeps
its own undo history; :class:`CoreEditCommand` mirrors one step of it on a ``QUndoStack``, so
that Ctrl+Z, the undo history view and the toolbar's Undo/Redo all go through Qt while the
work stays in core. The edit is executed *before* the push (a refused edit raises and pushes
nothing), so the command's first ``redo`` is a no-op. A held arrow key (auto-repeat) merges
into the previous nudge of the same selection and direction, as one undo step; the mouse
moves of one drag of waypoints in the 3D view merge the same way.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtGui import QUndoCommand, QUndoStack

from thermoteach_app.core.path_edit import PathEditSession
from thermoteach_app.core.robot.editing import EditCommand

#: QUndoCommand.id of nudges (commands with the same id may merge).
NUDGE_ID = 7101


class CoreEditCommand(QUndoCommand):
    """One undo step: a core edit already done on ``edit``.

    ``merge_key``: nudges carry (selection, direction, sign); ``repeat``: this one came from a
    held key and may fold into the previous step with the same key.
    """

    def __init__(
        self, edit: PathEditSession, command: EditCommand, merge_key: Any = None, repeat: bool = False
    ) -> None:
        super().__init__(describe(command, edit))
        self.edit = edit
        self.merge_key = merge_key
        self.repeat = repeat
        self.count = 1
        self._pushed = False

    def id(self) -> int:  # noqa: A003 - Qt's name
        return NUDGE_ID if self.merge_key is not None else -1

    def redo(self) -> None:
        if not self._pushed:  # the edit was done before the push
            self._pushed = True
            return
        self.edit.redo()

    def undo(self) -> None:
        self.edit.undo()

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 - Qt's name
        if not isinstance(other, CoreEditCommand) or not other.repeat or other.merge_key != self.merge_key:
            return False
        self.edit.merge_last()
        self.count += other.count
        if not self.text().startswith("drag"):  # a drag is one move however many mouse events
            base = self.text().split(" \N{MULTIPLICATION SIGN}")[0]
            self.setText(f"{base} \N{MULTIPLICATION SIGN}{self.count}")
        return True


def describe(command: EditCommand, edit: PathEditSession) -> str:
    """The undo history's text of a command, e.g. ``nudge 2 waypoints +path 0.5 mm``."""
    name = type(command).__name__.lower()
    if name == "nudge":
        n = len(command.indices)  # type: ignore[attr-defined]
        step = command.step_m * 1e3  # type: ignore[attr-defined]
        what = f"waypoint {command.indices[0]}" if n == 1 else f"{n} waypoints"  # type: ignore[attr-defined]
        return f"nudge {what} {command.direction} {step:+.2g} mm"  # type: ignore[attr-defined]
    if name == "delete":
        n = len(command.indices)  # type: ignore[attr-defined]
        return f"delete {n} waypoint{'s' if n > 1 else ''}"
    if name == "trim":
        return f"trim to waypoints {command.first}-{command.last}"  # type: ignore[attr-defined]
    if name == "insert":
        return f"insert waypoint {command.index}"  # type: ignore[attr-defined]
    if name == "move":
        n = len(command.indices)  # type: ignore[attr-defined]
        return f"drag waypoint {command.anchor}" + (f" and {n - 1} more" if n > 1 else "")  # type: ignore[attr-defined]
    return name


def push_edit(
    stack: QUndoStack, edit: PathEditSession, command: EditCommand, merge_key: Any = None, repeat: bool = False
) -> None:
    """Execute ``command`` on ``edit`` and push its undo step (raises PathEditError, nothing pushed)."""
    edit.execute(command)
    stack.push(CoreEditCommand(edit, command, merge_key, repeat))
