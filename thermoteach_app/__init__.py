"""ThermoTeach: teach a robot a path by sliding a finger over a workpiece."""

__version__ = "0.1.0"
