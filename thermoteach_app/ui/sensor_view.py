"""The live sensor panes: RGB, depth (colour-mapped, NaN black) and thermal (colour bar, readout).

Each pane takes the :class:`~thermoteach_app.core.session.LiveSession` in its constructor and
redraws on the session's ``frame_changed`` event, which the UI always emits in the GUI thread.
The display range of depth follows each frame (``nanmin`` .. ``nanmax``); that of temperature
is the :class:`~thermoteach_app.core.thermal_display.ThermalDisplay`'s (frame, fixed, object
or trace).
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFrame, QHBoxLayout, QLabel, QSplitter, QVBoxLayout, QWidget

from thermoteach_app.core.frames import Frame, FrameTruth, Rig
from thermoteach_app.core.live_estimate import project_to_camera
from thermoteach_app.core.session import LiveSession
from thermoteach_app.core.thermal_display import ThermalDisplay, ThermalRange
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.colormaps import DEPTH_CMAP, THERMAL_CMAP, apply_colormap_rgb32, finite_range
from thermoteach_app.ui.image_widgets import ColorBarWidget, ImageView, rgb32_to_qimage, rgb_to_qimage

DEGREES_C = "\N{DEGREE SIGN}C"
#: Readout text while the cursor is not over the image.
HOVER_HINT = "point at the image to read values"


class SensorPane(QFrame):
    """A titled pane: an :class:`ImageView`, an optional colour bar and a one-line readout.

    Subclasses implement :meth:`show_frame` and :meth:`readout_text`.
    """

    title = "sensor"

    def __init__(self, session: LiveSession, colorbar: ColorBarWidget | None = None, parent=None) -> None:
        super().__init__(parent)
        self.session = session
        self.setObjectName("sensorPane")
        self.setFrameShape(QFrame.Shape.StyledPanel)
        self.title_label = QLabel(self.title)
        self.title_label.setObjectName("paneTitle")
        self.size_label = QLabel("")
        self.size_label.setObjectName("paneInfo")
        self.image_view = ImageView(self)
        self.colorbar = colorbar
        self.readout = QLabel(HOVER_HINT)
        self.readout.setObjectName("paneReadout")
        self.readout.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        header = QHBoxLayout()
        header.addWidget(self.title_label)
        header.addStretch(1)
        header.addWidget(self.size_label)
        body = QHBoxLayout()
        body.setSpacing(4)
        body.addWidget(self.image_view, 1)
        if colorbar is not None:
            body.addWidget(colorbar)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 6, 6, 6)
        layout.setSpacing(4)
        layout.addLayout(header)
        layout.addLayout(body, 1)
        layout.addWidget(self.readout)

        self.image_view.hovered.connect(self._update_readout)
        bind(self, session.frame_changed, self._on_frame_changed)
        bind(self, session.source_changed, self._on_source_changed)

    def disconnect_session(self) -> None:
        """Stop listening to the session now (it also stops when Qt destroys the pane)."""
        unbind(self.session.frame_changed, self._on_frame_changed)
        unbind(self.session.source_changed, self._on_source_changed)

    def _on_frame_changed(self, frame: Frame, truth: FrameTruth | None) -> None:
        self.show_frame(frame)
        self._update_readout(self.image_view.hover_pixel)

    def _on_source_changed(self, source: str) -> None:
        self.image_view.set_image(None)
        self.size_label.setText("")
        if self.colorbar is not None:
            self.colorbar.set_range(None)
        self._update_readout(None)

    def _update_readout(self, pixel: tuple[int, int] | None) -> None:
        self.readout.setText(self.readout_text(pixel) if pixel is not None else HOVER_HINT)

    def show_frame(self, frame: Frame) -> None:
        raise TypeError(f"{type(self).__name__} must implement show_frame")

    def readout_text(self, pixel: tuple[int, int]) -> str:
        col, row = pixel
        return f"({col}, {row})"


class RgbView(SensorPane):
    """The colour camera's image as captured."""

    title = "RGB camera"

    def show_frame(self, frame: Frame) -> None:
        h, w = frame.rgb.shape[:2]
        self.size_label.setText(f"{w} \N{MULTIPLICATION SIGN} {h}")
        self.image_view.set_image(rgb_to_qimage(frame.rgb))

    def readout_text(self, pixel: tuple[int, int]) -> str:
        col, row = pixel
        frame = self.session.frame
        if frame is None:
            return f"({col}, {row})"
        r, g, b = (int(c) for c in frame.rgb[row, col])
        return f"({col}, {row})  RGB {r} {g} {b}"


class DepthView(SensorPane):
    """The 3D sensor's z-depth, colour-mapped over the frame's range; missing points are black."""

    title = "Depth (3D sensor)"

    def __init__(self, session: LiveSession, parent=None) -> None:
        super().__init__(session, ColorBarWidget(DEPTH_CMAP, "m", decimals=3), parent)

    def show_frame(self, frame: Frame) -> None:
        h, w = frame.depth_m.shape
        value_range = finite_range(frame.depth_m)
        valid = 0.0 if value_range is None else float(np.isfinite(frame.depth_m).mean())
        self.size_label.setText(f"{w} \N{MULTIPLICATION SIGN} {h}  {100 * valid:.0f}% valid")
        lo, hi = value_range if value_range is not None else (0.0, 1.0)
        self.image_view.set_image(rgb32_to_qimage(apply_colormap_rgb32(frame.depth_m, lo, hi, DEPTH_CMAP)))
        assert self.colorbar is not None
        self.colorbar.set_range(value_range)

    def readout_text(self, pixel: tuple[int, int]) -> str:
        col, row = pixel
        z = self.session.depth_at(col, row)
        value = "no point" if z is None else f"z = {z:.4f} m"
        return f"({col}, {row})  {value}"


#: How the thermal pane's header names each display-range mode.
MODE_NAMES = {
    "frame": "range: whole frame",
    "fixed": "range: fixed",
    "object": "range: object only",
    "trace": "range: trace",
}


class ThermalView(SensorPane):
    """The thermal camera's temperature in degrees C, colour-mapped over the display's range.

    Parameters
    ----------
    session:
        The live session (frames, and the object's temperature range when it analyses objects).
    display:
        The display-range model shared with its controls; a private one (trace mode) if None.
    """

    title = "Thermal camera"

    def __init__(self, session: LiveSession, parent=None, *, display: ThermalDisplay | None = None) -> None:
        super().__init__(session, ColorBarWidget(THERMAL_CMAP, DEGREES_C, decimals=1), parent)
        self.display = display or ThermalDisplay()
        bind(self, self.display.changed, self._on_display_changed)

    def disconnect_session(self) -> None:
        super().disconnect_session()
        unbind(self.display.changed, self._on_display_changed)

    def _on_display_changed(self, setting: ThermalRange) -> None:
        frame = self.session.frame
        if frame is not None:
            self.show_frame(frame)

    def show_frame(self, frame: Frame) -> None:
        h, w = frame.thermal_c.shape
        value_range = self.display.range_for(frame.thermal_c, self.session.object_range_c)
        mode = MODE_NAMES[self.display.mode]
        if self.display.mode == "object" and self.session.object_range_c is None:
            mode += " (no object yet: whole frame)"
        self.size_label.setText(f"{mode}   {w} \N{MULTIPLICATION SIGN} {h}")
        lo, hi = value_range if value_range is not None else (0.0, 1.0)
        self.image_view.set_image(
            rgb32_to_qimage(apply_colormap_rgb32(frame.thermal_c, lo, hi, THERMAL_CMAP))
        )
        assert self.colorbar is not None
        self.colorbar.set_range(value_range)

    def readout_text(self, pixel: tuple[int, int]) -> str:
        col, row = pixel
        t = self.session.thermal_at(col, row)
        value = "no value" if t is None else f"T = {t:.2f} {DEGREES_C}"
        return f"({col}, {row})  {value}"


class SensorViewsWidget(QWidget):
    """The three live panes side by side, or two by two with a 3D pane (splitters the operator can resize).

    Parameters
    ----------
    session:
        The live session the panes show.
    display:
        The thermal display range (shared with its controls).
    cloud_view:
        The live 3D pane (:class:`~thermoteach_app.ui.cloud_view.LiveCloudView`), or None
        (no OpenGL): with it the panes are RGB and thermal above, depth and 3D below.
    """

    def __init__(
        self,
        session: LiveSession,
        parent=None,
        display: ThermalDisplay | None = None,
        cloud_view: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.rgb_view = RgbView(session)
        self.depth_view = DepthView(session)
        self.thermal_view = ThermalView(session, display=display)
        self.cloud_view = cloud_view
        if cloud_view is None:
            self.splitter = QSplitter(Qt.Orientation.Horizontal)
            for pane in self.panes:
                self.splitter.addWidget(pane)
        else:
            self.splitter = QSplitter(Qt.Orientation.Vertical)
            rows = ((self.rgb_view, self.thermal_view), (self.depth_view, cloud_view))
            for row in rows:
                split = QSplitter(Qt.Orientation.Horizontal)
                for pane in row:
                    split.addWidget(pane)
                split.setChildrenCollapsible(False)
                self.splitter.addWidget(split)
        self.splitter.setChildrenCollapsible(False)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.splitter)

    @property
    def panes(self) -> tuple[SensorPane, SensorPane, SensorPane]:
        return self.rgb_view, self.depth_view, self.thermal_view

    def show_contact_points(self, points_sensor_m: np.ndarray | None, rig: Rig | None) -> None:
        """Mark contact points (N, 3; metres, 3D sensor frame) on the RGB and thermal images.

        None (or no rig) clears the marks. The depth pane's image is the 3D sensor's own: the
        points are marked there too, at their depth pixels.
        """
        if points_sensor_m is None or rig is None or len(points_sensor_m) == 0:
            for pane in self.panes:
                pane.image_view.set_markers(None)
            return
        self.rgb_view.image_view.set_markers(project_to_camera(points_sensor_m, rig, "rgb"))
        self.thermal_view.image_view.set_markers(project_to_camera(points_sensor_m, rig, "thermal"))
        uv, _ = rig.depth_camera.project(np.asarray(points_sensor_m, dtype=np.float64))
        self.depth_view.image_view.set_markers(uv)

    def show_cloud_contact_points(self, points_sensor_m: np.ndarray | None) -> None:
        """The contact points in the 3D pane, if there is one (N, 3; metres, 3D sensor frame)."""
        if self.cloud_view is not None:
            self.cloud_view.show_contact_points(points_sensor_m)

    def disconnect_session(self) -> None:
        for pane in self.panes:
            pane.disconnect_session()
        close = getattr(self.cloud_view, "close_view", None)
        if close is not None:
            close()
