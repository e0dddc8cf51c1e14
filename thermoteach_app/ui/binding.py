"""Connect a widget to a Qt-free model event (psygnal) for exactly the widget's lifetime.

psygnal holds only weak references to bound methods, but a Qt widget's Python wrapper can
outlive its C++ object (deleted by its parent): an event would then call into a deleted
widget. :func:`bind` disconnects the slot when Qt destroys the widget.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject


def bind(owner: QObject, signal: Any, slot: Callable[..., Any]) -> None:
    """Connect ``slot`` to the psygnal ``signal`` until ``owner`` is destroyed.

    Parameters
    ----------
    owner:
        The widget whose lifetime bounds the connection (usually ``slot.__self__``).
    signal:
        A psygnal ``SignalInstance`` of a core model.
    slot:
        Callable run in the emitting thread (models of the UI emit in the GUI thread).
    """
    signal.connect(slot)
    owner.destroyed.connect(lambda *_: signal.disconnect(slot, missing_ok=True))


def unbind(signal: Any, slot: Callable[..., Any]) -> None:
    """Disconnect ``slot`` from ``signal`` now (no error if it is not connected)."""
    signal.disconnect(slot, missing_ok=True)
