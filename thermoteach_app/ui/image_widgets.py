"""Generic image widgets: an aspect-keeping image view with pixel hover, and a vertical colour bar.

They know nothing about sensors; :mod:`thermoteach_app.ui.sensor_view` builds the panes from them.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QPoint, QPointF, QRectF, QSize, Qt, Signal
from PySide6.QtGui import QColor, QImage, QMouseEvent, QPainter, QPaintEvent, QPen, QPolygonF
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSizePolicy, QVBoxLayout, QWidget

from thermoteach_app.ui.colormaps import colorbar_rgb

#: Background behind the image (letterbox), darker than the window so the image edge shows.
VIEW_BACKGROUND = QColor(18, 18, 20)
#: Contact points drawn over an image: a bright green that no palette of the panes uses.
MARKER_FILL = QColor(60, 255, 120)
MARKER_OUTLINE = QColor(0, 0, 0)
#: A stroke drawn over an image: amber on a dark outline, apart from the green contact marks.
DRAWING_LINE = QColor(255, 176, 32)
DRAWING_OUTLINE = QColor(0, 0, 0, 200)
#: A press and release closer than this (widget pixels) is a click, not a drawing.
CLICK_SLOP_PX = 3.0


def rgb_to_qimage(rgb: NDArray[np.uint8]) -> QImage:
    """A QImage (Format_RGB888) that owns a copy of the (H, W, 3) uint8 RGB array."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    data = np.ascontiguousarray(rgb)
    h, w = data.shape[:2]
    # .copy() detaches the QImage from the numpy buffer, which may be freed after this call
    return QImage(data.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


def rgb32_to_qimage(rgb32: NDArray[np.uint32]) -> QImage:
    """A QImage (Format_RGB32) that owns a copy of the (H, W) uint32 ``0xFFRRGGBB`` array."""
    if rgb32.ndim != 2 or rgb32.dtype != np.uint32:
        raise ValueError(f"expected an (H, W) uint32 image, got {rgb32.shape} {rgb32.dtype}")
    data = np.ascontiguousarray(rgb32)
    h, w = data.shape
    return QImage(data.data, w, h, 4 * w, QImage.Format.Format_RGB32).copy()


class ImageView(QWidget):
    """Shows one image scaled to fit (aspect kept, centred) and reports the pixel under the mouse.

    With drawing enabled (:meth:`set_drawing_enabled`), a left-button press, drag and release
    over the image draws a polyline in image coordinates, shown while it is drawn; on release
    the view emits it and forgets it: what stays shown is the overlay its owner sets
    (:meth:`set_overlay`), e.g. the accepted stroke.

    Signals
    -------
    hovered(object)
        ``(col, row)`` of the image pixel under the cursor, or None when it leaves the image.
    stroke_drawn(object)
        A finished drawing: (N, 2) float64 image coordinates (column, row; pixel centres at
        integers) in drawing order. A click without a drag emits nothing.
    """

    hovered = Signal(object)
    stroke_drawn = Signal(object)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._image: QImage | None = None
        self._hover: tuple[int, int] | None = None
        self._markers: np.ndarray | None = None
        self._drawing_enabled = False
        self._drawing: list[tuple[float, float]] | None = None
        self._press_pos: QPointF | None = None
        self._dragged = False
        self._overlay: np.ndarray | None = None
        self._hint = ""
        self.setMouseTracking(True)
        self.setMinimumSize(160, 120)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def image(self) -> QImage | None:
        """The image shown (full resolution), or None."""
        return self._image

    def set_image(self, image: QImage | None) -> None:
        self._image = image
        self.update()

    def set_markers(self, uv: np.ndarray | None) -> None:
        """Mark points on the image (the live contact points); None clears.

        ``uv``: (N, 2) image coordinates (OpenCV: pixel centres at integers), oldest first (the
        newest is drawn ringed); NaN rows are skipped.
        """
        self._markers = (
            None if uv is None or len(uv) == 0 else np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        )
        self.update()

    @property
    def markers(self) -> np.ndarray | None:
        """The marked image coordinates (N, 2), or None."""
        return self._markers

    # -- drawing ----------------------------------------------------------------------------
    @property
    def drawing_enabled(self) -> bool:
        return self._drawing_enabled

    def set_drawing_enabled(self, enabled: bool, hint: str = "") -> None:
        """Let the mouse draw over the image (a cross cursor and ``hint`` over the image); off cancels a drawing."""
        self._drawing_enabled = bool(enabled)
        self._hint = hint if enabled else ""
        if not enabled:
            self._drawing = None
            self._press_pos = None
        if enabled:
            self.setCursor(Qt.CursorShape.CrossCursor)
        else:
            self.unsetCursor()
        self.update()

    @property
    def hint(self) -> str:
        """The hint shown over the image while drawing is enabled ("" for none)."""
        return self._hint

    @property
    def is_drawing(self) -> bool:
        """Whether a drawing is under way (the button is down)."""
        return self._drawing is not None

    def set_overlay(self, uv: np.ndarray | None) -> None:
        """Draw a polyline over the image: (N, 2) image coordinates (column, row), NaN rows skipped; None clears."""
        self._overlay = (
            None if uv is None or len(uv) == 0 else np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        )
        self.update()

    @property
    def overlay(self) -> np.ndarray | None:
        """The polyline drawn over the image (N, 2), or None."""
        return self._overlay

    def image_coords_at(self, pos: QPointF) -> tuple[float, float] | None:
        """Image coordinates (column, row; pixel centres at integers) at widget ``pos``, None outside the image."""
        rect = self.image_rect()
        if rect.isEmpty() or not rect.contains(pos):
            return None
        assert self._image is not None
        col = (pos.x() - rect.x()) * self._image.width() / rect.width() - 0.5
        row = (pos.y() - rect.y()) * self._image.height() / rect.height() - 0.5
        return col, row

    def _add_drawing_point(self, pos: QPointF) -> None:
        assert self._drawing is not None
        uv = self.image_coords_at(pos)
        if uv is not None and (not self._drawing or uv != self._drawing[-1]):
            self._drawing.append(uv)
            self.update()

    def mousePressEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        if (
            self._drawing_enabled
            and event.button() == Qt.MouseButton.LeftButton
            and self.image_coords_at(event.position()) is not None
        ):
            self._drawing, self._press_pos, self._dragged = [], event.position(), False
            self._add_drawing_point(event.position())
            event.accept()
            return
        super().mousePressEvent(event)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        if self._drawing is not None and event.button() == Qt.MouseButton.LeftButton:
            self._add_drawing_point(event.position())
            points, self._drawing = self._drawing, None
            dragged = self._dragged
            self._press_pos = None
            self.update()
            if dragged and len(points) >= 2:
                self.stroke_drawn.emit(np.asarray(points, dtype=np.float64))
            event.accept()
            return
        super().mouseReleaseEvent(event)

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt override
        return QSize(480, 384)

    def image_rect(self) -> QRectF:
        """Where the image is drawn, in widget coordinates (empty without an image)."""
        if self._image is None or self._image.isNull():
            return QRectF()
        iw, ih = self._image.width(), self._image.height()
        scale = min(self.width() / iw, self.height() / ih)
        w, h = iw * scale, ih * scale
        return QRectF((self.width() - w) / 2.0, (self.height() - h) / 2.0, w, h)

    def pixel_at(self, pos: QPointF) -> tuple[int, int] | None:
        """Image pixel ``(col, row)`` under widget position ``pos``, or None outside the image."""
        rect = self.image_rect()
        if rect.isEmpty() or not rect.contains(pos):
            return None
        assert self._image is not None
        col = math.floor((pos.x() - rect.x()) * self._image.width() / rect.width())
        row = math.floor((pos.y() - rect.y()) * self._image.height() / rect.height())
        if 0 <= col < self._image.width() and 0 <= row < self._image.height():
            return col, row
        return None

    def widget_pos_of(self, col: int, row: int) -> QPointF:
        """Widget position of the centre of image pixel (col, row) (the inverse of :meth:`pixel_at`)."""
        rect = self.image_rect()
        if rect.isEmpty():
            raise ValueError("no image shown")
        assert self._image is not None
        return QPointF(
            rect.x() + (col + 0.5) * rect.width() / self._image.width(),
            rect.y() + (row + 0.5) * rect.height() / self._image.height(),
        )

    def paintEvent(self, event: QPaintEvent) -> None:  # noqa: N802 - Qt override
        painter = QPainter(self)
        painter.fillRect(self.rect(), VIEW_BACKGROUND)
        if self._image is not None and not self._image.isNull():
            rect = self.image_rect()
            painter.drawImage(rect, self._image)
            drawing = self._drawing if self._drawing is not None else self._overlay
            if drawing is not None and len(drawing) > 0:
                self._paint_polyline(painter, rect, np.asarray(drawing, dtype=np.float64))
            if self._markers is not None:
                self._paint_markers(painter, rect)
            if self._hint and self._drawing is None:
                self._paint_hint(painter, rect)
        else:
            painter.setPen(QColor(130, 130, 135))
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, "no image")
        painter.end()

    def _paint_polyline(self, painter: QPainter, rect: QRectF, uv: np.ndarray) -> None:
        assert self._image is not None
        sx, sy = rect.width() / self._image.width(), rect.height() / self._image.height()
        uv = uv[np.all(np.isfinite(uv), axis=1)]
        if len(uv) == 0:
            return
        pts = [QPointF(rect.x() + (u + 0.5) * sx, rect.y() + (v + 0.5) * sy) for u, v in uv]
        path = QPolygonF(pts)
        painter.save()
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setClipRect(rect)
        for colour, width in ((DRAWING_OUTLINE, 5.0), (DRAWING_LINE, 2.5)):
            pen = QPen(colour, width)
            pen.setCapStyle(Qt.PenCapStyle.RoundCap)
            pen.setJoinStyle(Qt.PenJoinStyle.RoundJoin)
            painter.setPen(pen)
            painter.drawPolyline(path)
        painter.setPen(QPen(DRAWING_OUTLINE, 1.5))
        painter.setBrush(DRAWING_LINE)
        painter.drawEllipse(pts[0], 4.5, 4.5)  # where the finger starts
        painter.restore()

    def _paint_hint(self, painter: QPainter, rect: QRectF) -> None:
        painter.save()
        metrics = painter.fontMetrics()
        text_rect = metrics.boundingRect(self._hint).adjusted(-6, -3, 6, 3)
        text_rect.moveTopLeft(rect.topLeft().toPoint() + QPoint(6, 6))
        painter.setPen(Qt.PenStyle.NoPen)
        painter.setBrush(QColor(0, 0, 0, 160))
        painter.drawRoundedRect(text_rect, 4, 4)
        painter.setPen(DRAWING_LINE)
        painter.drawText(text_rect, Qt.AlignmentFlag.AlignCenter, self._hint)
        painter.restore()

    def _paint_markers(self, painter: QPainter, rect: QRectF) -> None:
        assert self._image is not None and self._markers is not None
        sx, sy = rect.width() / self._image.width(), rect.height() / self._image.height()
        uv = self._markers[np.all(np.isfinite(self._markers), axis=1)]
        if len(uv) == 0:
            return
        pts = [QPointF(rect.x() + (u + 0.5) * sx, rect.y() + (v + 0.5) * sy) for u, v in uv]
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setPen(QPen(MARKER_OUTLINE, 1.0))
        painter.setBrush(MARKER_FILL)
        for p in pts:
            painter.drawEllipse(p, 2.5, 2.5)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.setPen(QPen(MARKER_FILL, 2.0))
        painter.drawEllipse(pts[-1], 6.0, 6.0)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:  # noqa: N802 - Qt override
        self._set_hover(self.pixel_at(event.position()))
        if self._drawing is not None:
            assert self._press_pos is not None
            delta = event.position() - self._press_pos
            self._dragged = self._dragged or math.hypot(delta.x(), delta.y()) >= CLICK_SLOP_PX
            self._add_drawing_point(event.position())
            event.accept()
            return
        super().mouseMoveEvent(event)

    def leaveEvent(self, event) -> None:  # noqa: N802 - Qt override
        self._set_hover(None)
        super().leaveEvent(event)

    def _set_hover(self, pixel: tuple[int, int] | None) -> None:
        if pixel != self._hover:
            self._hover = pixel
            self.hovered.emit(pixel)

    @property
    def hover_pixel(self) -> tuple[int, int] | None:
        return self._hover


class _BarStrip(QWidget):
    def __init__(self, cmap: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._cmap = cmap
        self._image: QImage | None = None
        self.setFixedWidth(16)
        self.setSizePolicy(QSizePolicy.Policy.Fixed, QSizePolicy.Policy.Expanding)

    def paintEvent(self, event: QPaintEvent) -> None:  # noqa: N802 - Qt override
        h = max(1, self.height())
        if self._image is None or self._image.height() != h:
            self._image = rgb_to_qimage(colorbar_rgb(self._cmap, h, 1))
        painter = QPainter(self)
        painter.drawImage(QRectF(0, 0, self.width(), h), self._image)
        painter.setPen(QColor(90, 90, 95))
        painter.drawRect(0, 0, self.width() - 1, h - 1)
        painter.end()


class ColorBarWidget(QWidget):
    """A vertical colour bar with the display range's maximum at the top and minimum at the bottom.

    Parameters
    ----------
    cmap:
        Name of the colour map (see :mod:`thermoteach_app.ui.colormaps`).
    unit:
        Unit appended to the labels ("°C", "m").
    decimals:
        Digits after the decimal point in the labels.
    """

    def __init__(self, cmap: str, unit: str, decimals: int = 1, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.unit, self.decimals = unit, decimals
        self.max_label = QLabel("–")
        self.mid_label = QLabel("")
        self.min_label = QLabel("–")
        for label in (self.max_label, self.mid_label, self.min_label):
            label.setObjectName("colorbarLabel")
            label.setAlignment(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter)
        self.strip = _BarStrip(cmap)
        labels = QVBoxLayout()
        labels.setContentsMargins(0, 0, 0, 0)
        labels.addWidget(self.max_label, 0, Qt.AlignmentFlag.AlignTop)
        labels.addStretch(1)
        labels.addWidget(self.mid_label, 0)
        labels.addStretch(1)
        labels.addWidget(self.min_label, 0, Qt.AlignmentFlag.AlignBottom)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(4, 0, 0, 0)
        layout.setSpacing(4)
        layout.addWidget(self.strip)
        layout.addLayout(labels)
        self._range: tuple[float, float] | None = None

    @property
    def value_range(self) -> tuple[float, float] | None:
        return self._range

    def format_value(self, value: float) -> str:
        return f"{value:.{self.decimals}f} {self.unit}"

    def set_range(self, value_range: tuple[float, float] | None) -> None:
        """Show ``(lo, hi)`` (and the middle) on the labels, or dashes when there is no value."""
        self._range = value_range
        if value_range is None:
            self.max_label.setText("–")
            self.mid_label.setText("")
            self.min_label.setText("–")
        else:
            lo, hi = value_range
            self.min_label.setText(self.format_value(lo))
            self.mid_label.setText(self.format_value((lo + hi) / 2.0))
            self.max_label.setText(self.format_value(hi))
