"""The Teach step's live 3D view: the fused XYZ-RGB-T cloud of the newest frame and the contact points so far.

It shows :class:`~thermoteach_app.core.live_cloud.CloudSnapshot` objects, which a worker
makes (fusion and segmentation off the GUI thread; the main window feeds it). The cloud is
coloured by the work object's RGB, its temperature (inferno, over the thermal pane's display
range, so both panes read alike) or its surface Laplacian of temperature (a diverging map,
symmetric about 0: the trace is where heat flows out, blue); the hand is always drawn in one
flat colour (:data:`HAND_RGB`), the table and everything else in its RGB, dimmed, or hidden. The contact
points of the live estimate are drawn as spheres over it. On the simulated cell the **Draw**
mode turns a drag into a stroke over the object (the object points under the pointer), which
the window maps onto the work object as a stroke drawn on the RGB pane.

Every actor is made once; a new frame replaces the arrays of the existing meshes
(``copy_from``), so nothing is rebuilt per frame (the view keeps up with the source's rate).
Everything is in the 3D sensor's frame, in metres; the camera starts at the sensor looking
along its axis (the depth pane's view) and is the operator's from then on.
A pyvistaqt ``QtInteractor`` needs OpenGL: tests of this view run under Xvfb (``gui3d``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pyvista as pv
from numpy.typing import NDArray
from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtGui import QMouseEvent, QShowEvent
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFrame,
    QHBoxLayout,
    QLabel,
    QToolButton,
    QVBoxLayout,
    QWidget,
)
from pyvistaqt import QtInteractor

from thermoteach_app.core.frames import Label
from thermoteach_app.core.live_cloud import CloudSnapshot
from thermoteach_app.core.thermal_display import ThermalDisplay
from thermoteach_app.ui import picking
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.colormaps import THERMAL_CMAP, load_lut, lut_indices

#: The hand's flat colour: a cyan that none of the three maps uses for the object.
HAND_RGB = (40, 215, 235)
#: Contact points of the live estimate.
CONTACT_RGB = (255, 225, 40)
#: A drawn stroke (as over the RGB pane).
DRAWN_RGB = (255, 170, 40)
#: Colour of points without a value (no thermal, Laplacian unresolved).
NO_VALUE_RGB = (70, 70, 78)
#: The table and everything that is neither hand nor object, dimmed to this fraction.
BACKGROUND_DIM = 0.45
BACKGROUND = ("#3a3e48", "#202227")
#: Colour modes: key -> the label of the combo box.
COLOUR_MODES = {"rgb": "RGB", "temperature": "Temperature", "laplacian": "Surface Laplacian"}
LAPLACIAN_CMAP = "coolwarm"
#: The Laplacian's display range is +- this percentile of |Laplacian| over the object.
LAPLACIAN_PERCENTILE = 99.5


def _coolwarm_lut() -> NDArray[np.uint8]:
    """A (256, 3) diverging blue-white-red LUT (Moreland's cool-warm end points, linear in RGB halves)."""
    cool, white, warm = np.array([59, 76, 192.0]), np.array([221, 221, 221.0]), np.array([180, 4, 38.0])
    t = np.linspace(0.0, 1.0, 128)[:, None]
    lo = cool + t * (white - cool)
    hi = white + t * (warm - white)
    return np.vstack([lo, hi]).round().astype(np.uint8)


def _map(values: NDArray[np.floating], lo: float, hi: float, lut: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Colour (N, 3) of values over [lo, hi]; NaN takes :data:`NO_VALUE_RGB`."""
    table = np.vstack([lut, np.asarray(NO_VALUE_RGB, dtype=np.uint8)[None, :]])
    return np.take(table, lut_indices(np.asarray(values, dtype=np.float64), lo, hi), axis=0)


def snapshot_colours(
    snap: CloudSnapshot,
    mode: str,
    thermal_range_c: tuple[float, float] | None,
    show_background: bool = True,
) -> tuple[NDArray[np.uint8], NDArray[np.bool_], tuple[float, float] | None]:
    """Per-point colours of a snapshot, which points are drawn, and the value range used.

    ``mode``: a key of :data:`COLOUR_MODES`. The object (and, dimmed, the background) take the
    mode's colours (the background its RGB, dimmed): RGB as captured; temperature over ``thermal_range_c`` (the thermal pane's,
    else the snapshot's object range); the Laplacian over +- its 99.5th percentile of magnitude
    on the object (K/m^2; points without a value grey). The hand is
    :data:`HAND_RGB` in every mode.
    """
    if mode not in COLOUR_MODES:
        raise ValueError(f"colour mode must be one of {', '.join(COLOUR_MODES)}, got {mode!r}")
    n = len(snap)
    labels = snap.labels
    obj = labels == int(Label.OBJECT)
    hand = labels == int(Label.HAND)
    value_range: tuple[float, float] | None = None
    if mode == "rgb":
        colours = snap.rgb.copy()
    elif mode == "temperature":
        t = snap.temperature_c
        value_range = thermal_range_c
        if value_range is None:
            seen = t[obj & np.isfinite(t)]
            value_range = (float(seen.min()), float(seen.max())) if seen.size else (20.0, 30.0)
        lo, hi = value_range
        colours = _map(t, lo, hi if hi > lo else lo + 0.1, load_lut(THERMAL_CMAP))
    else:
        lap = snap.laplacian_k_per_m2
        colours = np.tile(np.asarray(NO_VALUE_RGB, dtype=np.uint8), (n, 1))
        if lap is not None:
            seen = np.abs(lap[obj & np.isfinite(lap)])
            half = float(np.percentile(seen, LAPLACIAN_PERCENTILE)) if seen.size else 1.0
            half = max(half, 1e-6)
            value_range = (-half, half)
            colours[obj] = _map(lap[obj], -half, half, _coolwarm_lut())
    other = ~(obj | hand)
    # the table as the camera saw it, dimmed, in every mode: an ambient object in temperature
    # or a quiet one in Laplacian colours stands out from it
    colours[other] = (snap.rgb[other] * BACKGROUND_DIM).astype(np.uint8)
    colours[hand] = HAND_RGB
    shown = np.ones(n, dtype=bool) if show_background else ~other
    return colours, shown, value_range


def _line(xyz: NDArray[np.floating]) -> pv.PolyData:
    """A polyline through the points; fewer than two is a single hidden point."""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    return pv.lines_from_points(p) if len(p) >= 2 else pv.PolyData(np.zeros((1, 3)))


def _points(xyz: NDArray[np.floating]) -> pv.PolyData:
    """A point cloud with a vertex per point; an empty one is a single hidden point (VTK needs one)."""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    return pv.PolyData(p if len(p) else np.zeros((1, 3)))


class LiveCloudView(QFrame):
    """The live 3D pane of the Teach step (see the module docstring).

    Parameters
    ----------
    display:
        The thermal display range shared with the thermal pane (temperature mode uses it).
    parent:
        Qt parent.

    Attributes
    ----------
    on_mode_changed:
        Called with the new colour mode (the window turns the worker's Laplacian on or off).
    """

    title = "3D cloud (fused)"

    def __init__(self, display: ThermalDisplay | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("sensorPane")
        self.setFrameShape(QFrame.Shape.StyledPanel)
        self.display = display or ThermalDisplay()
        self.on_mode_changed = None
        self.snapshot: CloudSnapshot | None = None
        self.value_range: tuple[float, float] | None = None
        self._object_range: tuple[float, float] | None = None
        self._closed = False
        self._framed = False
        self._stale = False

        title = QLabel(self.title)
        title.setObjectName("paneTitle")
        self.mode_box = QComboBox()
        for key, text in COLOUR_MODES.items():
            self.mode_box.addItem(text, key)
        self.mode_box.setToolTip("Colour the work object by its RGB, temperature or surface Laplacian")
        self.background_box = QCheckBox("Table")
        self.background_box.setChecked(True)
        self.background_box.setToolTip("Show the points that are neither hand nor work object, dimmed")
        self.info_label = QLabel("no frame yet")
        self.info_label.setObjectName("paneInfo")
        header = QHBoxLayout()
        header.addWidget(title)
        header.addWidget(self.mode_box)
        header.addWidget(self.background_box)
        header.addStretch(1)
        header.addWidget(self.info_label)
        self.draw_button = QToolButton()
        self.draw_button.setText("Draw")
        self.draw_button.setCheckable(True)
        self.draw_button.setToolTip(
            "Drag over the work object to draw a stroke for the simulated finger (the view does not turn meanwhile)"
        )
        self.draw_button.setVisible(False)
        header.insertWidget(3, self.draw_button)
        self.legend_label = QLabel("")
        self.legend_label.setObjectName("paneReadout")

        self.plotter = QtInteractor(self, auto_update=False)
        self.plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        self.cloud = _points(np.zeros((0, 3)))
        self.cloud.point_data["colour"] = np.zeros((1, 3), dtype=np.uint8)
        self.cloud_actor = self.plotter.add_mesh(
            self.cloud, scalars="colour", rgb=True, point_size=3, name="live-cloud"
        )
        self.contacts = _points(np.zeros((0, 3)))
        self.contact_actor = self.plotter.add_mesh(
            self.contacts,
            color=CONTACT_RGB,
            point_size=9,
            render_points_as_spheres=True,
            name="live-contacts",
        )
        self.drawn = _line(np.zeros((0, 3)))
        self.drawn_actor = self.plotter.add_mesh(self.drawn, color=DRAWN_RGB, line_width=4, name="drawn")
        self.cloud_actor.visibility = False
        self.contact_actor.visibility = False
        self.drawn_actor.visibility = False
        #: Called with the (N, 3) object points (metres, 3D sensor frame) of a stroke drawn in
        #: the view (the Draw mode); set by the window.
        self.on_stroke_drawn: Callable[[NDArray[np.float64]], None] | None = None
        self._stroke: list[NDArray[np.float64]] | None = None
        self.plotter.interactor.installEventFilter(self)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        layout.setSpacing(4)
        layout.addLayout(header)
        layout.addWidget(self.plotter.interactor, 1)
        layout.addWidget(self.legend_label)

        self.mode_box.currentIndexChanged.connect(self._on_mode_index)
        self.background_box.toggled.connect(lambda _on: self._redraw())
        bind(self, self.display.changed, self._on_display_changed)
        self._update_legend()

    # -- state -----------------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return str(self.mode_box.currentData())

    def set_mode(self, mode: str) -> None:
        """Colour by ``"rgb"``, ``"temperature"`` or ``"laplacian"``."""
        if mode not in COLOUR_MODES:
            raise ValueError(f"colour mode must be one of {', '.join(COLOUR_MODES)}, got {mode!r}")
        self.mode_box.setCurrentIndex(list(COLOUR_MODES).index(mode))

    def set_object_range(self, object_range_c: tuple[float, float] | None) -> None:
        """The work object's temperature range (the thermal display's ``object`` mode uses it)."""
        self._object_range = object_range_c

    # -- drawing ---------------------------------------------------------------------------
    def show_snapshot(self, snap: CloudSnapshot | None) -> None:
        """Show a frame's cloud (None clears the view); the camera is framed on the first one."""
        if self._closed:
            return
        self.snapshot = snap
        if snap is None:
            self._framed = False
            self.cloud_actor.visibility = False
            self.info_label.setText("no frame yet")
            self._render()
            return
        self._redraw()
        if not self._framed and len(snap):
            self.reset_camera()
            self._framed = True
            self._render()

    def show_contact_points(self, points_sensor_m: NDArray[np.floating] | None) -> None:
        """The live estimate's contact points (N, 3; metres, 3D sensor frame); None or empty clears."""
        if self._closed:
            return
        p = np.zeros((0, 3)) if points_sensor_m is None else np.asarray(points_sensor_m).reshape(-1, 3)
        self.contacts.copy_from(_points(p))
        self.contact_actor.visibility = len(p) > 0
        self._render()

    def set_drawing_enabled(self, enabled: bool) -> None:
        """Offer the Draw mode (the simulated cell, no take running); off: the mode is left."""
        self.draw_button.setVisible(enabled)
        if not enabled:
            self.draw_button.setChecked(False)
            self._stroke = None

    def show_drawn(self, points_sensor_m: NDArray[np.floating] | None) -> None:
        """The drawn stroke (N, 3; metres, 3D sensor frame) as an amber line; None clears it."""
        if self._closed:
            return
        p = np.zeros((0, 3)) if points_sensor_m is None else np.asarray(points_sensor_m).reshape(-1, 3)
        self.drawn.copy_from(_line(p))
        self.drawn_actor.visibility = len(p) >= 2
        self._render()

    def world_to_ndc(self) -> NDArray[np.float64]:
        """(4, 4) the camera's composite projection (3D sensor frame -> normalized device coordinates)."""
        widget = self.plotter.interactor
        w, h = max(widget.width(), 1), max(widget.height(), 1)
        m = self.plotter.renderer.GetActiveCamera().GetCompositeProjectionTransformMatrix(w / h, -1, 1)
        return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])

    def object_point_at(self, x: float, y: float) -> NDArray[np.float64] | None:
        """The work object's point seen under widget point (x, y), metres, 3D sensor frame; None off it."""
        snap = self.snapshot
        if snap is None:
            return None
        obj = snap.xyz_sensor_m[snap.labels == int(Label.OBJECT)].astype(np.float64)
        widget = self.plotter.interactor
        i = picking.surface_point(obj, self.world_to_ndc(), max(widget.width(), 1), max(widget.height(), 1), x, y)
        return None if i < 0 else obj[i]

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:  # noqa: N802 - Qt override
        """The Draw mode: a left-button drag collects the object points under the pointer."""
        if self._closed or watched is not self.plotter.interactor or not self.draw_button.isChecked():
            return False
        if not isinstance(event, QMouseEvent):
            return False
        t = event.type()
        pos = event.position()
        if t == QEvent.Type.MouseButtonPress and event.button() == Qt.MouseButton.LeftButton:
            self._stroke = []
            self._add_stroke_point(pos.x(), pos.y())
            return True
        if t == QEvent.Type.MouseMove and self._stroke is not None:
            self._add_stroke_point(pos.x(), pos.y())
            return True
        if t == QEvent.Type.MouseButtonRelease and event.button() == Qt.MouseButton.LeftButton:
            stroke, self._stroke = self._stroke, None
            if stroke is None:
                return True
            pts = np.array(stroke).reshape(-1, 3)
            self.show_drawn(None)
            if len(pts) >= 2 and self.on_stroke_drawn is not None:
                self.draw_button.setChecked(False)  # one stroke; the view turns again
                self.on_stroke_drawn(pts)
            return True
        return False

    def _add_stroke_point(self, x: float, y: float) -> None:
        p = self.object_point_at(x, y)
        if p is None or self._stroke is None:
            return
        if self._stroke and np.linalg.norm(p - self._stroke[-1]) < 1e-4:
            return
        self._stroke.append(p)
        self.show_drawn(np.array(self._stroke))

    def reset_camera(self) -> None:
        """Look from the 3D sensor along its axis (image rows down), framing the work object and the hand."""
        self.plotter.camera_position = [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)]
        snap = self.snapshot
        bounds = None
        if snap is not None:
            near = snap.xyz_sensor_m[snap.labels != int(Label.BACKGROUND)]
            if len(near):
                lo, hi = near.min(axis=0), near.max(axis=0)
                bounds = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))
        self.plotter.reset_camera(render=False, bounds=bounds)
        self.plotter.camera.zoom(1.2)

    def _redraw(self) -> None:
        snap = self.snapshot
        if self._closed or snap is None:
            return
        rng = None
        if self.mode == "temperature":
            rng = self.display.range_for(snap.temperature_c, self._object_range)
        colours, shown, self.value_range = snapshot_colours(
            snap, self.mode, rng, self.background_box.isChecked()
        )
        mesh = _points(snap.xyz_sensor_m[shown])
        mesh.point_data["colour"] = colours[shown] if shown.any() else np.zeros((1, 3), dtype=np.uint8)
        self.cloud.copy_from(mesh)
        self.cloud_actor.visibility = bool(shown.any())
        n_hand = int(np.sum(snap.labels == int(Label.HAND)))
        self.info_label.setText(
            f"frame {snap.frame_index}  {int(shown.sum()):,} of {snap.n_fused:,} points  hand {n_hand:,}"
        )
        self._update_legend()
        self._render()

    def _update_legend(self) -> None:
        rng = self.value_range
        hand = "hand: cyan"
        if self.mode == "rgb":
            text = f"{hand} \N{MIDDLE DOT} object as the RGB camera sees it"
        elif self.mode == "temperature":
            span = "" if rng is None else f" {rng[0]:.1f} to {rng[1]:.1f} \N{DEGREE SIGN}C (thermal pane's range)"
            text = f"{hand} \N{MIDDLE DOT} object: temperature, dark to bright{span}"
        else:
            span = "" if rng is None else f" \N{PLUS-MINUS SIGN}{rng[1]:.0f} K/m\N{SUPERSCRIPT TWO}"
            text = f"{hand} \N{MIDDLE DOT} object: surface Laplacian of T, blue (trace) to red{span}"
        self.legend_label.setText(text)

    def _render(self) -> None:
        if self._closed:
            return
        if not self.isVisible():
            self._stale = True  # rendered when shown: a hidden tab costs no software rendering
            return
        self._stale = False
        self.plotter.render()

    def showEvent(self, event: QShowEvent) -> None:  # noqa: N802 - Qt override
        super().showEvent(event)
        if self._stale:
            self._render()

    # -- events ----------------------------------------------------------------------------
    def _on_mode_index(self, _index: int) -> None:
        if self.on_mode_changed is not None:
            self.on_mode_changed(self.mode)
        self._redraw()
        self._update_legend()

    def _on_display_changed(self, _setting: object) -> None:
        if self.mode == "temperature":
            self._redraw()

    def close_view(self) -> None:
        """Stop listening and release the render window (call before the widget goes)."""
        if self._closed:
            return
        self._closed = True
        unbind(self.display.changed, self._on_display_changed)
        self.plotter.interactor.removeEventFilter(self)
        self.plotter.close()
