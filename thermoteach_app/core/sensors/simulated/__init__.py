"""The simulated teaching cell: scene, heat trace, ray-cast sensors, chessboard views.

``SimulatedCell(SimulationConfig(...))`` is the default :class:`~thermoteach_app.core.sensors.base.Sensor`
of the app, the CLI and the tests (see docs/simulator.md). open3d, scipy and OpenCV are imported
only when a cell is built.
"""

from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

__all__ = ["SimulatedCell", "SimulationConfig"]
