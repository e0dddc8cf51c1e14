"""The app's dark, neutral theme: Fusion style, a grey palette and a small style sheet.

Dark surroundings keep the eye on the images (the convention of imaging tools such as napari);
the grey is neutral so that it does not tint the perceived colours of the colour maps.
"""

from __future__ import annotations

from PySide6.QtGui import QColor, QPalette
from PySide6.QtWidgets import QApplication

_WINDOW = QColor(38, 40, 44)
_BASE = QColor(28, 29, 32)
_TEXT = QColor(222, 224, 228)
_DIM = QColor(140, 143, 150)
_ACCENT = QColor(64, 156, 255)

STYLE_SHEET = """
QFrame#sensorPane { border: 1px solid #2c2e33; border-radius: 4px; background: #26282c; }
QLabel#paneTitle { font-weight: bold; font-size: 11pt; color: #e6e8ec; }
QLabel#paneInfo { color: #8c8f96; }
QLabel#paneReadout { color: #c8cbd2; font-family: monospace; }
QLabel#colorbarLabel { color: #c8cbd2; font-family: monospace; }
QStatusBar QLabel { color: #c8cbd2; padding: 0 8px; }
QToolBar { border: none; spacing: 4px; padding: 2px; }
QToolButton { padding: 3px 8px; }
QSplitter::handle { background: #1e1f22; }
"""


def dark_palette() -> QPalette:
    """The palette of the dark theme."""
    p = QPalette()
    roles = QPalette.ColorRole
    p.setColor(roles.Window, _WINDOW)
    p.setColor(roles.WindowText, _TEXT)
    p.setColor(roles.Base, _BASE)
    p.setColor(roles.AlternateBase, _WINDOW)
    p.setColor(roles.ToolTipBase, _BASE)
    p.setColor(roles.ToolTipText, _TEXT)
    p.setColor(roles.Text, _TEXT)
    p.setColor(roles.Button, QColor(50, 52, 57))
    p.setColor(roles.ButtonText, _TEXT)
    p.setColor(roles.BrightText, QColor(255, 90, 90))
    p.setColor(roles.Highlight, _ACCENT)
    p.setColor(roles.HighlightedText, QColor(255, 255, 255))
    for role in (roles.Text, roles.ButtonText, roles.WindowText):
        p.setColor(QPalette.ColorGroup.Disabled, role, _DIM)
    return p


def apply_theme(app: QApplication) -> None:
    """Give ``app`` the dark theme."""
    app.setStyle("Fusion")
    app.setPalette(dark_palette())
    app.setStyleSheet(STYLE_SHEET)
