"""The ThermoTeach operator UI (PySide6): views over the Qt-free models of :mod:`thermoteach_app.core`.

Widgets take their model in the constructor and listen to its events; work off the GUI thread
lives only in :mod:`thermoteach_app.ui.workers`.
"""
