"""Small, fast simulated cells shared by the simulator tests (module-scoped: building one costs ~1 s)."""

from __future__ import annotations

import pytest
from sim_support import FAST

from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig


@pytest.fixture(scope="module")
def plate_cell() -> SimulatedCell:
    """The default plate/line stroke on ABS at a quarter of the 3D sensor's resolution."""
    return SimulatedCell(SimulationConfig(seed=3, **FAST))


@pytest.fixture(scope="module")
def plate_cell_half() -> SimulatedCell:
    """The default stroke at half resolution (finer depth for the plane and occlusion checks)."""
    return SimulatedCell(SimulationConfig(seed=5, depth_scale=0.5, rgb_scale=0.25))
