"""The guided simulated session meets issue 11's targets against the simulator's true rig."""

from __future__ import annotations

import pytest

from thermoteach_app.core.calibration.evaluate import rig_error
from thermoteach_app.core.calibration.guided import guided_session


@pytest.fixture(scope="module")
def guided():
    session, rig, log = guided_session(22, seed=3, rgb_scale=0.4, depth_scale=0.4)
    res = session.compute()
    return session, res, rig, log


@pytest.mark.slow
@pytest.mark.timeout(900)  # renders and detects 22 views
def test_guided_session_follows_hints_and_meets_the_targets(guided):
    session, res, rig, log = guided
    assert set(log.hints) == {"rgb", "thermal", "extrinsics"}
    assert any("corner" in h for h in log.hints["rgb"])
    assert len(session.touch_points) >= 8
    err = rig_error(rig, session.rig(res), distance_m=1.0)
    for name in ("rgb", "thermal"):
        assert err.field[name].max_px <= 0.5, (name, err.field[name])
        assert err.translation_mm[name] <= 1.0
        assert err.rotation_deg[name] <= 0.1
    assert err.robot_mm <= 0.5


def test_random_poses_miss_the_rgb_corners(computed_session):
    """The session of issue 11's report: random poses leave several px at the RGB image corners."""
    session, res, rig = computed_session
    err = rig_error(rig, session.rig(res))
    assert err.field["rgb"].corner_px > 1.0
