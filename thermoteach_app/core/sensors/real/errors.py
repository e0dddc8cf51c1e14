"""Errors of the real device backends, and the one place that imports a device SDK."""

from __future__ import annotations

import importlib
from types import ModuleType

from thermoteach_app.core.sensors.base import SensorError
from thermoteach_app.errors import ThermoTeachError


class DeviceError(ThermoTeachError, SensorError):
    """A real device could not be opened or stopped delivering (the CLI prints it as one line)."""


class MissingSdkError(DeviceError):
    """The SDK of a device backend is not installed; the message says what to install."""


def import_sdk(module: str, package: str, extra: str, device: str) -> ModuleType:
    """Import a device SDK (only ever called from a backend's ``connect()``).

    Parameters
    ----------
    module:
        Module name (``"pyrealsense2"``, ``"harvesters.core"``).
    package, extra:
        PyPI package to install and the optional-dependency extra of thermoteach that has it.
    device:
        What needs it, for the message.

    Raises
    ------
    MissingSdkError
        If the module cannot be imported.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingSdkError(
            f"{device} needs the Python package {package!r}, which is not installed ({exc}); "
            f"install it with: pip install {package}  (or: pip install 'thermoteach[{extra}]')"
        ) from None


__all__ = ["DeviceError", "MissingSdkError", "import_sdk"]
