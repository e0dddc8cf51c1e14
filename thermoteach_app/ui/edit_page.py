"""The Edit step: the take's robot path in 3D, its checks, and the editing tools with undo.

A view over a :class:`~thermoteach_app.core.teach_processing.EditModel` (the take) and a
:class:`~thermoteach_app.core.path_edit.PathEditSession` (the path under edit, set with
:meth:`EditPage.set_edit`). Every tool issues a core command
(:mod:`thermoteach_app.core.robot.editing`) through :func:`~thermoteach_app.ui.undo.push_edit`,
so each user action is one step of the page's ``QUndoStack`` (a held arrow key merges into
one); the core re-runs the checks and autosaves, and the view and the list of failing
waypoints follow the core's events.

Keys (in the 3D view or on the page): Left/Right nudge the selection along the path,
Up/Down across it (on the surface), PageUp/PageDown along the surface normal, by the step in
the toolbar (0.5 mm by default); Delete deletes, Esc clears the selection, Ctrl+Z /
Ctrl+Shift+Z undo and redo.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction, QKeyEvent, QKeySequence, QUndoStack
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QFrame,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QSplitter,
    QToolBar,
    QUndoView,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app.core.estimator.reasons import trace_fallback_note
from thermoteach_app.core.path_edit import DEFAULT_STEP_M, PathEditSession
from thermoteach_app.core.robot.errors import PathEditError
from thermoteach_app.core.robot.segments import describe_lift
from thermoteach_app.core.robot.timing import DEFAULT_LIMITS, RobotLimits
from thermoteach_app.core.teach_processing import EditModel
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.playback import PlaybackBar
from thermoteach_app.ui.undo import push_edit

EMPTY_TEXT = "No path yet: record a stroke on the Teach step (or File \N{RIGHTWARDS ARROW} Open session)."

#: Nudge keys: key -> (direction, sign). Left/Right along the path, Up/Down across it, PageUp/Down
#: along the normal.
NUDGE_KEYS = {
    Qt.Key.Key_Right: ("path", 1),
    Qt.Key.Key_Left: ("path", -1),
    Qt.Key.Key_Up: ("tangent", 1),
    Qt.Key.Key_Down: ("tangent", -1),
    Qt.Key.Key_PageUp: ("normal", 1),
    Qt.Key.Key_PageDown: ("normal", -1),
}


def summary_lines(model: EditModel, edit: PathEditSession | None = None) -> list[str]:
    """The take's figures, one line each (contact path, robot path, checks)."""
    r = model.result
    if r is None:
        return [EMPTY_TEXT]
    lines = []
    cp = r.contact_path
    if cp is not None:
        lines.append(f"Contact path: {len(cp)} points ({cp.method}), {len(cp.gaps)} frames without contact")
        note = trace_fallback_note(cp)
        if note is not None:
            lines.append(f"Warning: {note}")
    rp = edit.path if edit is not None else r.robot_path
    if rp is None:
        lines.append(f"Robot path: none \N{EM DASH} {r.problem}")
        return lines
    src = rp.source or {}
    outliers = len(src.get("outliers") or [])
    edited = f", {edit.editor.undo_count} edit(s)" if edit is not None and edit.editor.undo_count else ""
    lines.append(
        f"Robot path: {len(rp)} waypoints for a {rp.model.name.upper()}, {src.get('strokes', 1)} stroke(s), "
        f"{outliers} outlier(s) left out{edited}"
    )
    for lift in (src.get("lifts") or [])[:3]:
        lines.append(f"Lift-off {describe_lift(lift)}: was the finger lifted there?")
    report = edit.report if edit is not None else r.report
    if report is not None:
        if report.ok:
            lines.append(f"Checks: \N{CHECK MARK} {report.summary()}")
        else:
            lines.append(f"Checks: \N{BALLOT X} {len(report.failing_indices)} waypoint(s) fail")
    return lines


class EditPage(QWidget):
    """Summary and tools on top; the 3D view (if given) with its playback bar, and the side panel.

    Parameters
    ----------
    model:
        The take shown.
    view_factory:
        Builds the 3D view (``view_factory(model, parent)``), or None for no 3D view (the
        offscreen platform of the tests has no OpenGL).

    Signals
    -------
    waypoint_selected(int)
        A failing waypoint was selected in the list (-1: none).
    export_requested()
        The Export... button.
    """

    waypoint_selected = Signal(int)
    export_requested = Signal()

    def __init__(
        self,
        model: EditModel,
        parent: QWidget | None = None,
        view_factory: Callable[[EditModel, QWidget], QWidget] | None = None,
    ) -> None:
        super().__init__(parent)
        self.model = model
        self.edit: PathEditSession | None = None
        #: Limits the playback is timed with (the main window sets the robot settings' speed).
        self.limits: RobotLimits = DEFAULT_LIMITS
        self.undo_stack = QUndoStack(self)
        self.summary_label = QLabel(EMPTY_TEXT)
        self.summary_label.setObjectName("editSummary")
        self.summary_label.setWordWrap(True)
        self.summary_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message_label = QLabel("")
        self.message_label.setObjectName("pageNote")
        self.message_label.setWordWrap(True)
        self._make_tools()

        self.failures_title = QLabel("Failing waypoints")
        self.failures_title.setObjectName("paneTitle")
        self.failure_list = QListWidget()
        self.failure_list.setObjectName("failureList")
        self.failure_list.setWordWrap(True)
        self.failure_list.currentRowChanged.connect(self._on_row)
        self.selection_label = QLabel("Selection: none")
        self.selection_label.setWordWrap(True)
        history_title = QLabel("History (click a step to go back to it)")
        history_title.setObjectName("paneTitle")
        self.undo_view = QUndoView(self.undo_stack)
        self.undo_view.setEmptyLabel("planned path")
        self.undo_view.setObjectName("undoView")
        side = QFrame()
        side.setObjectName("sensorPane")
        side_layout = QVBoxLayout(side)
        side_layout.setContentsMargins(6, 6, 6, 6)
        side_layout.addWidget(self.failures_title)
        side_layout.addWidget(self.failure_list, 3)
        side_layout.addWidget(self.selection_label)
        side_layout.addWidget(history_title)
        side_layout.addWidget(self.undo_view, 2)

        self.view: QWidget | None = view_factory(model, self) if view_factory is not None else None
        self.playback = PlaybackBar(None)
        self.playback.pose.connect(self._on_playback_pose)
        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.setSpacing(2)
        if self.view is not None:
            left_layout.addWidget(self.view, 1)
            self.view.on_pick = self.pick  # type: ignore[attr-defined]
            self.view.on_key = self.handle_key  # type: ignore[attr-defined]
            self.view.on_drag = self.drag_to  # type: ignore[attr-defined]
        else:
            # Qt's offscreen platform has no OpenGL: say so, and what still works here
            notice = QLabel(
                "The 3D view needs an OpenGL display (a desktop session, or xvfb-run). "
                "The checks of every waypoint are listed on the right; the editing tools and keys work on "
                "the selection made there."
            )
            notice.setWordWrap(True)
            notice.setAlignment(Qt.AlignmentFlag.AlignCenter)
            notice.setObjectName("pageNote")
            left_layout.addWidget(notice, 1)
        left_layout.addWidget(self.playback)
        self.splitter = QSplitter(Qt.Orientation.Horizontal)
        self.splitter.addWidget(left)
        self.splitter.addWidget(side)
        self.splitter.setStretchFactor(0, 4)
        self.splitter.setStretchFactor(1, 1)
        self.splitter.setSizes([1200, 340])
        self.splitter.setChildrenCollapsible(False)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        layout.addWidget(self.summary_label)
        layout.addWidget(self.toolbar)
        layout.addWidget(self.splitter, 1)
        layout.addWidget(self.message_label)
        bind(self, model.changed, self.refresh)
        self.refresh()

    # -- construction --------------------------------------------------------------------
    def _make_tools(self) -> None:
        stack = self.undo_stack
        self.undo_action = stack.createUndoAction(self, "Undo")
        self.undo_action.setShortcuts([QKeySequence(QKeySequence.StandardKey.Undo)])
        self.redo_action = stack.createRedoAction(self, "Redo")
        self.redo_action.setShortcuts([QKeySequence("Ctrl+Shift+Z"), QKeySequence("Ctrl+Y")])
        for a in (self.undo_action, self.redo_action):
            a.setShortcutContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            self.addAction(a)
        self.undo_action.setToolTip("Undo the last edit (Ctrl+Z)")
        self.redo_action.setToolTip("Redo (Ctrl+Shift+Z)")
        bar = QToolBar("Edit tools")
        bar.setObjectName("editToolBar")
        bar.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextOnly)
        bar.addAction(self.undo_action)
        bar.addAction(self.redo_action)
        bar.addSeparator()
        bar.addWidget(QLabel(" Step "))
        self.step_box = QDoubleSpinBox()
        self.step_box.setObjectName("nudgeStep")
        self.step_box.setRange(0.05, 20.0)
        self.step_box.setDecimals(2)
        self.step_box.setSingleStep(0.1)
        self.step_box.setSuffix(" mm")
        self.step_box.setValue(DEFAULT_STEP_M * 1e3)
        self.step_box.setToolTip(
            "Nudge step: \N{LEFTWARDS ARROW}\N{RIGHTWARDS ARROW} along the path, \N{UPWARDS ARROW}"
            "\N{DOWNWARDS ARROW} across it, PageUp/PageDown along the surface normal"
        )
        self.step_box.valueChanged.connect(self._on_step)
        bar.addWidget(self.step_box)
        self.nudge_actions: dict[tuple[str, int], QAction] = {}
        for (direction, sign), text, tip in (
            (("path", -1), "\N{LEFTWARDS ARROW}", "back along the path (Left)"),
            (("path", 1), "\N{RIGHTWARDS ARROW}", "forward along the path (Right)"),
            (("tangent", 1), "\N{UPWARDS ARROW}", "across the path, to its left (Up)"),
            (("tangent", -1), "\N{DOWNWARDS ARROW}", "across the path, to its right (Down)"),
            (("normal", 1), "\N{UPWARDS ARROW} n", "out of the surface (PageUp)"),
            (("normal", -1), "\N{DOWNWARDS ARROW} n", "into the surface (PageDown)"),
        ):
            a = QAction(text, self)
            a.setToolTip(f"Nudge the selection one step {tip}")
            a.triggered.connect(lambda _=False, d=direction, s=sign: self.nudge(d, s))
            bar.addAction(a)
            self.nudge_actions[(direction, sign)] = a
        bar.addSeparator()
        self.tool_actions: dict[str, QAction] = {}
        for key, text, tip in (
            ("trim", "Trim", "Keep only the waypoints from the first to the last selected"),
            ("delete", "Delete", "Delete the selected waypoints (Del)"),
            ("insert", "Insert", "Insert a waypoint after the selected one, halfway to the next"),
            ("smooth", "Smooth", "Smooth the contact waypoints (moving average over 5, ends kept)"),
            (
                "resample",
                "Resample",
                "Resample the contact waypoints (0.5 mm chord tolerance, 10 mm at most)",
            ),
        ):
            a = QAction(text, self)
            a.setToolTip(tip)
            a.triggered.connect(lambda _=False, k=key: self.run_tool(k))
            bar.addAction(a)
            self.tool_actions[key] = a
        bar.addSeparator()
        self.box_action = QAction("Box select", self)
        self.box_action.setCheckable(True)
        self.box_action.setToolTip(
            "Drag a box to select waypoints (or hold Ctrl while dragging); Shift extends"
        )
        self.box_action.toggled.connect(self._on_box_mode)
        bar.addAction(self.box_action)
        bar.addSeparator()
        self.export_action = QAction("Export\N{HORIZONTAL ELLIPSIS}", self)
        self.export_action.setToolTip("Export the path as URScript or JSON")
        self.export_action.triggered.connect(self.export_requested.emit)
        bar.addAction(self.export_action)
        self.toolbar = bar

    # -- models ----------------------------------------------------------------------------
    def set_edit(self, edit: PathEditSession | None) -> None:
        """Edit ``edit`` (the take's path) from now on; the undo history starts empty."""
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
            unbind(self.edit.selection_changed, self._on_selection_changed)
        self.undo_stack.clear()
        self.edit = edit
        if edit is not None:
            edit.step_m = self.step_box.value() * 1e-3
            bind(self, edit.changed, self._on_path_changed)
            bind(self, edit.selection_changed, self._on_selection_changed)
        set_view_edit = getattr(self.view, "set_edit", None)
        if callable(set_view_edit):
            set_view_edit(edit)
        self.playback.trajectory_fn = None if edit is None else self._trajectory
        self.playback.invalidate()
        self.message_label.setText("")
        self.refresh()

    def _trajectory(self) -> Any:
        if self.edit is None:
            raise ValueError("no path")
        return self.edit.path.trajectory(self.limits)

    def disconnect_model(self) -> None:
        self.playback.stop()
        unbind(self.model.changed, self.refresh)
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
            unbind(self.edit.selection_changed, self._on_selection_changed)
        close = getattr(self.view, "close_view", None)
        if callable(close):
            close()

    def _on_path_changed(self, path: Any, report: Any) -> None:
        self.playback.invalidate()
        self.refresh()
        edit = self.edit
        if edit is not None and edit.save_problem:
            self.message_label.setText(f"\N{WARNING SIGN} {edit.save_problem}")

    def _on_selection_changed(self, selection: tuple[int, ...]) -> None:
        self._show_selection()

    def refresh(self) -> None:
        self.summary_label.setText("\n".join(summary_lines(self.model, self.edit)))
        failing = self.edit.failing() if self.edit is not None else self.model.failing_waypoints()
        current = self.failure_list.currentItem()
        keep = None if current is None else current.data(Qt.ItemDataRole.UserRole)
        self.failure_list.blockSignals(True)
        self.failure_list.clear()
        for index, reasons in failing:
            item = QListWidgetItem(f"waypoint {index}: {reasons}")
            item.setData(Qt.ItemDataRole.UserRole, index)
            item.setToolTip(reasons)
            self.failure_list.addItem(item)
            if index == keep:
                self.failure_list.setCurrentItem(item)
        self.failure_list.blockSignals(False)
        r = self.model.result
        has_path = self.edit is not None or (r is not None and r.robot_path is not None)
        if not has_path:
            self.failures_title.setText("Failing waypoints")
        elif not failing:
            self.failures_title.setText("Failing waypoints: none")
        else:
            self.failures_title.setText(f"Failing waypoints: {len(failing)}")
        editable = self.edit is not None
        for a in (*self.nudge_actions.values(), *self.tool_actions.values(), self.box_action):
            a.setEnabled(editable)
        self.export_action.setEnabled(editable)
        self._show_selection()

    def _show_selection(self) -> None:
        sel = () if self.edit is None else self.edit.selection
        if not sel:
            self.selection_label.setText("Selection: none (click a waypoint, or drag a box with Ctrl)")
        elif len(sel) == 1:
            self.selection_label.setText(f"Selection: waypoint {sel[0]}")
        else:
            self.selection_label.setText(f"Selection: {len(sel)} waypoints ({sel[0]}\N{EN DASH}{sel[-1]})")

    def _on_row(self, row: int) -> None:
        item = self.failure_list.item(row) if row >= 0 else None
        index = -1 if item is None else int(item.data(Qt.ItemDataRole.UserRole))
        if self.edit is not None:
            if index >= 0:
                self.edit.select([index])
        else:
            select = getattr(self.view, "select_waypoint", None)
            if callable(select):
                select(index)
        self.waypoint_selected.emit(index)

    # -- user actions ----------------------------------------------------------------------
    def pick(self, indices: list[int], extend: bool) -> None:
        """Waypoints picked in the 3D view (``extend``: Shift held)."""
        if self.edit is None:
            return
        if not indices and not extend:
            self.edit.clear_selection()
        else:
            self.edit.select(indices, extend=extend)

    def _on_step(self, value_mm: float) -> None:
        if self.edit is not None:
            self.edit.step_m = value_mm * 1e-3

    def _on_box_mode(self, on: bool) -> None:
        if self.view is not None:
            self.view.box_mode = on  # type: ignore[attr-defined]

    def _do(self, make: Callable[[], Any], merge_key: Any = None, repeat: bool = False) -> bool:
        edit = self.edit
        if edit is None:
            return False
        try:
            push_edit(self.undo_stack, edit, make(), merge_key, repeat)
        except PathEditError as exc:
            self.message_label.setText(f"\N{WARNING SIGN} {exc}")
            return False
        if edit.save_problem is None:
            now_failing = edit.report.failing_indices
            sel = [i for i in edit.selection if i in set(now_failing.tolist())]
            self.message_label.setText(
                "" if not sel else f"waypoint {sel[0]} now fails: " + dict(edit.failing()).get(sel[0], "")
            )
        return True

    def nudge(self, direction: str, sign: int, repeat: bool = False) -> bool:
        """Nudge the selection one step; ``repeat`` (a held key) merges into the previous nudge."""
        edit = self.edit
        if edit is None:
            return False
        key = (edit.selection, direction, sign, edit.step_m)
        return self._do(lambda: edit.nudge_command(direction, sign), merge_key=key, repeat=repeat)  # type: ignore[arg-type]

    def drag_to(self, index: int, target_m: Any, first: bool = True) -> bool:
        """Move the selection so that waypoint ``index`` lies on ``target_m`` (a drag in the view).

        The moves of one drag (``first`` False after the first) merge into one undo step.
        """
        edit = self.edit
        if edit is None:
            return False
        key = ("drag", edit.selection, int(index))
        return self._do(lambda: edit.move_command(index, target_m), merge_key=key, repeat=not first)

    def run_tool(self, name: str) -> bool:
        """Trim, delete, insert, smooth or resample (one undo step)."""
        edit = self.edit
        if edit is None:
            return False
        make = {
            "trim": edit.trim_command,
            "delete": edit.delete_command,
            "insert": edit.insert_command,
            "smooth": edit.smooth_command,
            "resample": edit.resample_command,
        }[name]
        return self._do(make)

    def handle_key(self, event: QKeyEvent) -> bool:
        """The editing keys; True when handled."""
        key = Qt.Key(event.key())
        mods = event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier
        if mods not in (Qt.KeyboardModifier.NoModifier,):
            return False
        if key in NUDGE_KEYS:
            direction, sign = NUDGE_KEYS[key]
            self.nudge(direction, sign, repeat=event.isAutoRepeat())
            return True
        if key in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            if not event.isAutoRepeat():
                self.run_tool("delete")
            return True
        if key == Qt.Key.Key_Escape and self.edit is not None and self.edit.selection:
            self.edit.clear_selection()
            return True
        return False

    def keyPressEvent(self, event: QKeyEvent) -> None:  # noqa: N802 - Qt override
        if not self.handle_key(event):
            super().keyPressEvent(event)

    def _on_playback_pose(self, q: Any) -> None:
        set_pose = getattr(self.view, "set_arm_pose", None)
        if callable(set_pose):
            set_pose(q)
