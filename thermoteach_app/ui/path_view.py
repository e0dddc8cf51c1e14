"""The 3D view of a take: the object cloud with its heat trace, the contact points, the robot path and the arm.

A view over a :class:`~thermoteach_app.core.teach_processing.EditModel` (the take: cloud and
contact points) and, once one is set, a :class:`~thermoteach_app.core.path_edit.PathEditSession`
(the robot path under edit, its checks and its selection). It contains a pyvistaqt
``QtInteractor`` (composition, as pyvistaqt documents it). Every actor is made once; a change
only replaces the arrays of the existing meshes (``copy_from``) and the mappers' scalar
ranges, so nothing is rebuilt per edit, and an edit redraws only the path layer (the cloud's
arrays are left alone). Everything is in the robot base frame, in metres.

* object points of the last frame of contact, coloured by temperature (inferno, bar in C);
* contact points (the raw contact path) coloured by the estimator's confidence (cividis, 0 to
  1, with a bar: unlike the waypoints' green and red);
* the robot path as a line with a short tool-axis segment at every waypoint (the tool's
  direction), its waypoints green where they pass every check and red where one fails, the
  failing ones as large red spheres (hover one for its reasons; they are also listed beside the
  view, see :mod:`thermoteach_app.ui.edit_page`);
* the selected waypoints as larger yellow markers;
* the arm (:mod:`thermoteach_app.core.robot.arm_geometry`: links as tubes from its DH
  parameters, joints as spheres), posed by :meth:`PathView3D.set_arm_pose`.

Picking (when ``editable``): a click selects the nearest waypoint, Ctrl-drag (or drag in box
mode) selects the waypoints in a rubber band, Shift extends; a drag that starts on a waypoint
moves it (and the rest of the selection with it) to the object point under the pointer
(``on_drag``: the page turns it into a core move, one undo step per drag); the view only reports the picked
indices to ``on_pick`` (the page turns them into core selection). Keys pressed in the view go
to ``on_key`` first (the page's nudges). The interactor does not work on the offscreen
platform (no OpenGL context): tests of this view run under Xvfb (``gui3d`` marker).

While the camera moves (VTK's start and end of an interaction) and for ``STILL_DELAY_MS``
after an edit, the cloud is drawn from every k-th of its points, at most
``INTERACTIVE_POINTS`` of them (a level of detail, as ParaView and VTK's LOD actors do); the
whole cloud is drawn again once the view is still. With software OpenGL (Mesa llvmpipe, no GPU)
drawing 300k points takes about a quarter of a second, and an orbit or a held arrow key would
otherwise lag behind the hand.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, QObject, QPoint, QRect, QSize, Qt, QTimer
from PySide6.QtGui import QKeyEvent, QMouseEvent
from PySide6.QtWidgets import QCheckBox, QHBoxLayout, QLabel, QRubberBand, QToolTip, QVBoxLayout, QWidget
from pyvistaqt import QtInteractor

from thermoteach_app.core.path_edit import PathEditSession, failing_reasons
from thermoteach_app.core.robot.arm_geometry import arm_points, link_radius_m
from thermoteach_app.core.teach_processing import EditModel, EditScene
from thermoteach_app.ui import picking
from thermoteach_app.ui.binding import bind, unbind

PASS_RGB = (60, 200, 90)
FAIL_RGB = (235, 60, 50)
SELECTED_RGB = (255, 220, 40)
ARM_RGB = (150, 170, 200)
TOOL_RGB = (230, 230, 235)
#: A mid-grey gradient: inferno's dark (ambient) end must stand out from the background.
BACKGROUND = ("#6b7080", "#2e3138")
#: Scalar bar titles (also the point-data names the mappers colour by).
TEMPERATURE = "temperature (\N{DEGREE SIGN}C)"
CONFIDENCE = "contact confidence"
#: Length of the tool-axis segments drawn at the waypoints (m): 12 mm, clear of the 4 mm spacing.
AXIS_LENGTH_M = 0.012
#: A click is a press and release closer than this (px); farther is a camera drag.
CLICK_SLOP_PX = 5
#: Points of the cloud drawn while the view moves (the whole cloud when it is still).
INTERACTIVE_POINTS = 30_000
#: After an edit, the whole cloud is drawn again once no edit came for this long (ms).
STILL_DELAY_MS = 300


def _points(xyz: np.ndarray) -> pv.PolyData:
    """A point cloud with one vertex cell per point.

    An empty array gives one point at the origin: a VTK mapper needs a point to keep its
    arrays, and the caller hides the actor whenever its data is empty.
    """
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0:
        p = np.zeros((1, 3))
    return pv.PolyData(p)


def _polyline(xyz: np.ndarray) -> pv.PolyData:
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] < 2:
        return pv.PolyData(np.zeros((1, 3)))
    return pv.lines_from_points(p)


def _segments(starts: np.ndarray, ends: np.ndarray) -> pv.PolyData:
    """One line cell per (start, end) pair."""
    a = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    if not len(a):
        return pv.PolyData(np.zeros((1, 3)))
    pts = np.empty((2 * len(a), 3))
    pts[0::2], pts[1::2] = a, np.asarray(ends, dtype=np.float64).reshape(-1, 3)
    cells = np.c_[np.full(len(a), 2), np.arange(0, 2 * len(a), 2), np.arange(1, 2 * len(a), 2)]
    return pv.PolyData(pts, lines=cells.ravel())


class PathView3D(QWidget):
    """The 3D view of a take; ``select_waypoint(i)`` highlights a waypoint (-1: none).

    Parameters
    ----------
    model:
        The take shown; the view redraws everything on its ``changed``.
    parent:
        Qt parent.
    editable:
        Pick waypoints with the mouse (the Edit step); False for the Run step's view.
    """

    def __init__(self, model: EditModel, parent: QWidget | None = None, editable: bool = True) -> None:
        super().__init__(parent)
        self.model = model
        self.edit: PathEditSession | None = None
        self.editable = editable
        #: Called with (indices, extend) when waypoints are picked; set by the page.
        self.on_pick: Callable[[list[int], bool], None] | None = None
        #: Called with each key event in the view; True: handled (not passed to VTK).
        self.on_key: Callable[[QKeyEvent], bool] | None = None
        #: Called with (waypoint, surface point (3,) m, first) while a waypoint is dragged.
        self.on_drag: Callable[[int, np.ndarray, bool], None] | None = None
        self.box_mode = False
        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        #: Which layers are shown (the check boxes above the view).
        self.layers = {"object": True, "contacts": True, "path": True, "robot": False}
        self.layer_boxes: dict[str, QCheckBox] = {}
        bar_row = QHBoxLayout()
        bar_row.setContentsMargins(4, 2, 4, 2)
        bar_row.addWidget(QLabel("Show"))
        for key, text in (
            ("object", "Object (temperature)"),
            ("contacts", "Contact points"),
            ("path", "Robot path"),
            ("robot", "Robot"),
        ):
            box = QCheckBox(text)
            box.setChecked(self.layers[key])
            box.toggled.connect(lambda on, k=key: self.set_layer(k, on))
            self.layer_boxes[key] = box
            bar_row.addWidget(box)
        bar_row.addStretch(1)
        self.hint_label = QLabel(
            "click: select \N{MIDDLE DOT} Shift: extend \N{MIDDLE DOT} Ctrl-drag: box" if editable else ""
        )
        self.hint_label.setObjectName("pageNote")
        bar_row.addWidget(self.hint_label)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        layout.addLayout(bar_row)
        layout.addWidget(self.plotter.interactor, 1)
        self.selected = -1
        self._selection: tuple[int, ...] = ()
        self._closed = False
        self._press: QPoint | None = None
        self._band_origin: QPoint | None = None
        #: The waypoint being dragged and whether it has moved yet.
        self._drag: int | None = None
        self._dragged = False
        self._band = QRubberBand(QRubberBand.Shape.Rectangle, self.plotter.interactor)
        self._arm_q: np.ndarray | None = None

        self.cloud = _points(np.zeros((0, 3)))
        self.cloud.point_data[TEMPERATURE] = np.zeros(self.cloud.n_points)
        self.contacts = _points(np.zeros((0, 3)))
        self.contacts.point_data[CONFIDENCE] = np.zeros(self.contacts.n_points)
        self.path_line = _polyline(np.zeros((0, 3)))
        self.waypoints = _points(np.zeros((0, 3)))
        self.waypoints.point_data["colour"] = np.zeros((1, 3), dtype=np.uint8)
        self.axes_mesh = _segments(np.zeros((0, 3)), np.zeros((0, 3)))
        self.marker = _points(np.zeros((0, 3)))
        self.arm_line = _polyline(np.zeros((0, 3)))
        self.arm_tube = _polyline(np.zeros((0, 3)))
        self.arm_joints = _points(np.zeros((0, 3)))
        self.tool_tube = _polyline(np.zeros((0, 3)))
        bar = dict(color="#dfe1e6", title_font_size=12, label_font_size=11, n_labels=5, fmt="%.1f")
        p = self.plotter
        cloud_style: dict[str, Any] = dict(
            scalars=TEMPERATURE, cmap="inferno", point_size=4, render_points_as_spheres=False
        )
        self.cloud_actor = p.add_mesh(
            self.cloud,
            **cloud_style,
            scalar_bar_args={
                **bar,
                "title": TEMPERATURE,
                "vertical": True,
                "position_x": 0.88,
                "position_y": 0.06,
                "width": 0.07,
                "height": 0.36,
            },
            name="cloud",
        )
        # the cloud's level of detail while the view moves: every k-th point, no bar of its own
        self.cloud_lod = _points(np.zeros((0, 3)))
        self.cloud_lod.point_data[TEMPERATURE] = np.zeros(self.cloud_lod.n_points)
        self.cloud_lod_actor = p.add_mesh(
            self.cloud_lod, **cloud_style, show_scalar_bar=False, name="cloud_lod"
        )
        self.cloud_lod_actor.visibility = False
        self.contact_actor = p.add_mesh(
            self.contacts,
            scalars=CONFIDENCE,
            cmap="cividis",
            clim=(0.0, 1.0),
            point_size=8,
            render_points_as_spheres=True,
            scalar_bar_args={
                **bar,
                "title": CONFIDENCE,
                "fmt": "%.2f",
                "vertical": True,
                "position_x": 0.88,
                "position_y": 0.53,
                "width": 0.07,
                "height": 0.36,
            },
            name="contacts",
        )
        self.path_line.point_data["colour"] = np.zeros((self.path_line.n_points, 3), dtype=np.uint8)
        # the path as a thick line coloured by the checks (visible between the contact points it
        # passes through), its waypoints as small spheres, the failing ones as large red spheres
        self.line_actor = p.add_mesh(
            self.path_line, scalars="colour", rgb=True, line_width=6, render_lines_as_tubes=True, name="path"
        )
        self.axes_actor = p.add_mesh(self.axes_mesh, color=TOOL_RGB, line_width=2, name="tool_axes")
        self.waypoint_actor = p.add_mesh(
            self.waypoints,
            scalars="colour",
            rgb=True,
            point_size=7,
            render_points_as_spheres=True,
            name="waypoints",
        )
        self.failing = _points(np.zeros((0, 3)))
        self.failing_actor = p.add_mesh(
            self.failing, color=FAIL_RGB, point_size=16, render_points_as_spheres=True, name="failing"
        )
        self.marker_actor = p.add_mesh(
            self.marker, color=SELECTED_RGB, point_size=18, render_points_as_spheres=True, name="selected"
        )
        self.arm_actor = p.add_mesh(
            self.arm_tube, color=ARM_RGB, smooth_shading=True, specular=0.3, name="arm"
        )
        self.arm_joint_actor = p.add_mesh(
            self.arm_joints, color="#3c4150", point_size=22, render_points_as_spheres=True, name="arm_joints"
        )
        self.tool_actor = p.add_mesh(self.tool_tube, color=TOOL_RGB, smooth_shading=True, name="tool")
        for a in (self.arm_actor, self.arm_joint_actor, self.tool_actor):
            a.visibility = False
        p.add_axes(color="#dfe1e6")
        #: the view is moving (an interaction, or an edit less than STILL_DELAY_MS ago)
        self.interacting = False
        self._still = QTimer(self)
        self._still.setSingleShot(True)
        self._still.setInterval(STILL_DELAY_MS)
        self._still.timeout.connect(self.end_interaction)
        iren = self.plotter.iren
        if iren is not None:
            iren.add_observer("StartInteractionEvent", lambda *_: self.begin_interaction())
            iren.add_observer("EndInteractionEvent", lambda *_: self.end_interaction())
        self._actors = (
            self.cloud_actor,
            self.cloud_lod_actor,
            self.contact_actor,
            self.line_actor,
            self.axes_actor,
            self.waypoint_actor,
            self.failing_actor,
            self.marker_actor,
            self.arm_actor,
            self.arm_joint_actor,
            self.tool_actor,
        )
        self.plotter.interactor.installEventFilter(self)
        self.plotter.interactor.setMouseTracking(True)
        bind(self, model.changed, self._on_model_changed)
        self.refresh()

    # -- model -> actors --------------------------------------------------------------------
    def _on_model_changed(self) -> None:
        self.refresh()

    @property
    def scene(self) -> EditScene | None:
        r = self.model.result
        return None if r is None else r.scene

    def set_edit(self, edit: PathEditSession | None) -> None:
        """Show the path under edit (its checks and selection) instead of the take's planned path."""
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
            unbind(self.edit.selection_changed, self._on_selection_changed)
        self.edit = edit
        self._selection = () if edit is None else edit.selection
        if edit is not None:
            bind(self, edit.changed, self._on_path_changed)
            bind(self, edit.selection_changed, self._on_selection_changed)
        self._arm_q = None
        self.refresh_path()
        self._render()

    def _on_path_changed(self, path: Any, report: Any) -> None:
        self.refresh_path()
        # an edit comes in a series (a held arrow key, a drag): the cloud's level of detail
        # until the series pauses
        self.begin_interaction()
        self._still.start()
        self._render()

    def _show_cloud(self) -> None:
        """The whole cloud, or while the view moves its level of detail (when it has fewer points)."""
        scene = self.scene  # (the meshes hold one dummy point when the cloud is empty)
        n = 0 if scene is None else len(scene.object_points_m)
        shown = n > 0 and self.layers["object"]
        lod = self.interacting and self.cloud_lod.n_points < n
        self.cloud_actor.visibility = shown and not lod
        self.cloud_lod_actor.visibility = shown and lod

    def begin_interaction(self) -> None:
        """The view starts moving: draw the cloud's level of detail (no render)."""
        if self._closed or self.interacting:
            return
        self.interacting = True
        self._show_cloud()

    def end_interaction(self) -> None:
        """The view is still again: the whole cloud, rendered."""
        if self._closed or not self.interacting:
            return
        self._still.stop()
        self.interacting = False
        self._show_cloud()
        self._render()

    def _on_selection_changed(self, selection: tuple[int, ...]) -> None:
        self._selection = tuple(selection)
        self.selected = self._selection[0] if self._selection else -1
        self._place_marker()
        self._render()

    def refresh(self, reset_camera: bool = True) -> None:
        """Put the model's arrays into the existing meshes (no actor is rebuilt) and render.

        ``reset_camera``: frame the new take (False keeps the operator's view).
        """
        if self._closed:
            return
        scene = self.scene or EditScene()
        n_obj = len(scene.object_points_m)
        self.cloud.copy_from(_points(scene.object_points_m))
        temps = scene.object_temperature_c if n_obj else np.zeros(1)
        self.cloud.point_data[TEMPERATURE] = np.asarray(temps, dtype=np.float64)
        step = max(1, -(-n_obj // INTERACTIVE_POINTS))
        self.cloud_lod.copy_from(_points(scene.object_points_m[::step]))
        self.cloud_lod.point_data[TEMPERATURE] = np.asarray(
            temps[::step] if n_obj else temps, dtype=np.float64
        )
        if n_obj:
            lo, hi = float(np.min(temps)), float(np.max(temps))
            for actor in (self.cloud_actor, self.cloud_lod_actor):
                actor.mapper.scalar_range = (lo, hi if hi > lo else lo + 0.1)
        self._show_cloud()

        n_c = len(scene.contact_points_m)
        self.contacts.copy_from(_points(scene.contact_points_m))
        self.contacts.point_data[CONFIDENCE] = (
            np.asarray(scene.contact_confidence, dtype=np.float64) if n_c else np.zeros(1)
        )
        self.contact_actor.mapper.scalar_range = (0.0, 1.0)
        self.contact_actor.visibility = n_c > 0 and self.layers["contacts"]
        n_w = self.refresh_path()
        if reset_camera and (n_obj or n_c or n_w):
            self.reset_camera()
        self._render()

    def reset_camera(self) -> None:
        """Frame the take from the operator's usual side (in front of the part, above it).

        With the arm shown the camera looks at the side of the line from the robot's base to
        the part, so that the arm's links and the part are seen side by side.
        """
        arm = bool(self.arm_actor.visibility)
        view = (0.3, -1.0, 1.2)
        if arm:
            wp = self._path_arrays()[0]
            centre = wp.mean(axis=0) if len(wp) else np.zeros(3)
            d = centre[:2] / max(float(np.linalg.norm(centre[:2])), 1e-9)
            # from the side of the base-to-part line, a little beyond the part: the arm's silhouette
            view = (0.35 * float(d[0]) + float(d[1]), 0.35 * float(d[1]) - float(d[0]), 0.45)
        self.plotter.reset_camera()
        self.plotter.view_vector(view, viewup=(0.0, 0.0, 1.0))
        self.plotter.reset_camera()
        self.plotter.camera.zoom(1.1 if arm else 1.3)

    def _path_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Waypoints (K, 3), their check (K,) and tool axes (K, 3) or None (no path, only a scene)."""
        if self.edit is not None:
            path = self.edit.path
            return np.asarray(path.positions_m), self.edit.waypoint_ok(), np.asarray(path.tool_axes)
        scene = self.scene or EditScene()
        n = len(scene.waypoints_m)
        ok = np.asarray(scene.waypoint_ok, dtype=bool) if n else np.ones(0, dtype=bool)
        r = self.model.result
        axes = None
        if r is not None and r.robot_path is not None and len(r.robot_path) == n:
            axes = np.asarray(r.robot_path.tool_axes)
        return np.asarray(scene.waypoints_m), ok, axes

    def failures(self) -> dict[int, list[str]]:
        """Waypoint -> reasons of the path shown."""
        if self.edit is not None:
            return failing_reasons(self.edit.report)
        scene = self.scene
        return {} if scene is None else scene.failures

    def refresh_path(self) -> int:
        """Update the path layer's meshes in place (no render); returns the number of waypoints."""
        if self._closed:
            return 0
        wp, ok, axes = self._path_arrays()
        n_w = len(wp)
        shown = self.layers["path"]
        colours = np.tile(np.array(PASS_RGB, dtype=np.uint8), (max(n_w, 1), 1))
        okv = ok if n_w else np.ones(1, dtype=bool)
        colours[~okv] = FAIL_RGB
        self.path_line.copy_from(_polyline(wp))
        self.path_line.point_data["colour"] = colours if n_w >= 2 else colours[:1]
        self.line_actor.visibility = n_w >= 2 and shown
        self.waypoints.copy_from(_points(wp))
        self.waypoints.point_data["colour"] = colours
        self.waypoint_actor.visibility = n_w > 0 and shown
        self.failing.copy_from(_points(wp[~ok] if n_w else np.zeros((0, 3))))
        self.failing_actor.visibility = bool(n_w and (~ok).any() and shown)
        if axes is not None and n_w:
            # the tool's direction: from each waypoint back along the tool axis (out of the part)
            self.axes_mesh.copy_from(_segments(wp, wp - AXIS_LENGTH_M * axes))
        self.axes_actor.visibility = axes is not None and n_w > 0 and shown
        self._selection = tuple(i for i in self._selection if i < n_w)
        if self.selected >= n_w:
            self.selected = -1
        self._place_marker()
        self._place_arm()
        return n_w

    def _render(self) -> None:
        if not self._closed:
            self.plotter.render()

    def set_layer(self, key: str, shown: bool) -> None:
        """Show or hide a layer (``object``, ``contacts``, ``path``, ``robot``) without touching its data."""
        first_arm = key == "robot" and shown and not self.layers["robot"]
        self.layers[key] = bool(shown)
        box = self.layer_boxes.get(key)
        if box is not None and box.isChecked() != shown:
            box.setChecked(shown)
        self.refresh(reset_camera=False)
        if first_arm and self.arm_actor.visibility:
            # the arm is far larger than the part: frame both, from the operator's side
            self.reset_camera()
            self._render()

    def waypoint_colours(self) -> np.ndarray:
        """(K, 3) uint8 colour of each waypoint as drawn."""
        n = len(self._path_arrays()[0])
        return np.asarray(self.waypoints.point_data["colour"])[:n]

    def select_waypoint(self, index: int) -> None:
        """Highlight waypoint ``index`` (-1: none); with a path under edit, see its selection instead."""
        self.selected = int(index)
        self._selection = () if index < 0 else (int(index),)
        self._place_marker()
        self._render()

    def _place_marker(self) -> None:
        wp = self._path_arrays()[0]
        sel = [i for i in self._selection if 0 <= i < len(wp)]
        if sel:
            self.marker.copy_from(_points(wp[sel]))
            self.marker_actor.visibility = True
        else:
            self.marker_actor.visibility = False

    # -- the arm ---------------------------------------------------------------------------
    def set_arm_pose(self, q: Any) -> None:
        """Pose the arm at joints ``q`` (6,) rad (None hides it) and render."""
        self._arm_q = None if q is None else np.asarray(q, dtype=np.float64).reshape(6)
        if q is not None and not self.layers["robot"]:
            self.set_layer("robot", True)  # renders
            return
        self._place_arm()
        self._render()

    def _place_arm(self) -> None:
        path = None if self.edit is None else self.edit.path
        if path is None and self.model.result is not None:
            path = self.model.result.robot_path
        q = self._arm_q
        if q is None and path is not None and np.all(np.isfinite(path.joints[0])):
            q = path.joints[0]
        shown = q is not None and path is not None and self.layers["robot"]
        tool = False
        if shown:
            pts = arm_points(path.model, q, path.tcp)
            r = link_radius_m(path.model)
            self.arm_line.copy_from(_polyline(pts[:7]))
            self.arm_tube.copy_from(self.arm_line.tube(radius=r, n_sides=20, capping=True))
            self.arm_joints.copy_from(_points(pts[1:7]))
            tool = bool(np.linalg.norm(pts[7] - pts[6]) > 1e-4)
            if tool:
                self.tool_tube.copy_from(_polyline(pts[6:8]).tube(radius=0.35 * r, n_sides=16, capping=True))
        self.arm_actor.visibility = shown
        self.arm_joint_actor.visibility = shown
        self.tool_actor.visibility = tool

    @property
    def arm_pose(self) -> np.ndarray | None:
        return self._arm_q

    # -- picking -----------------------------------------------------------------------------
    def screen_points(self) -> np.ndarray:
        """(K, 2) the waypoints' positions in the view, widget pixels (y down)."""
        wp = self._path_arrays()[0]
        widget = self.plotter.interactor
        w, h = max(widget.width(), 1), max(widget.height(), 1)
        cam = self.plotter.renderer.GetActiveCamera()
        m = cam.GetCompositeProjectionTransformMatrix(w / h, -1, 1)
        mat = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
        return picking.project(wp, mat, w, h)

    def pick_at(self, x: float, y: float) -> int:
        """The waypoint drawn nearest widget point (x, y) within the pick radius, or -1."""
        if not self.layers["path"]:
            return -1
        return picking.nearest(self.screen_points(), x, y)

    def world_to_ndc(self) -> np.ndarray:
        """(4, 4) the camera's composite projection (world -> normalized device coordinates)."""
        widget = self.plotter.interactor
        w, h = max(widget.width(), 1), max(widget.height(), 1)
        m = self.plotter.renderer.GetActiveCamera().GetCompositeProjectionTransformMatrix(w / h, -1, 1)
        return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])

    def surface_at(self, x: float, y: float) -> np.ndarray | None:
        """The object point (3,) seen under widget point (x, y), base frame metres; None off the object."""
        scene = self.scene
        pts = None if scene is None else np.asarray(scene.object_points_m)
        if pts is None or not len(pts):
            return None
        widget = self.plotter.interactor
        i = picking.surface_point(
            pts, self.world_to_ndc(), max(widget.width(), 1), max(widget.height(), 1), x, y
        )
        return None if i < 0 else pts[i].copy()

    def pick_box(self, rect: QRect) -> list[int]:
        """The waypoints drawn inside ``rect`` (widget pixels)."""
        if not self.layers["path"]:
            return []
        r = rect.normalized()
        return picking.in_box(self.screen_points(), r.left(), r.top(), r.right(), r.bottom()).tolist()

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:  # noqa: N802 - Qt override
        if self._closed or watched is not self.plotter.interactor:
            return False
        t = event.type()
        if t == QEvent.Type.KeyPress and self.on_key is not None:
            return bool(self.on_key(event))  # type: ignore[arg-type]
        if not self.editable or not isinstance(event, QMouseEvent):
            return False
        pos = event.position().toPoint()
        if t == QEvent.Type.MouseButtonPress and event.button() == Qt.MouseButton.LeftButton:
            self._press = pos
            if self.box_mode or event.modifiers() & Qt.KeyboardModifier.ControlModifier:
                self._band_origin = pos
                self._band.setGeometry(QRect(pos, QSize()))
                self._band.show()
                return True  # the band, not a camera spin
            i = self.pick_at(pos.x(), pos.y()) if self.on_drag is not None else -1
            if i >= 0 and not event.modifiers() & Qt.KeyboardModifier.ShiftModifier:
                # a press on a waypoint: a drag moves it along the surface (a click selects it)
                if i not in self._selection:
                    self._report_pick([i], False)
                self._drag, self._dragged = i, False
                return True  # the waypoint, not a camera spin
            return False
        if t == QEvent.Type.MouseMove:
            if self._band_origin is not None:
                self._band.setGeometry(QRect(self._band_origin, pos).normalized())
                return True
            if self._drag is not None and self._press is not None:
                if not self._dragged and (pos - self._press).manhattanLength() <= CLICK_SLOP_PX:
                    return True
                target = self.surface_at(pos.x(), pos.y())
                if target is not None and self.on_drag is not None:
                    self.on_drag(self._drag, target, not self._dragged)
                    self._dragged = True
                return True
            if event.buttons() == Qt.MouseButton.NoButton:
                self._hover(pos, event.globalPosition().toPoint())
            return False
        if t == QEvent.Type.MouseButtonRelease and event.button() == Qt.MouseButton.LeftButton:
            extend = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
            if self._band_origin is not None:
                rect = QRect(self._band_origin, pos).normalized()
                self._band.hide()
                self._band_origin = self._press = None
                self._report_pick(self.pick_box(rect), extend)
                return True
            press, self._press = self._press, None
            if self._drag is not None:
                i, dragged = self._drag, self._dragged
                self._drag, self._dragged = None, False
                if not dragged:
                    self._report_pick([i], extend)  # a click on a waypoint: select it alone
                return True
            if press is not None and (pos - press).manhattanLength() <= CLICK_SLOP_PX:
                i = self.pick_at(pos.x(), pos.y())
                self._report_pick([] if i < 0 else [i], extend)
            return False
        return False

    def _report_pick(self, indices: list[int], extend: bool) -> None:
        if self.on_pick is not None:
            self.on_pick(indices, extend)

    def _hover(self, pos: QPoint, global_pos: QPoint) -> None:
        i = self.pick_at(pos.x(), pos.y())
        reasons = self.failures().get(i) if i >= 0 else None
        if i < 0:
            QToolTip.hideText()
            return
        text = f"waypoint {i}: " + ("passes every check" if not reasons else "\n".join(reasons))
        QToolTip.showText(global_pos, text, self.plotter.interactor)

    @property
    def actors(self) -> tuple:
        return self._actors

    def close_view(self) -> None:
        """Stop listening to the models and release the render window (call before the widget goes)."""
        if self._closed:
            return
        self._closed = True
        self._still.stop()
        unbind(self.model.changed, self._on_model_changed)
        if self.edit is not None:
            unbind(self.edit.changed, self._on_path_changed)
            unbind(self.edit.selection_changed, self._on_selection_changed)
        self.plotter.interactor.removeEventFilter(self)
        self.plotter.close()
