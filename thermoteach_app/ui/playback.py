"""A time slider with play/pause over a timed joint trajectory: poses the arm in a 3D view.

The trajectory is the core's (:meth:`RobotPath.trajectory`); the bar only samples it
(``JointTrajectory.sample``) and emits the joints. Its timer runs only while playing and is
stopped by :meth:`PlaybackBar.stop` (the page calls it when it closes).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from PySide6.QtCore import QElapsedTimer, Qt, QTimer, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QSlider, QStyle, QWidget

#: Slider steps per second of trajectory.
TICKS_PER_S = 100
#: Redraw period while playing (ms): 30 frames per second.
PLAY_PERIOD_MS = 33


class PlaybackBar(QWidget):
    """Play/pause, a time slider and the time, over a trajectory given by ``trajectory_fn``.

    ``trajectory_fn()`` returns the :class:`~thermoteach_app.core.robot.timing.JointTrajectory`
    to play, or raises ``ValueError`` saying why there is none (an unreachable waypoint); it is
    called again after :meth:`invalidate` (the path was edited).

    Signals
    -------
    pose(object)
        (6,) joint angles at the slider's time.
    """

    pose = Signal(object)

    def __init__(self, trajectory_fn: Callable[[], Any] | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.trajectory_fn = trajectory_fn
        self._trajectory: Any = None
        self.problem: str | None = None
        self.play_button = QPushButton()
        self.play_button.setCheckable(True)
        self.play_button.setToolTip("Play / pause the robot along the path")
        self.play_button.toggled.connect(self._on_play_toggled)
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setObjectName("playbackSlider")
        self.slider.valueChanged.connect(self._on_slider)
        self.time_label = QLabel("\N{EN DASH}")
        self.time_label.setMinimumWidth(120)
        title = QLabel("Robot playback")
        title.setObjectName("paneTitle")
        layout = QHBoxLayout(self)
        layout.setContentsMargins(6, 2, 6, 2)
        layout.addWidget(title)
        layout.addWidget(self.play_button)
        layout.addWidget(self.slider, 1)
        layout.addWidget(self.time_label)
        self.timer = QTimer(self)
        self.timer.setInterval(PLAY_PERIOD_MS)
        self.timer.timeout.connect(self._tick)
        self._clock = QElapsedTimer()
        self._t0 = 0.0
        self._show_play_state(False)
        self.invalidate()

    @property
    def trajectory(self) -> Any:
        """The trajectory played (computed on first use), or None (``problem`` says why)."""
        if self._trajectory is None and self.problem is None and self.trajectory_fn is not None:
            try:
                self._trajectory = self.trajectory_fn()
            except ValueError as exc:
                self.problem = str(exc)
            self._update_range()
        return self._trajectory

    @property
    def duration_s(self) -> float:
        t = self.trajectory
        return 0.0 if t is None else float(t.duration_s)

    @property
    def time_s(self) -> float:
        """The slider's time (s).

        Its last tick is the trajectory's end exactly: the ticks are 10 ms, the duration is not
        a whole number of them.
        """
        value = self.slider.value()
        if self._trajectory is not None and value >= self.slider.maximum():
            return float(self._trajectory.duration_s)
        return value / TICKS_PER_S

    def invalidate(self) -> None:
        """The path changed: drop the trajectory (recomputed when next needed) and rewind."""
        self.stop()
        self._trajectory = None
        self.problem = None if self.trajectory_fn is not None else "no path"
        self.slider.blockSignals(True)
        self.slider.setValue(0)
        self.slider.blockSignals(False)
        self._update_range(lazy=True)

    def _update_range(self, lazy: bool = False) -> None:
        has = self.trajectory_fn is not None and self.problem is None
        self.play_button.setEnabled(has)
        self.slider.setEnabled(has)
        if lazy:
            self.time_label.setText("\N{EN DASH}" if not has else "0.00 s")
            return
        if self._trajectory is None:
            self.slider.setRange(0, 0)
            self.time_label.setText("\N{EN DASH}")
            self.setToolTip(self.problem or "")
            return
        self.slider.setRange(0, max(int(np.ceil(self._trajectory.duration_s * TICKS_PER_S)), 1))
        self._show_time()

    def _show_time(self) -> None:
        self.time_label.setText(f"{self.time_s:.2f} / {self.duration_s:.2f} s")

    def seek(self, t_s: float) -> None:
        """Put the arm at time ``t_s`` of the trajectory (clamped)."""
        if self.trajectory is None:
            return
        if t_s >= self.duration_s:
            self.slider.setValue(self.slider.maximum())  # the end itself, not the nearest tick
        else:
            self.slider.setValue(int(round(max(t_s, 0.0) * TICKS_PER_S)))
        self._emit()

    def _on_slider(self, value: int) -> None:
        if self.trajectory is None:
            return
        if not self.timer.isActive():
            self._emit()

    def _emit(self) -> None:
        traj = self.trajectory
        if traj is None:
            return
        self._show_time()
        self.pose.emit(traj.sample([self.time_s])[0])

    def play(self) -> None:
        self.play_button.setChecked(True)

    def stop(self) -> None:
        """Pause (the timer stops)."""
        self.timer.stop()
        if self.play_button.isChecked():
            self.play_button.blockSignals(True)
            self.play_button.setChecked(False)
            self.play_button.blockSignals(False)
        self._show_play_state(False)

    def _on_play_toggled(self, on: bool) -> None:
        if not on:
            self.stop()
            return
        if self.trajectory is None:
            self.stop()
            return
        if self.time_s >= self.duration_s:
            self.slider.setValue(0)
        self._t0 = self.time_s
        self._clock.start()
        self.timer.start()
        self._show_play_state(True)

    def _tick(self) -> None:
        t = self._t0 + self._clock.elapsed() / 1000.0
        self.slider.blockSignals(True)
        self.slider.setValue(int(round(min(t, self.duration_s) * TICKS_PER_S)))
        self.slider.blockSignals(False)
        self._emit()
        if t >= self.duration_s:
            self.stop()

    def _show_play_state(self, playing: bool) -> None:
        icon = QStyle.StandardPixmap.SP_MediaPause if playing else QStyle.StandardPixmap.SP_MediaPlay
        self.play_button.setIcon(self.style().standardIcon(icon))
        self.play_button.setText("Pause" if playing else "Play")
