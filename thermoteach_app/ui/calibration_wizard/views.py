"""Small views of the calibration wizard: the live image with ordered corners, the coverage map and bars."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QGridLayout, QLabel, QProgressBar, QWidget

from thermoteach_app.core.calibration.coverage import CoverageState
from thermoteach_app.ui.colormaps import apply_colormap
from thermoteach_app.ui.image_widgets import rgb_to_qimage

BAR_LABELS = {
    "cells": "image cells",
    "tilt_lr": "tilt left / right",
    "tilt_ud": "tilt up / down",
    "distance": "distance",
    "views": "views",
}


def thermal_rgb(thermal_c: NDArray) -> NDArray[np.uint8]:
    """Colour a radiometric frame (degrees C) with inferno over its robust range."""
    t = np.asarray(thermal_c, float)
    lo, hi = np.nanpercentile(t, [1, 99])
    return apply_colormap(t, float(lo), float(hi) if hi > lo else float(lo) + 1.0, "inferno")


def image_with_corners(rgb: NDArray[np.uint8], corners: NDArray[np.float64] | None, cols: int) -> QImage:
    """``rgb`` (H, W, 3) with the detected corners drawn in board order.

    Rows go from red (the first row) to blue; the first corner has a ring and the board's x
    axis an arrow, so the technician sees the board's orientation.
    """
    img = rgb_to_qimage(rgb)
    if corners is None:
        return img
    p = QPainter(img)
    p.setRenderHint(QPainter.RenderHint.Antialiasing)
    c = np.asarray(corners).reshape(-1, cols, 2)
    n = len(c)
    scale = max(1.0, rgb.shape[1] / 400)
    for r, row in enumerate(c):
        f = r / max(1, n - 1)
        col = QColor.fromRgbF(1.0 - f, 0.3, f)
        p.setPen(QPen(col, 1.5 * scale))
        pts = [QPointF(float(u) + 0.5, float(v) + 0.5) for u, v in row]
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            p.drawLine(a, b)
        for q in pts:
            p.drawEllipse(q, 1.8 * scale, 1.8 * scale)
    first = QPointF(float(c[0, 0, 0]) + 0.5, float(c[0, 0, 1]) + 0.5)
    p.setPen(QPen(QColor(255, 255, 0), 2 * scale))
    p.drawEllipse(first, 6 * scale, 6 * scale)
    end = QPointF(float(c[0, 1, 0]) + 0.5, float(c[0, 1, 1]) + 0.5)
    p.drawLine(first, end)
    p.end()
    return img


class CoverageMapWidget(QWidget):
    """The image's cells shaded by how many corners the views put there; the suggested spot as a cross."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._state: CoverageState | None = None
        self._size = (4, 3)
        self.setMinimumSize(160, 110)

    def set_state(self, state: CoverageState | None, image_size: tuple[int, int]) -> None:
        self._state, self._size = state, image_size
        self.update()

    def paintEvent(self, event) -> None:  # noqa: N802 - Qt override
        p = QPainter(self)
        p.fillRect(self.rect(), QColor(18, 18, 20))
        w, h = self._size
        s = min(self.width() / w, self.height() / h)
        box = QRectF((self.width() - w * s) / 2, (self.height() - h * s) / 2, w * s, h * s)
        st = self._state
        if st is not None:
            rows, cols = st.counts.shape
            cw, ch = box.width() / cols, box.height() / rows
            for i in range(rows):
                for j in range(cols):
                    rect = QRectF(box.left() + j * cw, box.top() + i * ch, cw, ch).adjusted(1, 1, -1, -1)
                    if st.covered[i, j]:
                        color = QColor(60, 170, 90)
                    elif st.counts[i, j] > 0:
                        color = QColor(170, 140, 40)
                    else:
                        color = QColor(60, 60, 66)
                    p.fillRect(rect, color)
                    p.setPen(QColor(230, 230, 230))
                    p.drawText(rect, Qt.AlignmentFlag.AlignCenter, str(int(st.counts[i, j])))
            if st.suggestion is not None:
                u, v = st.suggestion.centre_px
                x, y = box.left() + u * s, box.top() + v * s
                p.setPen(QPen(QColor(255, 255, 255), 2))
                p.drawLine(QPointF(x - 8, y), QPointF(x + 8, y))
                p.drawLine(QPointF(x, y - 8), QPointF(x, y + 8))
        p.setPen(QColor(120, 120, 130))
        p.drawRect(box)
        p.end()


class CoverageBars(QWidget):
    """One bar per coverage figure (image cells, tilts, distance, views), 0 to 100 %."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        grid = QGridLayout(self)
        grid.setContentsMargins(0, 0, 0, 0)
        self.bars: dict[str, QProgressBar] = {}
        for k, (key, label) in enumerate(BAR_LABELS.items()):
            bar = QProgressBar()
            bar.setRange(0, 100)
            bar.setTextVisible(True)
            grid.addWidget(QLabel(label), k, 0)
            grid.addWidget(bar, k, 1)
            self.bars[key] = bar

    def set_state(self, state: CoverageState | None) -> None:
        for key, bar in self.bars.items():
            bar.setValue(int(round(100 * (state.bars[key] if state is not None else 0.0))))
        if state is not None:
            lo, hi = state.tilt_lr_deg
            self.bars["tilt_lr"].setFormat(f"{lo:+.0f}..{hi:+.0f} deg")
            lo, hi = state.tilt_ud_deg
            self.bars["tilt_ud"].setFormat(f"{lo:+.0f}..{hi:+.0f} deg")
            lo, hi = state.distance_m
            self.bars["distance"].setFormat(f"{lo:.2f}..{hi:.2f} m")
            self.bars["views"].setFormat(f"{state.n_views}")
            self.bars["cells"].setFormat(f"{int(state.covered.sum())}/{state.covered.size}")
