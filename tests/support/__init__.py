"""Shared test support: fakes and scene builders importable by every test (``tests.support.*``).

``tests.support.fakes`` is Qt-free (usable from tests/core); ``tests.support.qt`` needs PySide6.
"""
