"""Stream synchronization of a real sensor head: device clocks onto the host clock, nearest matching.

The depth/colour camera and the thermal camera run on their own clocks and at their own rates
(a RealSense at 30 Hz, a FLIR A35 at up to 60 Hz). Every stream's timestamps are first put on
one host clock (seconds); each depth frame is then paired with the thermal frame nearest in
time, if that one is within ``max_skew_s``; otherwise the depth frame is dropped and the reason
counted. A thermal frame is used at most once, so that the thermal timestamps of the frames
handed out (the estimator's clock) strictly increase.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")

#: Reasons a depth frame is dropped (keys of :attr:`NearestMatcher.drops`).
DROP_THERMAL_SKEW = "thermal_skew"
DROP_NO_THERMAL = "no_thermal"
DROP_RGB_SKEW = "rgb_skew"


class ClockMapper:
    """Map a device's timestamps onto the host clock by the minimum-latency offset.

    Every frame arrives at the host some non-negative latency after the device stamped it, so
    ``host_arrival - device_time = offset + latency`` and the smallest difference seen is the
    best estimate of the clock offset (plus the minimal transfer latency, which is the same for
    every frame). A device that stamps frames with the host clock already (RealSense global time)
    does not need one.

    Parameters
    ----------
    window:
        Number of recent frames the minimum is taken over, so that a slow drift between the two
        clocks is followed (600 frames: 10 s of a 60 Hz camera).
    """

    def __init__(self, window: int = 600) -> None:
        if window < 1:
            raise ValueError(f"ClockMapper window must be >= 1, got {window}")
        self._diffs: deque[float] = deque(maxlen=window)

    def to_host(self, device_time_s: float, host_arrival_s: float) -> float:
        """The host-clock time (s) of a frame stamped ``device_time_s`` that arrived at ``host_arrival_s``."""
        if not (math.isfinite(device_time_s) and math.isfinite(host_arrival_s)):
            raise ValueError(f"timestamps must be finite, got {device_time_s}, {host_arrival_s}")
        self._diffs.append(host_arrival_s - device_time_s)
        return device_time_s + min(self._diffs)

    @property
    def offset_s(self) -> float | None:
        """The current offset estimate host - device (s), or None before the first frame."""
        return min(self._diffs) if self._diffs else None


@dataclass(frozen=True)
class Stamped(Generic[T]):
    """An item (an image) with its host-clock time in seconds."""

    time_s: float
    item: T


class NearestMatcher(Generic[T]):
    """Pair reference times (depth frames) with the nearest buffered item (thermal frames).

    Parameters
    ----------
    max_skew_s:
        Largest accepted time difference between a depth frame and its thermal frame (s).
    capacity:
        Thermal frames kept (older ones are forgotten): 16 frames cover a quarter second at 60 Hz.
    """

    def __init__(self, max_skew_s: float, capacity: int = 16) -> None:
        if not (math.isfinite(max_skew_s) and max_skew_s > 0):
            raise ValueError(f"max_skew_s must be a positive number of seconds, got {max_skew_s}")
        self.max_skew_s = float(max_skew_s)
        self._buffer: deque[Stamped[T]] = deque(maxlen=capacity)
        self.drops: Counter[str] = Counter()
        self.matched = 0

    def push(self, time_s: float, item: T) -> None:
        """Add a thermal frame; frames must come in time order (an older one is ignored)."""
        if self._buffer and time_s <= self._buffer[-1].time_s:
            return
        self._buffer.append(Stamped(float(time_s), item))

    def needs_more(self, time_s: float) -> bool:
        """Whether a frame later than ``time_s`` could still be nearer: no buffered frame at or after it."""
        return not self._buffer or self._buffer[-1].time_s < time_s

    def match(self, time_s: float) -> Stamped[T] | None:
        """The buffered item nearest to ``time_s`` within ``max_skew_s``, or None (drop counted).

        The item returned and every older one leave the buffer: none is handed out twice.
        """
        if not self._buffer:
            self.drops[DROP_NO_THERMAL] += 1
            return None
        best = min(range(len(self._buffer)), key=lambda i: abs(self._buffer[i].time_s - time_s))
        hit = self._buffer[best]
        if abs(hit.time_s - time_s) > self.max_skew_s:
            self.drops[DROP_THERMAL_SKEW] += 1
            # Frames older than the reference can never match a later depth frame better.
            while self._buffer and self._buffer[0].time_s < time_s - self.max_skew_s:
                self._buffer.popleft()
            return None
        for _ in range(best + 1):
            self._buffer.popleft()
        self.matched += 1
        return hit

    def count_drop(self, reason: str) -> None:
        """Count a frame dropped for another reason (for example the colour frame's skew)."""
        self.drops[reason] += 1


__all__ = [
    "DROP_NO_THERMAL",
    "DROP_RGB_SKEW",
    "DROP_THERMAL_SKEW",
    "ClockMapper",
    "NearestMatcher",
    "Stamped",
]
