"""Errors the user can act on. Their message names the file or field and the problem."""

from __future__ import annotations

from pathlib import Path


class ThermoTeachError(Exception):
    """Base of every error that the CLI prints as one line and the app shows in a dialog."""


class InputFileError(ThermoTeachError):
    """A file the user gave is missing, truncated, corrupt or has wrong content.

    The message always starts with the path, so that the user knows which file to look at.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
