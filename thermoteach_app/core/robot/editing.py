"""Undoable edit operations on a :class:`RobotPath`, for the 3D editor (Qt-free).

Each operation is a frozen command object whose ``apply(path)`` returns a new path or raises
:class:`PathEditError` saying why it cannot. :class:`PathEditor` runs commands, refuses one that
would make a passing path fail its checks, keeps the undo/redo stacks and emits ``changed``
(a psygnal signal) with the new path after every change. A Qt UI wraps ``execute``/``undo``/
``redo`` in a QUndoStack; the model itself stays synchronous and GUI-free.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal
from scipy.spatial.transform import Rotation, Slerp

from thermoteach_app.core.robot.checks import DEFAULT_CHECKS, CheckConfig, CheckReport
from thermoteach_app.core.robot.errors import PathEditError
from thermoteach_app.core.robot.interpolate import resample, smooth_series
from thermoteach_app.core.robot.path import CONTACT, RobotPath

NudgeDirection = Literal["tangent", "path", "normal"]


class EditCommand(Protocol):
    """An edit: ``apply`` returns the edited path (never changes its argument)."""

    description: str

    def apply(self, path: RobotPath) -> RobotPath: ...


def _indices(path: RobotPath, indices: tuple[int, ...]) -> NDArray[np.int64]:
    idx = np.asarray(indices, dtype=np.int64).reshape(-1)
    if idx.size == 0:
        raise PathEditError("no waypoints selected")
    if np.any((idx < 0) | (idx >= len(path))):
        raise PathEditError(f"waypoint index out of range 0..{len(path) - 1}: {idx.tolist()}")
    return np.unique(idx)


def _keep(path: RobotPath, mask: NDArray[np.bool_]) -> RobotPath:
    if mask.sum() < 2:
        raise PathEditError(f"the path would keep {int(mask.sum())} waypoint(s); it needs at least 2")
    return path.with_waypoints(
        path.positions_m[mask], path.rotations[mask], path.kinds[mask], dwell_s=path.dwell_s[mask]
    )


def _contact_span(path: RobotPath) -> tuple[int, int]:
    idx = np.flatnonzero(path.kinds == CONTACT)
    if idx.size < 2:
        raise PathEditError("the path has fewer than 2 contact waypoints")
    return int(idx[0]), int(idx[-1]) + 1


@dataclass(frozen=True)
class Trim:
    """Keep waypoints ``first`` to ``last`` (inclusive) and cut the rest."""

    first: int
    last: int
    description: str = "trim"

    def apply(self, path: RobotPath) -> RobotPath:
        if not 0 <= self.first < self.last < len(path):
            raise PathEditError(f"trim range {self.first}..{self.last} is not inside 0..{len(path) - 1}")
        mask = np.zeros(len(path), dtype=bool)
        mask[self.first : self.last + 1] = True
        return _keep(path, mask)


@dataclass(frozen=True)
class Delete:
    """Delete the waypoints at ``indices`` (a range or any selection)."""

    indices: tuple[int, ...]
    description: str = "delete"

    def apply(self, path: RobotPath) -> RobotPath:
        mask = np.ones(len(path), dtype=bool)
        mask[_indices(path, self.indices)] = False
        return _keep(path, mask)


def nudge_directions(path: RobotPath) -> dict[str, NDArray[np.float64]]:
    """(N, 3) unit directions per waypoint: ``path`` (travel), ``tangent`` (sideways), ``normal``.

    ``normal`` points out of the surface (minus the tool axis); ``path`` is the direction of
    travel projected onto the tangent plane; ``tangent`` = normal x path (to the left of travel
    seen from outside the surface).
    """
    normal = -path.tool_axes
    if len(path) >= 2:
        travel = np.gradient(path.positions_m, axis=0)
    else:
        travel = path.rotations[:, :, 0].copy()
    travel -= np.sum(travel * normal, axis=1, keepdims=True) * normal
    norm = np.linalg.norm(travel, axis=1)
    weak = norm < 1e-9
    travel[weak] = path.rotations[weak, :, 0]
    travel /= np.linalg.norm(travel, axis=1, keepdims=True)
    return {"path": travel, "tangent": np.cross(normal, travel), "normal": normal}


@dataclass(frozen=True)
class Nudge:
    """Move waypoints by ``step_m`` metres along a local direction (see :func:`nudge_directions`)."""

    indices: tuple[int, ...]
    direction: NudgeDirection
    step_m: float
    description: str = "nudge"

    def apply(self, path: RobotPath) -> RobotPath:
        idx = _indices(path, self.indices)
        dirs = nudge_directions(path)
        if self.direction not in dirs:
            raise PathEditError(f"unknown nudge direction {self.direction!r}; use tangent, path or normal")
        if not np.isfinite(self.step_m) or abs(self.step_m) > 0.1:
            raise PathEditError(f"nudge step {self.step_m} m is not a finite step of at most 0.1 m")
        pos = path.positions_m.copy()
        pos[idx] += self.step_m * dirs[self.direction][idx]
        return path.with_waypoints(pos, path.rotations, path.kinds, dwell_s=path.dwell_s)


@dataclass(frozen=True)
class Move:
    """Move waypoints by one offset that puts waypoint ``anchor`` on ``target_m`` (a drag in the 3D view).

    The orientations are kept (the planner's tool axis along the surface normal changes little
    over a drag along the surface; the checks say when it does not fit any more). Metres, the
    path's frame.
    """

    indices: tuple[int, ...]
    anchor: int
    target_m: tuple[float, float, float]
    description: str = "drag"

    def apply(self, path: RobotPath) -> RobotPath:
        idx = _indices(path, self.indices)
        if self.anchor not in idx:
            raise PathEditError(f"drag: waypoint {self.anchor} is not among the selected ones")
        target = np.asarray(self.target_m, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(target)):
            raise PathEditError("drag: the target position must be finite")
        offset = target - path.positions_m[self.anchor]
        if float(np.linalg.norm(offset)) > 0.5:
            raise PathEditError(f"drag: a move of {np.linalg.norm(offset):.3f} m is not a drag (at most 0.5 m)")
        pos = path.positions_m.copy()
        pos[idx] += offset
        return path.with_waypoints(pos, path.rotations, path.kinds, dwell_s=path.dwell_s)


@dataclass(frozen=True)
class Insert:
    """Insert a waypoint before ``index`` (``len(path)`` appends).

    The orientation is slerped between the neighbours at the new point's relative position (or
    copied from the one neighbour at an end), unless ``rotation`` is given; the kind is the
    neighbours' (contact if they differ).
    """

    index: int
    position_m: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...] | None = None
    description: str = "insert"

    def apply(self, path: RobotPath) -> RobotPath:
        n = len(path)
        if not 0 <= self.index <= n:
            raise PathEditError(f"insert index {self.index} is not inside 0..{n}")
        p = np.asarray(self.position_m, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(p)):
            raise PathEditError("inserted position must be finite")
        a, b = max(self.index - 1, 0), min(self.index, n - 1)
        if self.rotation is not None:
            r = np.asarray(self.rotation, dtype=np.float64).reshape(3, 3)
        elif a == b:
            r = path.rotations[a]
        else:
            pa, pb = path.positions_m[a], path.positions_m[b]
            seg = pb - pa
            t = float(np.clip(np.dot(p - pa, seg) / max(np.dot(seg, seg), 1e-18), 0.0, 1.0))
            r = Slerp([0.0, 1.0], Rotation.from_matrix(np.array(path.rotations[[a, b]])))([t]).as_matrix()[0]
        kind = path.kinds[a] if path.kinds[a] == path.kinds[b] else CONTACT
        return path.with_waypoints(
            np.insert(path.positions_m, self.index, p, axis=0),
            np.insert(path.rotations, self.index, r, axis=0),
            np.insert(path.kinds, self.index, kind),
        )


@dataclass(frozen=True)
class Smooth:
    """Moving-average smoothing of the contact waypoints' positions; their end points stay."""

    window: int = 5
    description: str = "smooth"

    def apply(self, path: RobotPath) -> RobotPath:
        if self.window < 3:
            raise PathEditError(f"smoothing window must be at least 3 waypoints, got {self.window}")
        a, b = _contact_span(path)
        pos = path.positions_m.copy()
        pos[a:b] = smooth_series(pos[a:b], self.window)
        return path.with_waypoints(pos, path.rotations, path.kinds, dwell_s=path.dwell_s)


@dataclass(frozen=True)
class Resample:
    """Resample the contact waypoints by chord tolerance or fixed spacing (approach/retreat kept).

    ``max_spacing_m`` bounds the step with the tolerance, as in the planner (10 mm).
    """

    chord_tolerance_m: float | None = 0.5e-3
    spacing_m: float | None = None
    max_spacing_m: float | None = 0.01
    description: str = "resample"

    def apply(self, path: RobotPath) -> RobotPath:
        a, b = _contact_span(path)
        try:
            pos, rot = resample(
                path.positions_m[a:b],
                path.rotations[a:b],
                self.chord_tolerance_m,
                self.spacing_m,
                max_spacing_m=self.max_spacing_m,
            )
        except ValueError as exc:
            raise PathEditError(str(exc)) from None
        kinds = np.concatenate([path.kinds[:a], np.full(len(pos), CONTACT, np.int8), path.kinds[b:]])
        return path.with_waypoints(
            np.concatenate([path.positions_m[:a], pos, path.positions_m[b:]]),
            np.concatenate([path.rotations[:a], rot, path.rotations[b:]]),
            kinds,
        )


@dataclass(frozen=True)
class Composite:
    """Several commands applied in order as one edit (a held arrow key's nudges, merged)."""

    commands: tuple[EditCommand, ...]
    description: str = "edit"

    def apply(self, path: RobotPath) -> RobotPath:
        for command in self.commands:
            path = command.apply(path)
        return path


class PathEditor:
    """Runs edit commands on a path with undo and redo.

    Parameters
    ----------
    path:
        The initial path.
    check_config:
        Thresholds of the checks an edit must not break.
    refuse_failing:
        Refuse an edit that makes a passing path fail its checks (True). False lets the edit
        through and only reports: an interactive editor shows the failing waypoints in red
        and export and run refuse the path until it passes again.

    Signals
    -------
    changed(RobotPath):
        Emitted after every execute, undo and redo with the current path.
    """

    changed = Signal(object)

    def __init__(
        self, path: RobotPath, check_config: CheckConfig = DEFAULT_CHECKS, refuse_failing: bool = True
    ) -> None:
        self._path = path
        self._config = check_config
        self.refuse_failing = refuse_failing
        self._report = path.check(check_config)
        self._undo: list[tuple[EditCommand, RobotPath, CheckReport]] = []
        self._redo: list[tuple[EditCommand, RobotPath, CheckReport]] = []

    @property
    def path(self) -> RobotPath:
        return self._path

    @property
    def report(self) -> CheckReport:
        """The check report of the current path."""
        return self._report

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def execute(self, command: EditCommand) -> RobotPath:
        """Apply ``command``; raises :class:`PathEditError` (path unchanged) if it is refused.

        A command is refused if the current path passes its checks and the edited one does
        not (unless ``refuse_failing`` is off); on a path that already fails, edits are allowed
        so that the user can repair it.
        """
        new = command.apply(self._path)
        report = new.check(self._config)
        if self.refuse_failing and self._report.ok and not report.ok:
            raise PathEditError(f"{command.description} refused: {report.summary()}")
        self._undo.append((command, self._path, self._report))
        self._redo.clear()
        self._set(new, report)
        return new

    def merge_last(self) -> None:
        """Fold the last two edits into one undo step (their commands as a :class:`Composite`).

        Undo then goes back to the path before the first of them. Only right after an
        :meth:`execute` (nothing to redo); emits nothing, since the path does not change.
        """
        if len(self._undo) < 2 or self._redo:
            raise PathEditError("merge needs two edits done and nothing to redo")
        second, _, _ = self._undo.pop()
        first, before, before_report = self._undo.pop()
        parts = [*(first.commands if isinstance(first, Composite) else (first,)), second]
        merged = Composite(tuple(parts), description=second.description)
        self._undo.append((merged, before, before_report))

    @property
    def undo_count(self) -> int:
        """Edits that can be undone (one per undo step)."""
        return len(self._undo)

    def undo(self) -> RobotPath:
        if not self._undo:
            raise PathEditError("nothing to undo")
        command, old, old_report = self._undo.pop()
        self._redo.append((command, self._path, self._report))
        self._set(old, old_report)
        return old

    def redo(self) -> RobotPath:
        if not self._redo:
            raise PathEditError("nothing to redo")
        command, new, new_report = self._redo.pop()
        self._undo.append((command, self._path, self._report))
        self._set(new, new_report)
        return new

    def _set(self, path: RobotPath, report: CheckReport) -> None:
        self._path, self._report = path, report
        self.changed.emit(path)
