"""UI tests: offscreen Qt platform (no display needed) and a guard against leaked threads/timers."""

import os
import sys
from pathlib import Path

# `tests.support` must be importable also under a bare `pytest` (`python -m pytest` puts the
# repository on sys.path by itself; pyproject's pytest `pythonpath = ["."]` would do it for both).
_REPO = str(Path(__file__).resolve().parents[2])
if _REPO not in sys.path:
    sys.path.insert(0, _REPO)

# Before anything imports Qt. setdefault: a job that runs 3D widget tests under Xvfb can ask
# for QT_QPA_PLATFORM=xcb instead.
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest  # noqa: E402

from tests.support.qt import QtLeakGuard  # noqa: E402


@pytest.fixture(autouse=True)
def _no_dangling_qt(monkeypatch, qtbot):
    """Fail a test that leaves a QThread running or a QTimer active (napari's guard)."""
    guard = QtLeakGuard().install(monkeypatch)
    yield guard
    leaks = guard.leaks()
    if leaks:
        pytest.fail("test left Qt work running:\n  " + "\n  ".join(leaks), pytrace=False)


@pytest.fixture(autouse=True)
def dialogs(monkeypatch):
    """Capture QMessageBox's modal dialogs as (title, message): a test never blocks on one.

    A test that expects a dialog asks for this fixture and checks the list.
    """
    from PySide6.QtWidgets import QMessageBox

    shown: list[tuple[str, str]] = []

    def capture(parent, title, text, *args, **kwargs):
        shown.append((title, text))
        return QMessageBox.StandardButton.Ok

    for name in ("critical", "warning", "information", "question", "about"):
        monkeypatch.setattr(QMessageBox, name, staticmethod(capture))
    return shown


@pytest.fixture
def make_window(qtbot):
    """Build a shown MainWindow over a session (closed by qtbot at teardown, which stops its worker)."""
    from thermoteach_app.ui.main_window import MainWindow

    windows = []  # strong references: qtbot keeps only weak ones, and a collected window would
    # take its worker down with it without stopping the thread

    def make(session, **kwargs):
        window = MainWindow(session, **kwargs)
        windows.append(window)
        qtbot.addWidget(window)
        window.resize(1200, 500)
        window.show()
        qtbot.waitExposed(window)
        return window

    yield make
    for window in windows:
        window.close()
