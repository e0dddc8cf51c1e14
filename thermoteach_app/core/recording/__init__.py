"""Crash-safe recordings: a documented folder of PNG frames, an append-only index and metadata.

See ``docs/recording-format.md`` for the format. :class:`RecordingWriter` and :func:`record`
write one, :class:`Recording` reads and validates it, :class:`ReplaySensor` plays it back as a
:class:`~thermoteach_app.core.sensors.base.Sensor`.
"""

from thermoteach_app.core.recording.format import (
    DEPTH_ENCODING,
    FORMAT_NAME,
    FORMAT_VERSION,
    RGB_ENCODING,
    THERMAL_ENCODING,
    PngOptions,
    RecordingError,
    StreamEncoding,
)
from thermoteach_app.core.recording.reader import Recording
from thermoteach_app.core.recording.replay import ReplaySensor
from thermoteach_app.core.recording.writer import RecordingWriter, record

__all__ = [
    "DEPTH_ENCODING",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "RGB_ENCODING",
    "THERMAL_ENCODING",
    "PngOptions",
    "Recording",
    "RecordingError",
    "RecordingWriter",
    "ReplaySensor",
    "StreamEncoding",
    "record",
]
