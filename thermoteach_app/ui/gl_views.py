"""The app's 3D views, where OpenGL is: the class to compose, or None on Qt's offscreen platforms."""

from __future__ import annotations

import importlib
from typing import Any


def opengl_view(module: str, name: str) -> Any:
    """Class ``name`` of ``module`` (a pyvistaqt view), or None where it cannot run.

    None on the ``offscreen`` and ``minimal`` platforms (no OpenGL context) and when the module
    cannot be imported (pyvista or VTK missing).
    """
    from PySide6.QtGui import QGuiApplication

    if QGuiApplication.platformName() in ("offscreen", "minimal"):
        return None
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        return None
