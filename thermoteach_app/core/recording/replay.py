"""A :class:`~thermoteach_app.core.sensors.base.Sensor` that plays a recording back."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from thermoteach_app.core.frames import Frame, FrameTruth, Rig, StrokeTruth
from thermoteach_app.core.recording.reader import Recording
from thermoteach_app.core.sensors.base import SensorError

#: Frame rate reported for a recording that has neither a nominal rate nor two frames to measure
#: one from: any positive value keeps callers that divide by it safe, and such a recording plays a
#: single frame anyway.
_FALLBACK_RATE_HZ = 1.0


class ReplaySensor:
    """Play a recording's frames through the live-sensor interface.

    Parameters
    ----------
    path:
        The recording folder (validated on open; :class:`RecordingError` if bad).
    loop:
        Start over after the last frame instead of ending (``read()`` returning None). Looped
        frames get increasing indices and timestamps shifted by whole passes, so that time keeps
        running forward: one pass lasts the recording's duration plus one frame interval.
    realtime:
        Pace ``read()`` to the recorded timestamps (sleeps), as a live sensor would deliver.
    """

    def __init__(self, path: str | Path, *, loop: bool = False, realtime: bool = False) -> None:
        self.recording = Recording.open(path)
        self.loop = loop
        self.realtime = realtime
        self._served = 0
        self._last_truth: FrameTruth | None = None
        self._t0_wall: float | None = None
        self._closed = False
        times = self.recording.times_s()
        self._t_first = float(times[0]) if times.size else 0.0
        self._pass_s = self.recording.duration_s + 1.0 / self.frame_rate_hz

    @property
    def rig(self) -> Rig:
        return self.recording.rig

    @property
    def frame_rate_hz(self) -> float:
        """Nominal rate from the metadata, else the measured mean rate, else 1 Hz."""
        return self.recording.frame_rate_hz or self.recording.measured_frame_rate_hz or _FALLBACK_RATE_HZ

    def read(self) -> Frame | None:
        """The next frame, or None at the end of the recording (never None when looping, unless empty)."""
        if self._closed:
            raise SensorError(f"{self.recording.path}: replay sensor is closed")
        n = len(self.recording)
        if n == 0 or (self._served >= n and not self.loop):
            self._last_truth = None
            return None
        passes, j = divmod(self._served, n)
        frame = self.recording.frame(j)
        shift = passes * self._pass_s
        frame.timestamps = {k: v + shift for k, v in frame.timestamps.items()}
        frame.index = self._served
        self._last_truth = self.recording.truth(j)
        self._served += 1
        if self.realtime:
            self._pace(frame.time_s - self._t_first)
        return frame

    def _pace(self, offset_s: float) -> None:
        now = time.monotonic()
        if self._t0_wall is None:
            self._t0_wall = now - offset_s
        delay = self._t0_wall + offset_s - now
        if delay > 0:
            time.sleep(delay)

    def truth(self) -> FrameTruth | None:
        """Ground truth recorded with the frame last read, or None."""
        return self._last_truth

    def stroke_truth(self) -> StrokeTruth | None:
        """The recording's stroke ground truth, or None."""
        return self.recording.stroke_truth()

    def metadata(self) -> dict[str, Any]:
        return {
            "kind": "replay",
            "recording": str(self.recording.path),
            "loop": self.loop,
            "source": self.recording.metadata["sensor"],
        }

    def close(self) -> None:
        self._closed = True

    def __enter__(self) -> ReplaySensor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
