"""The wizard's 3D view: where the boards were held, relative to the 3D sensor and the cameras.

Draws a :class:`~thermoteach_app.core.calibration.poses3d.PoseScene`: the view pyramids of the
3D sensor (white) and, once the session is computed, of the RGB (green) and thermal (orange)
cameras, and every view's board as a translucent rectangle with its outline (the latest
captured in yellow). A gap in the pose set (no board near an image corner, all boards at one
distance or one tilt) shows as empty space in a pyramid. Every actor is made once; a refresh
replaces the arrays of its mesh (``copy_from``). 3D sensor frame, metres; the camera starts
behind and above the sensor.

On the simulated cell the board itself is drawn where it is now (solid, lit grey) with a handle
(pyvista's affine widget: arrows along the 3D sensor's axes move it, rings turn it about its
centre); a drag ends in :meth:`PoseView3D.enable_board_handle`'s callback with the new pose,
and the simulated sensors render the board there. A pyvistaqt ``QtInteractor``: it needs OpenGL (tests under Xvfb,
``gui3d``).
"""

from __future__ import annotations

import numpy as np
import pyvista as pv
from numpy.typing import NDArray
from PySide6.QtGui import QResizeEvent
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget
from pyvistaqt import QtInteractor

from thermoteach_app.core.calibration.poses3d import PoseScene
from thermoteach_app.core.geometry import Transform

FRUSTUM_RGB = {"sensor": (235, 235, 240), "rgb": (80, 210, 110), "thermal": (250, 150, 50)}
BOARD_RGB = (120, 160, 235)
LATEST_RGB = (255, 220, 40)
LIVE_RGB = (245, 245, 245)
BACKGROUND = ("#3a3e48", "#202227")


def _segments(seg: NDArray[np.float64]) -> pv.PolyData:
    """A line cell per (2, 3) segment of (K, 2, 3); none is a single hidden point."""
    s = np.asarray(seg, dtype=np.float64).reshape(-1, 2, 3)
    if not len(s):
        return pv.PolyData(np.zeros((1, 3)))
    pts = s.reshape(-1, 3)
    k = len(s)
    cells = np.c_[np.full(k, 2), np.arange(0, 2 * k, 2), np.arange(1, 2 * k, 2)]
    return pv.PolyData(pts, lines=cells.ravel())


def _quads(quads: list[NDArray[np.float64]]) -> pv.PolyData:
    """A polygon per (4, 3) outline; none is a single hidden point."""
    if not quads:
        return pv.PolyData(np.zeros((1, 3)))
    pts = np.vstack(quads)
    k = len(quads)
    faces = np.c_[np.full(k, 4), np.arange(4 * k).reshape(k, 4)]
    return pv.PolyData(pts, faces=faces.ravel())


def _outlines(quads: list[NDArray[np.float64]]) -> pv.PolyData:
    segs = [np.stack([q, np.roll(q, -1, axis=0)], axis=1) for q in quads]
    return _segments(np.concatenate(segs) if segs else np.zeros((0, 2, 3)))


class PoseView3D(QWidget):
    """The board poses and camera pyramids of a calibration session (see the module docstring)."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._closed = False
        self._framed: object = None
        self.scene: PoseScene | None = None
        self.caption = QLabel("no views yet")
        self.caption.setObjectName("paneInfo")
        self.caption.setWordWrap(True)
        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        p = self.plotter
        self.frustums = {name: _segments(np.zeros((0, 2, 3))) for name in FRUSTUM_RGB}
        self.frustum_actors = {
            name: p.add_mesh(mesh, color=FRUSTUM_RGB[name], line_width=2, name=f"frustum-{name}")
            for name, mesh in self.frustums.items()
        }
        self.boards = _quads([])
        self.board_actor = p.add_mesh(self.boards, color=BOARD_RGB, opacity=0.25, name="boards")
        self.board_lines = _segments(np.zeros((0, 2, 3)))
        self.board_line_actor = p.add_mesh(
            self.board_lines, color=BOARD_RGB, line_width=1, name="board-lines"
        )
        self.latest = _segments(np.zeros((0, 2, 3)))
        self.latest_actor = p.add_mesh(self.latest, color=LATEST_RGB, line_width=3, name="latest")
        for actor in (
            *self.frustum_actors.values(),
            self.board_actor,
            self.board_line_actor,
            self.latest_actor,
        ):
            actor.visibility = False
        # the board where it is now (simulated cell), in its own frame, placed by its user matrix
        self.live_board: pv.PolyData | None = None
        self.live_actor: pv.Actor | None = None
        self.handle = None
        self._on_moved = None
        self._live_pose: NDArray[np.float64] | None = None
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(2)
        layout.addWidget(self.plotter.interactor, 1)
        layout.addWidget(self.caption)

    def show_scene(self, scene: PoseScene, latest: str | None = None) -> None:
        """Draw ``scene``; ``latest``: the view id drawn in yellow (the one just taken)."""
        if self._closed:
            return
        self.scene = scene
        for name, mesh in self.frustums.items():
            seg = scene.frustums.get(name)
            mesh.copy_from(_segments(seg if seg is not None else np.zeros((0, 2, 3))))
            self.frustum_actors[name].visibility = seg is not None
        quads = list(scene.boards.values())
        self.boards.copy_from(_quads(quads))
        self.board_lines.copy_from(_outlines(quads))
        self.board_actor.visibility = self.board_line_actor.visibility = bool(quads)
        last = scene.boards.get(latest) if latest is not None else None
        self.latest.copy_from(_outlines([last] if last is not None else []))
        self.latest_actor.visibility = last is not None
        cams = ", ".join(n for n in ("sensor", "rgb", "thermal") if n in scene.frustums)
        self.caption.setText(
            f"{len(quads)} board pose(s) seen by the 3D sensor \N{MIDDLE DOT} view pyramids: {cams}"
            + ("" if "rgb" in scene.frustums else " (RGB and thermal once computed)")
        )
        # framed again when what is drawn changes in kind (the first board, the computed
        # cameras), not on every view: the technician's own camera stays otherwise
        key = (bool(quads), tuple(sorted(scene.frustums)))
        if key != self._framed and len(scene.points):
            self.reset_camera()
            self._framed = key
        self.plotter.render()

    def enable_board_handle(self, outline_board_m: NDArray[np.float64], on_moved) -> None:
        """Draw the live board and let the mouse move it.

        ``outline_board_m``: (4, 3) the board's outline in its own frame (m);
        ``on_moved(T_sensor_board)`` is called with the new pose when a drag ends.
        """
        if self._closed or self.live_actor is not None:
            return
        self.live_board = _quads([np.asarray(outline_board_m, dtype=np.float64)])
        self.live_actor = self.plotter.add_mesh(
            self.live_board, color=LIVE_RGB, opacity=0.85, show_edges=True, line_width=2, name="live-board"
        )
        self.live_actor.visibility = False
        self._on_moved = on_moved

    def show_live_board(self, T_sensor_board: Transform) -> None:  # noqa: N803
        """Put the live board at ``T_sensor_board`` (the handle follows it, unless it is being dragged)."""
        if self._closed or self.live_actor is None:
            return
        m = np.asarray(T_sensor_board.matrix, dtype=np.float64)
        if self._live_pose is not None and np.array_equal(m, self._live_pose):
            return
        self._live_pose = m.copy()
        self.live_actor.user_matrix = m
        self.live_actor.visibility = True
        self._place_handle()
        self.plotter.render()

    def _place_handle(self) -> None:
        """(Re)make the affine widget at the live board's centre (its state holds the pose it started from)."""
        if self.handle is not None:
            self.handle.remove()
        centre = self._live_pose[:3, :3] @ self.live_board.points.mean(axis=0) + self._live_pose[:3, 3]
        self.handle = self.plotter.add_affine_transform_widget(
            self.live_actor, origin=tuple(centre), scale=0.6, release_callback=self.board_released
        )

    def board_released(self, user_matrix: NDArray[np.float64]) -> None:
        """A drag of the handle ended: the new pose goes to the callback, the handle moves with the board."""
        m = np.array(user_matrix, dtype=np.float64)
        self._live_pose = m.copy()
        self._place_handle()
        if self._on_moved is not None:
            self._on_moved(Transform(m, "board", "sensor"))
        self.plotter.render()

    def reset_camera(self) -> None:
        """From behind, above and beside the 3D sensor, the whole scene in view (y down in the sensor frame).

        The camera is placed by hand (the bounding sphere at the narrower of the pane's two
        view angles): VTK's own reset fits the vertical angle only and crops a tall, narrow pane.
        """
        pts = self.scene.points if self.scene is not None else np.zeros((0, 3))
        if not len(pts):
            return
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.05)
        widget = self.plotter.interactor
        aspect = max(widget.width(), 1) / max(widget.height(), 1)
        vfov = np.radians(self.plotter.camera.view_angle)
        hfov = 2.0 * np.arctan(np.tan(vfov / 2.0) * aspect)
        distance = 1.05 * radius / np.sin(min(vfov, hfov) / 2.0)
        direction = np.array([0.35, -0.5, -0.8])
        direction /= np.linalg.norm(direction)
        self.plotter.camera_position = [tuple(centre + distance * direction), tuple(centre), (0.0, -1.0, 0.0)]
        self.plotter.renderer.ResetCameraClippingRange()

    def resizeEvent(self, event: QResizeEvent) -> None:  # noqa: N802 - Qt override
        super().resizeEvent(event)
        if self.scene is not None and not self._closed and len(self.scene.points):
            self.reset_camera()  # the framing depends on the pane's shape
            self.plotter.render()

    def close_view(self) -> None:
        """Release the render window (call before the widget goes)."""
        if not self._closed:
            self._closed = True
            if self.handle is not None:
                self.handle.remove()
                self.handle = None
            self.plotter.close()
