"""The one-line reason process gives when a recording yields no or few contact points."""

from __future__ import annotations

import numpy as np
import pytest

from thermoteach_app.core.contact_path import ContactPath
from thermoteach_app.core.estimator import EstimatorConfig
from thermoteach_app.core.estimator.pipeline import EstimatorStats
from thermoteach_app.core.estimator.source import shortfall_reason
from thermoteach_app.core.frames import BASE, SENSOR
from thermoteach_app.core.geometry import Transform


def _empty_path(stats: EstimatorStats, n_points: int = 0) -> ContactPath:
    return ContactPath(
        times_s=np.arange(n_points, dtype=np.float64),
        positions_sensor_m=np.zeros((n_points, 3)),
        normals_sensor=np.tile([0.0, 0.0, -1.0], (n_points, 1)),
        confidence=np.ones(n_points),
        frame_indices=np.arange(n_points, dtype=np.int64),
        T_base_sensor=Transform.identity(SENSOR, BASE),
        recording=None,
        method="divergence",
        parameters={"estimator": EstimatorConfig().to_dict(), "estimator_stats": stats.to_dict()},
        gaps=[],
    )


def test_a_hover_says_how_far_above_the_fingertip_stayed():
    st = EstimatorStats(frames=50, frames_with_hand=40, frames_with_fingertip=30, lowest_gap_m=0.0051)
    reason = shortfall_reason(_empty_path(st))
    assert EstimatorConfig().touch_start_gap_m == 0.00075
    assert reason.startswith(
        "the hand never touched the object: the fitted fingertip stayed at least 5.1 mm above the surface "
        "(a touch begins at a gap under 0.75 mm): 50 frames, 40 with a hand, 30 with a fingertip, 0 with a touch"
    )


def test_a_fingertip_never_fitted_is_named_as_such():
    st = EstimatorStats(frames=50, frames_with_hand=40)
    reason = shortfall_reason(_empty_path(st))
    assert reason.startswith(
        "no fingertip could be fitted near the object in any of the 40 frames with a hand"
    )
    assert "hidden behind the hand or in the depth's shadow" in reason


@pytest.mark.parametrize(
    ("points", "expected"), [(10, None), (4, "only 4 contact points for 10 frames with a touch")]
)
def test_few_points_against_touching_frames(points, expected):
    st = EstimatorStats(
        frames=50,
        frames_with_hand=40,
        frames_with_fingertip=20,
        frames_with_touch=10,
        regions_paired=10,
        regions_decided=4,
        lowest_gap_m=0.0,
    )
    reason = shortfall_reason(_empty_path(st, points))
    assert reason == expected if expected is None else reason.startswith(expected)


def test_a_path_from_the_heat_trace_alone_says_so_and_is_no_shortfall():
    from thermoteach_app.core.estimator.reasons import trace_fallback_note

    st = EstimatorStats(frames=50, frames_with_hand=40)
    path = _empty_path(st, 12)
    assert trace_fallback_note(path) is None  # an ordinary path
    path.parameters["trace_fallback"] = {"fresh_heat_pixels": 900, "points": 12, "used": True}
    note = trace_fallback_note(path)
    assert note.startswith("no touch was seen") and "12 contact points follow the heat trace alone" in note
    assert "900 pixels of fresh heat" in note
    # its points are all there is: no shortfall (the frames with a touch are 0)
    assert shortfall_reason(path) is None
    # a trace too short to use: the reason says the heat showed none either
    empty = _empty_path(st)
    empty.parameters["trace_fallback"] = {"fresh_heat_pixels": 3, "points": 0, "used": False}
    assert trace_fallback_note(empty) is None
    assert shortfall_reason(empty).endswith(
        "nor did the heat show a trace (3 pixels of fresh heat): 50 frames, 40 with a hand, 0 with a fingertip, "
        "0 with a touch, 0 regions paired, 0 decided, 0 given up with the spot hidden"
    )
