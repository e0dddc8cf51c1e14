"""The Teach step: the live panes, the thermal range, Record/Stop and the processing after a take.

:class:`TeachControlsWidget` is a view over the :class:`~thermoteach_app.core.session.LiveSession`
(recording state, frames written) and the :class:`~thermoteach_app.core.cell_status.CellStatus`
(where the session lies, for the disk space). The Record button triggers the window's Record
action; the window does the recording and the processing.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFrame,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QSizePolicy,
    QVBoxLayout,
    QWidget,
)

from thermoteach_app.core.cell_status import CellStatus
from thermoteach_app.core.frames import Frame, FrameTruth
from thermoteach_app.core.session import LiveSession
from thermoteach_app.core.thermal_display import ThermalDisplay
from thermoteach_app.ui.binding import bind, unbind
from thermoteach_app.ui.sensor_view import SensorViewsWidget
from thermoteach_app.ui.sources import DRAWN_STROKE, STROKE_PRESETS
from thermoteach_app.ui.thermal_controls import ThermalRangeWidget

if TYPE_CHECKING:
    from thermoteach_app.core.live_estimate import LivePoints

#: Finger speeds the simulated take offers (mm/s): a calm teaching stroke is 20 to 50.
SPEED_RANGE_MM_S = (5.0, 150.0)
DEFAULT_SPEED_MM_S = 30.0
#: Mean pressure of the simulated finger, normalized (the simulator's ``pressure``).
PRESSURE_RANGE = (0.3, 2.0)
DEFAULT_PRESSURE = 1.0
#: How the stroke box names a stroke drawn over the RGB image.
DRAWN_LABEL = "Drawn"
#: Shown over the RGB image while the technician can draw there.
DRAW_HINT = "Drag over the object to draw a stroke"


def format_elapsed(seconds: float) -> str:
    """``m:ss.s``."""
    m, s = divmod(max(0.0, seconds), 60.0)
    return f"{int(m)}:{s:04.1f}"


def format_bytes(n: float) -> str:
    """Bytes in B, kB, MB, GB or TB (powers of 1000, as disk makers count)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} TB"


def free_space(folder: Path | None) -> int | None:
    """Bytes free on the disk of ``folder`` (its nearest existing parent), or None."""
    p = folder
    while p is not None and not p.exists():
        p = p.parent if p.parent != p else None
    if p is None:
        return None
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


class TeachControlsWidget(QFrame):
    """Record/Stop, elapsed time, frames, disk space, the simulated finger's stroke and the processing.

    Signals
    -------
    cancel_requested()
        The technician pressed Cancel while a take is processed.
    """

    cancel_requested = Signal()

    def __init__(
        self, live: LiveSession, status: CellStatus, record_action: QAction, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.live, self.status, self.record_action = live, status, record_action
        self.setObjectName("teachControls")
        self.record_button = QPushButton()
        self.record_button.setObjectName("recordButton")
        self.record_button.setMinimumSize(220, 64)
        self.record_button.setSizePolicy(QSizePolicy.Policy.Fixed, QSizePolicy.Policy.Fixed)
        self.record_button.clicked.connect(record_action.trigger)
        record_action.changed.connect(self._sync_button)

        self.elapsed_label = QLabel()
        self.frames_label = QLabel()
        self.disk_label = QLabel()
        self.live_label = QLabel("–")
        self.live_label.setToolTip(
            "Contact points estimated while recording (green marks on the images), and the frames "
            "the live estimate skipped to keep up; the final path is computed from every frame after Stop"
        )
        for label in (self.elapsed_label, self.frames_label, self.disk_label, self.live_label):
            label.setObjectName("teachFigure")
        # widths for the longest figures, so the panel does not shift as they change
        metrics = self.live_label.fontMetrics()
        self.live_label.setMinimumWidth(metrics.horizontalAdvance("9999 contact points, 999 frames skipped"))
        self.elapsed_label.setMinimumWidth(metrics.horizontalAdvance("00:00:00.0"))
        figures = QGridLayout()
        figures.addWidget(QLabel("Elapsed"), 0, 0)
        figures.addWidget(self.elapsed_label, 0, 1)
        figures.addWidget(QLabel("Frames"), 1, 0)
        figures.addWidget(self.frames_label, 1, 1)
        figures.addWidget(QLabel("Disk free"), 2, 0)
        figures.addWidget(self.disk_label, 2, 1)
        figures.addWidget(QLabel("Live estimate"), 3, 0)
        figures.addWidget(self.live_label, 3, 1)

        self.stroke_box = QComboBox()
        for name in STROKE_PRESETS:
            self.stroke_box.addItem(name.capitalize(), name)
        self.stroke_box.setToolTip(
            "The stroke the simulated finger performs when you press Record; drag over the object "
            "in the RGB pane to draw your own ('Drawn')"
        )
        self._drawn: tuple[tuple[float, float], ...] | None = None
        self.clear_drawing_button = QPushButton("Clear drawing")
        self.clear_drawing_button.setToolTip("Forget the stroke drawn over the RGB image")
        self.clear_drawing_button.setEnabled(False)
        self.speed_box = QDoubleSpinBox()
        self.speed_box.setRange(*SPEED_RANGE_MM_S)
        self.speed_box.setDecimals(0)
        self.speed_box.setSingleStep(5.0)
        self.speed_box.setSuffix(" mm/s")
        self.speed_box.setValue(DEFAULT_SPEED_MM_S)
        self.speed_box.setToolTip("Speed of the simulated finger along the surface")
        self.pressure_box = QDoubleSpinBox()
        self.pressure_box.setRange(*PRESSURE_RANGE)
        self.pressure_box.setDecimals(1)
        self.pressure_box.setSingleStep(0.1)
        self.pressure_box.setSuffix(" \N{MULTIPLICATION SIGN} nominal")
        self.pressure_box.setValue(DEFAULT_PRESSURE)
        self.pressure_box.setToolTip(
            "Mean pressure of the simulated finger: 0.5 a light touch (a smaller contact patch, a "
            "fainter trace), 1.5 a firm one"
        )
        self.sim_box = QFrame()
        self.sim_box.setObjectName("simBox")
        sim = QGridLayout(self.sim_box)
        sim.setContentsMargins(8, 4, 8, 4)
        sim.addWidget(QLabel("Simulated finger"), 0, 0, 1, 2)
        sim.addWidget(QLabel("Stroke"), 1, 0)
        sim.addWidget(self.stroke_box, 1, 1)
        sim.addWidget(QLabel("Speed"), 2, 0)
        sim.addWidget(self.speed_box, 2, 1)
        sim.addWidget(QLabel("Pressure"), 3, 0)
        sim.addWidget(self.pressure_box, 3, 1)
        sim.addWidget(self.clear_drawing_button, 1, 2)

        self.progress_label = QLabel("")
        self.progress_bar = QProgressBar()
        self.progress_bar.setMinimumWidth(240)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.clicked.connect(self.cancel_requested)
        self.progress_box = QWidget()
        prog = QVBoxLayout(self.progress_box)
        prog.setContentsMargins(0, 0, 0, 0)
        prog.addWidget(self.progress_label)
        row = QHBoxLayout()
        row.addWidget(self.progress_bar, 1)
        row.addWidget(self.cancel_button)
        prog.addLayout(row)
        self.progress_box.setVisible(False)

        self.hint_label = QLabel("")
        self.hint_label.setObjectName("teachHint")
        self.hint_label.setWordWrap(True)
        # the hint takes the width left over and wraps in it; its text never pushes the rest
        self.hint_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)

        layout = QHBoxLayout(self)
        layout.setContentsMargins(8, 6, 8, 6)
        layout.setSpacing(16)
        layout.addWidget(self.record_button, 0, Qt.AlignmentFlag.AlignVCenter)
        layout.addLayout(figures)
        layout.addWidget(self.sim_box)
        layout.addWidget(self.progress_box, 1)
        layout.addWidget(self.hint_label, 1)

        bind(self, live.frame_changed, self._on_frame)
        bind(self, live.recording_changed, self._on_recording_changed)
        bind(self, status.changed, self._refresh_figures)
        self._sync_button()
        self._refresh_figures()

    def disconnect_session(self) -> None:
        unbind(self.live.frame_changed, self._on_frame)
        unbind(self.live.recording_changed, self._on_recording_changed)
        unbind(self.status.changed, self._refresh_figures)

    # -- state ------------------------------------------------------------------------------
    @property
    def stroke(self) -> str:
        return str(self.stroke_box.currentData())

    @property
    def speed_m_s(self) -> float:
        return self.speed_box.value() / 1000.0

    @property
    def pressure(self) -> float:
        """Mean pressure of the simulated finger, normalized (1 = nominal)."""
        return float(self.pressure_box.value())

    @property
    def drawn_polyline_object_m(self) -> tuple[tuple[float, float], ...] | None:
        """The drawn stroke's (x, y) points (m, object frame) the "Drawn" entry performs, or None."""
        return self._drawn

    def set_drawn_stroke(
        self, polyline_object_m: tuple[tuple[float, float], ...] | None, length_m: float = 0.0
    ) -> None:
        """Add (and select) the "Drawn" stroke performing ``polyline_object_m``; None removes it (back to a preset)."""
        self._drawn = polyline_object_m
        index = self.stroke_box.findData(DRAWN_STROKE)
        if polyline_object_m is None:
            if index >= 0:
                self.stroke_box.removeItem(index)  # the box selects a neighbouring preset
        else:
            if index < 0:
                self.stroke_box.addItem(DRAWN_LABEL, DRAWN_STROKE)
                index = self.stroke_box.count() - 1
            self.stroke_box.setItemData(
                index,
                f"Your drawn stroke, {1e3 * length_m:.0f} mm on the object",
                Qt.ItemDataRole.ToolTipRole,
            )
            self.stroke_box.setCurrentIndex(index)
        self.clear_drawing_button.setEnabled(polyline_object_m is not None and not self.live.is_recording)

    def set_simulated(self, simulated: bool) -> None:
        """Show the simulated finger's choices only when the source is the simulated cell."""
        self.sim_box.setVisible(simulated)

    def set_hint(self, text: str) -> None:
        self.hint_label.setText(text)

    def show_progress(self, stage: str, done: int, total: int) -> None:
        """Show the processing: ``total`` -1 = unknown (a busy bar)."""
        self.progress_box.setVisible(True)
        self.hint_label.setVisible(False)
        self.progress_label.setText(
            f"Computing the {stage}\N{HORIZONTAL ELLIPSIS}"
            + (f" frame {done} of {total}" if total > 0 else "")
        )
        if total > 0:
            self.progress_bar.setRange(0, total)
            self.progress_bar.setValue(done)
        else:
            self.progress_bar.setRange(0, 0)

    def show_live_points(self, snapshot: LivePoints | None) -> None:
        """The live estimate's figures: points so far and frames skipped (None: no estimate)."""
        if snapshot is None:
            self.live_label.setText("–")
            return
        text = f"{snapshot.count} contact points"
        if snapshot.frames_skipped:
            text += f", {snapshot.frames_skipped} frames skipped"
        self.live_label.setText(text)

    def hide_progress(self) -> None:
        self.progress_box.setVisible(False)
        self.hint_label.setVisible(True)

    # -- events -----------------------------------------------------------------------------
    def _sync_button(self) -> None:
        action = self.record_action
        keys = action.shortcut().toString()
        recording = self.live.is_recording
        symbol = "\N{BLACK SQUARE}" if recording else "\N{BLACK CIRCLE}"
        word = "Stop" if recording else "Record"
        self.record_button.setText(f"{symbol}  {word}   ({keys})" if keys else f"{symbol}  {word}")
        self.record_button.setEnabled(action.isEnabled())
        self.record_button.setToolTip(action.toolTip())
        self.record_button.setProperty("recording", recording)
        self.record_button.style().unpolish(self.record_button)
        self.record_button.style().polish(self.record_button)

    def _on_recording_changed(self, recording: bool) -> None:
        self._sync_button()
        self.stroke_box.setEnabled(not recording)
        self.speed_box.setEnabled(not recording)
        self.pressure_box.setEnabled(not recording)
        self.clear_drawing_button.setEnabled(self._drawn is not None and not recording)
        self._refresh_figures()

    def _on_frame(self, frame: Frame, truth: FrameTruth | None) -> None:
        if self.live.is_recording:
            self._refresh_figures()

    def _refresh_figures(self) -> None:
        live = self.live
        self.elapsed_label.setText(format_elapsed(live.recording_elapsed_s))
        self.frames_label.setText(str(live.recorded_frames))
        free = free_space(self.status.session_folder or self.status.sessions_root)
        self.disk_label.setText("–" if free is None else format_bytes(free))


class TeachPage(QWidget):
    """The live panes (and the live 3D pane, if given) with the thermal range controls above and the teaching controls below."""

    def __init__(
        self,
        live: LiveSession,
        display: ThermalDisplay,
        status: CellStatus,
        record_action: QAction,
        parent: QWidget | None = None,
        cloud_view: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.range_widget = ThermalRangeWidget(display)
        self.views = SensorViewsWidget(live, display=display, cloud_view=cloud_view)
        self.controls = TeachControlsWidget(live, status, record_action)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.setSpacing(4)
        layout.addWidget(self.range_widget)
        layout.addWidget(self.views, 1)
        layout.addWidget(self.controls)

    def disconnect_session(self) -> None:
        self.views.disconnect_session()
        self.controls.disconnect_session()
