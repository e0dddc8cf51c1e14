"""A few strokes of the stroke corpus (bench/bench_stroke_corpus.py), end to end, against issue 9's targets.

Quarter-resolution, fast strokes, rendered into a fresh cache; the ground-truth segmentation,
so that these test the planner on the estimator's points (the default CLI path with classical
segmentation has its own end-to-end test in tests/cli/test_robot_cli.py). Asserted: the
targets these strokes meet with the estimator of today (see docs/results.md, "Stroke corpus").
"""

import argparse

import pytest

from bench.bench_stroke_corpus import (
    CORPUS,
    MAX_DEV_MM,
    P95_DEV_MM,
    ROBOTS,
    SEEDS,
    TCP,
    plan_setup,
    run_corpus,
)
from thermoteach_app.cli.robot import _limits, plan_config

TESTED = ("q-line-lift-50", "q-line-pause-50", "q-L-plate-50")
#: Rendering three quarter-resolution strokes takes 2 to 8 minutes on two shared cores.
SLOW, LONG = pytest.mark.slow, pytest.mark.timeout(900)


def test_the_corpus_plans_as_check_and_export_do_and_uses_fresh_seeds():
    limits, plan = plan_setup(0.04)
    args = argparse.Namespace(speed=0.04, tcp=TCP, roll=None, dwell=False, config=None)
    assert limits == _limits(args) and plan == plan_config(args, limits)
    assert len(CORPUS) >= 40 and len(set(SEEDS)) == len(SEEDS) and min(SEEDS) >= 5000


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    strokes = [s for s in CORPUS if s.name in TESTED]
    return {
        r["name"]: r for r in run_corpus(strokes, tmp_path_factory.mktemp("corpus"), segmentation="truth")
    }


@pytest.mark.parametrize("name", TESTED)
@SLOW
@LONG
def test_a_corpus_stroke_checks_exports_rolls_calmly_and_moves_at_the_speed(results, name):
    r = results[name]
    for robot in ROBOTS:
        a = r["robots"][robot]
        assert a["check_ok"] and a["export_ok"], (robot, a.get("check_summary"), a.get("export_error"))
        assert a["roll_step_deg"]["max"] <= 5.0
        assert all(t["roll_turn_deg"] <= 1.0 for t in a["rest_turns"])
        assert 0.9 <= a["contact_speed_ratio"]["min"] and a["contact_speed_ratio"]["max"] <= 1.1
        assert a["robot_dev_mm"]["max"] <= 5.0  # the estimator's points at quarter resolution
    assert r["coverage"] >= 0.9


@SLOW
@LONG
def test_a_lift_and_re_touch_is_two_strokes_within_the_deviation_targets(results):
    r = results["q-line-lift-50"]
    for robot in ROBOTS:
        a = r["robots"][robot]
        assert a["strokes"] == 2
        assert a["robot_dev_mm"]["max"] <= MAX_DEV_MM and a["robot_dev_mm"]["p95"] <= P95_DEV_MM
        assert a["playback_dev_mm"]["max"] <= MAX_DEV_MM
    assert results["q-line-pause-50"]["robots"]["ur5e"]["rest_turns"][0]["roll_turn_deg"] <= 1.0


@SLOW
@LONG
def test_a_right_angle_corner_is_kept_within_the_deviation_targets(results):
    """The L's 90 degree corner at quarter resolution stays within both deviation targets.

    (Its contact points are dense enough at the corner that no vertex is put in: the corner
    reconstruction itself is tested on a zigzag in ``test_robot_corners.py``.)
    """
    r = results["q-L-plate-50"]
    for robot in ROBOTS:
        a = r["robots"][robot]
        assert a["robot_dev_mm"]["max"] <= MAX_DEV_MM and a["robot_dev_mm"]["p95"] <= P95_DEV_MM
        assert a["playback_dev_mm"]["max"] <= MAX_DEV_MM
