"""The :class:`Sensor` protocol: any source of synchronized RGB-D-T frames.

The simulated teaching cell, the recording replayer and real hardware backends all implement
it, so the rest of the program never knows which one it is reading from.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from thermoteach_app.core.frames import Frame, FrameTruth, Rig


class SensorError(RuntimeError):
    """A sensor could not deliver (device lost, file unreadable, end of a source that cannot end)."""


@runtime_checkable
class Sensor(Protocol):
    """A source of synchronized RGB-D-T frames.

    ``read()`` returns the next frame, or None when a finite source (a recording, a finite
    simulation) is exhausted. ``rig`` is the calibration the frames must be fused with.
    """

    @property
    def rig(self) -> Rig: ...

    @property
    def frame_rate_hz(self) -> float: ...

    def read(self) -> Frame | None: ...

    def truth(self) -> FrameTruth | None:
        """Ground truth of the frame last read, or None (real sensors, recordings without truth)."""
        ...

    def metadata(self) -> dict[str, Any]:
        """Description of the source (sensor models, serials, simulation parameters) for a recording."""
        ...

    def close(self) -> None: ...
