"""The live contact estimate of a take: the points against the simulator's stroke, skipping, projection."""

import cv2
import numpy as np
import pytest

from thermoteach_app.core.evaluation import evaluate_points
from thermoteach_app.core.live_estimate import LiveEstimate, project_to_camera
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

CFG = SimulationConfig(length_m=0.06, depth_scale=0.35, rgb_scale=0.25, hover_s=0.3, tail_s=0.5, seed=41)


@pytest.fixture(scope="module")
def take():
    cell = SimulatedCell(CFG)
    frames = []
    while (f := cell.read()) is not None:
        frames.append((f, cell.truth()))
    return cell.rig, frames, cell.stroke_truth()


def test_projection_matches_opencv(take):
    rig = take[0]
    rng = np.random.default_rng(0)
    pts = np.column_stack(
        [rng.uniform(-0.2, 0.2, 50), rng.uniform(-0.15, 0.15, 50), rng.uniform(0.7, 1.2, 50)]
    )
    for name, cam, T in (
        ("rgb", rig.rgb_camera, rig.T_rgb_sensor),
        ("thermal", rig.thermal_camera, rig.T_thermal_sensor),
    ):
        R, t = T.matrix[:3, :3], T.matrix[:3, 3]
        ref, _ = cv2.projectPoints(pts, cv2.Rodrigues(R)[0], t, cam.K, cam.dist_array)
        np.testing.assert_allclose(project_to_camera(pts, rig, name), ref.reshape(-1, 2), atol=1e-6)
    with pytest.raises(ValueError, match="rgb"):
        project_to_camera(pts, rig, "depth")


def test_frames_that_wait_are_replaced_and_counted(take):
    rig, frames, _ = take
    live = LiveEstimate(rig, segmentation="truth")
    for f, t in frames[:3]:
        live.submit(f, t)
    snap = live.process_pending()
    assert snap is not None and (snap.frames_done, snap.frames_skipped) == (1, 2)
    assert live.process_pending() is None  # nothing waits
    assert set(snap.stage_s) == {"fusion", "segmentation", "estimator"}


@pytest.mark.parametrize("every", [1, 3])
def test_live_points_follow_the_true_stroke(take, every):
    # every frame, and every third frame (the live estimate falling behind a fast source)
    rig, frames, stroke = take
    live = LiveEstimate(rig, segmentation="truth")
    seen = []
    for k, (f, t) in enumerate(frames):
        live.submit(f, t)
        if k % every == every - 1:
            snap = live.process_pending()
            seen.append(snap.count)
    snap = live.finish()
    contact = sum(t.contact_point_sensor is not None for _, t in frames)
    assert snap.frames_skipped == len(frames) - snap.frames_done
    assert np.all(np.diff(seen) >= 0)  # points only accumulate while recording
    assert seen[len(seen) // 2] > 0  # they appear during the take, not only at its end
    assert snap.count >= 0.6 * contact / every
    err = evaluate_points(snap.positions_sensor_m, stroke.polyline_sensor)
    assert err.mean_deviation_mm < 1.0
    assert np.all(np.diff(snap.frame_indices) > 0)
