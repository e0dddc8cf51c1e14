"""Fixtures of the robot path tests; the builders live in robot_support.py."""

import pytest
from robot_support import plan, stroke_sensor


@pytest.fixture
def good_path():
    """A UR5e path over a gentle S stroke on a flat part; passes every check."""
    p, n = stroke_sensor()
    return plan(p, n)
