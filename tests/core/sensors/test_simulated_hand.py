"""The configurable hand: lean relative to the stroke, soft fingertip, finger and palm size, depth holes at its silhouette."""

from __future__ import annotations

import numpy as np
import pytest
from sim_support import FAST

from thermoteach_app.core.frames import Label
from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.hand import HandShape

PLATE_TOP_Z = 0.01
KNUCKLE_HAND = np.array([[sum(HandShape().phalanges_m), 0.0, 0.0]])  # the index finger's knuckle, hand frame


def _wrist_heading(cell: SimulatedCell, t: float) -> np.ndarray:
    """Unit vector in the table plane from the fingertip toward the knuckle at time ``t``."""
    hand = cell.hand_state(t)
    d = hand.T_world_hand.apply(KNUCKLE_HAND)[0] - hand.T_world_hand.translation
    return d[:2] / np.linalg.norm(d[:2])


def _true_tangent(cell: SimulatedCell, t: float) -> np.ndarray:
    """Direction of travel in the table plane from the true stroke (finite differences of the polyline)."""
    truth = cell.stroke_truth()
    world = cell.T_world_sensor.apply(truth.polyline_sensor)
    i = int(np.searchsorted(truth.times_s, t))
    d = world[min(i + 4, len(world) - 1), :2] - world[max(i - 4, 0), :2]
    return d / np.linalg.norm(d)


@pytest.mark.parametrize(
    ("lean", "expected"),
    [("along", lambda t: -t), ("against", lambda t: t), ("left", lambda t: np.array([-t[1], t[0]]))],
)
@pytest.mark.parametrize("stroke", ["line", "arc"])
def test_hand_leans_relative_to_the_stroke_tangent(lean, expected, stroke):
    cell = SimulatedCell(SimulationConfig(stroke=stroke, hand_lean=lean, seconds=1.0, **FAST))
    p = cell.plan
    for t in np.linspace(p.t_touch_s + 0.3, p.t_lift_s - 0.3, 5):
        want = expected(_true_tangent(cell, t))
        got = _wrist_heading(cell, t)
        # On the arc (24 degrees/s, below the 90 degrees/s limit) the lean keeps up exactly.
        assert np.degrees(np.arccos(np.clip(got @ want, -1, 1))) < 1.0


def test_right_lean_is_the_mirror_of_left():
    cells = {k: SimulatedCell(SimulationConfig(hand_lean=k, seconds=1.0, **FAST)) for k in ("left", "right")}
    t = 0.5 * (cells["left"].plan.t_touch_s + cells["left"].plan.t_lift_s)
    tangent = _true_tangent(cells["left"], t)
    left, right = (_wrist_heading(c, t) for c in cells.values())
    np.testing.assert_allclose(left, -right, atol=1e-9)
    assert (
        tangent[0] * left[1] - tangent[1] * left[0] > 0.999
    )  # left of the direction of travel, seen from above


def test_lean_turns_at_a_bounded_rate_through_zigzag_corners():
    rate = 90.0
    cell = SimulatedCell(
        SimulationConfig(stroke="zigzag", hand_lean="along", hand_turn_rate_deg_s=rate, **FAST)
    )
    p = cell.plan
    ts = np.arange(p.t_touch_s - 0.5, p.t_lift_s + 0.5, 0.01)
    heading = np.array([_wrist_heading(cell, t) for t in ts])
    turn = np.degrees(np.arccos(np.clip(np.sum(heading[1:] * heading[:-1], axis=1), -1, 1)))
    assert turn.max() <= rate * 0.01 + 1e-6  # never faster than the limit: no flip at a corner
    assert turn.max() > 0.8 * rate * 0.01  # and it does turn at the limit after each corner
    # The zigzag's legs head +-53 degrees off +x; the wrist (behind the finger) stays on the -x
    # side throughout, between the two legs' reversed headings.
    angle = np.degrees(np.arctan2(heading[:, 1], heading[:, 0])) % 360
    legs = np.degrees(np.arctan2(3.0, np.sqrt(3.75**2 - 3.0**2)))
    assert np.all((angle > 180 - legs - 1) & (angle < 180 + legs + 1))


@pytest.mark.parametrize("finger_radius", [0.006, 0.008, 0.011])
def test_soft_fingertip_flattens_on_the_surface_with_the_contact_radius(finger_radius):
    import open3d as o3d

    a = 0.005
    cfg = SimulationConfig(
        soft_fingertip=True,
        finger_width_m=2 * finger_radius,
        contact_radius_m=a,
        pressure_variation=0.0,
        seconds=1.0,
        **FAST,
    )
    cell = SimulatedCell(cfg)
    p = cell.plan
    for t in np.linspace(p.t_touch_s - 0.3, p.t_lift_s + 0.3, 7):
        hand = cell.hand_state(float(t))
        assert hand.vertices_world[:, 2].min() >= PLATE_TOP_Z - 1e-9  # no hand point below the surface
    t = 0.5 * (p.t_touch_s + p.t_lift_s)
    hand = cell.hand_state(t)
    foot = p.state(t)[0]
    # Rays cast up from 0.1 mm below the plate on a 0.05 mm grid: those that meet the hand right at
    # the plate's surface hit the flat patch; its area gives its radius.
    step, below = 5e-5, 1e-4
    g = np.arange(-2 * a, 2 * a + step / 2, step)
    gx, gy = np.meshgrid(g, g)
    origins = np.stack(
        [foot[0] + gx.ravel(), foot[1] + gy.ravel(), np.full(gx.size, PLATE_TOP_Z - below)], axis=1
    )
    o_h = hand.T_hand_world.apply(origins)
    d_h = np.tile(hand.T_hand_world.rotation @ np.array([0.0, 0.0, 1.0]), (o_h.shape[0], 1))
    rays = o3d.core.Tensor(np.hstack([o_h, d_h]).astype(np.float32))
    t_hit = hand.scene.cast_rays(rays)["t_hit"].numpy()
    flat = np.abs(t_hit - below) < 2e-6
    radius = np.sqrt(flat.sum() * step**2 / np.pi)
    assert radius == pytest.approx(a, rel=0.02)
    centre = np.array([gx.ravel()[flat].mean(), gy.ravel()[flat].mean()])
    assert np.linalg.norm(centre) < 5e-5  # the true contact point is the patch's centre
    # A rigid tip presses through the surface instead: no flat patch.
    rigid = SimulatedCell(SimulationConfig(**{**cfg.to_dict(), "soft_fingertip": False}))
    hand_r = rigid.hand_state(t)
    d_r = np.tile(hand_r.T_hand_world.rotation @ np.array([0.0, 0.0, 1.0]), (len(origins), 1))
    rays_r = o3d.core.Tensor(np.hstack([hand_r.T_hand_world.apply(origins), d_r]).astype(np.float32))
    assert np.sum(np.abs(hand_r.scene.cast_rays(rays_r)["t_hit"].numpy() - below) < 2e-6) < 0.01 * flat.sum()


def test_soft_fingertip_patch_follows_the_pressure():
    cfg = SimulationConfig(soft_fingertip=True, pressure_variation=0.5, seed=4, seconds=1.0, **FAST)
    cell = SimulatedCell(cfg)
    p = cell.plan
    for t in np.linspace(p.t_touch_s + 0.2, p.t_lift_s - 0.2, 6):
        hand = cell.hand_state(float(t))
        foot, _, _, pressure = p.state(float(t))
        v = hand.vertices_world
        # flattened onto the plane through the contact foot, which the simulator finds by
        # open3d's float32 ray cast: on the plate to its precision (2^-25 m near 0.25 m)
        on = np.abs(v[:, 2] - PLATE_TOP_Z) < 1e-7
        r_flat = np.linalg.norm(v[on, :2] - foot[:2], axis=1).max()
        assert r_flat == pytest.approx(
            cfg.contact_radius_m * np.cbrt(pressure), rel=1e-4
        )  # Hertz: a ~ p^(1/3)


def test_palm_scale_moves_the_wrist_by_the_palm_length():
    base = SimulatedCell(SimulationConfig(seconds=0.5, **FAST))
    big = SimulatedCell(SimulationConfig(palm_scale=1.5, seconds=0.5, **FAST))
    dx = big.hand_mesh.vertices[:, 0].max() - base.hand_mesh.vertices[:, 0].max()
    assert dx == pytest.approx(0.5 * HandShape().palm_m[0], abs=1e-9)
    wy = np.ptp(big.hand_mesh.vertices[:, 1]) - np.ptp(base.hand_mesh.vertices[:, 1])
    assert wy > 0.02  # a wider palm


@pytest.mark.parametrize("width", [1, 3])
def test_depth_holes_along_the_hand_silhouette(width):
    import cv2

    kw = dict(seed=2, depth_dropout=0.0, depth_scale=0.5, rgb_scale=0.25)
    plain = SimulatedCell(SimulationConfig(**kw))
    holes = SimulatedCell(SimulationConfig(depth_edge_holes_px=width, **kw))
    i = int(round(0.5 * (plain.plan.t_touch_s + plain.plan.t_lift_s) * plain.frame_rate_hz))
    (f0, t0), (f1, t1) = plain.render_with_truth(i), holes.render_with_truth(i)
    np.testing.assert_array_equal(t0.labels, t1.labels)
    new = np.isnan(f1.depth_m) & ~np.isnan(f0.depth_m)
    assert not np.any(np.isnan(f0.depth_m) & ~np.isnan(f1.depth_m))  # only holes added
    both = ~np.isnan(f1.depth_m)
    np.testing.assert_array_equal(f0.depth_m[both], f1.depth_m[both])
    # Every new hole lies within `width` px (chessboard distance) of the hand's silhouette.
    hand = t0.labels == Label.HAND
    edge = np.zeros_like(hand)
    edge[:, :-1] |= hand[:, :-1] != hand[:, 1:]
    edge[:, 1:] |= hand[:, :-1] != hand[:, 1:]
    edge[:-1] |= hand[:-1] != hand[1:]
    edge[1:] |= hand[:-1] != hand[1:]
    dist = cv2.distanceTransform((~edge).astype(np.uint8), cv2.DIST_C, 3)
    assert new.sum() > 100 * width
    assert dist[new].max() <= width - 1
    assert np.any(new & hand) and np.any(new & ~hand)  # both sides of the silhouette


@pytest.mark.parametrize("lean", ["fixed", "along"])
def test_whole_forearm_render_matches_a_full_image_cast(lean):
    # The per-frame image boxes must cover every pixel where the hand is in front of the scene:
    # compare with casting all pixels against the hand.
    cell = SimulatedCell(SimulationConfig(hand_lean=lean, render_whole_forearm=True, **FAST))
    p = cell.plan
    t = 0.5 * (p.t_touch_s + p.t_lift_s)
    hand = cell.hand_state(t)
    for view in (cell.depth_stream.view, cell.thermal_stream.view):
        every = np.arange(view.dirs.shape[0])
        full = view.cast_hand(hand.scene, hand.T_hand_world, every).pixels
        boxed = view.cast_hand(hand.scene, hand.T_hand_world, view.roi(hand.groups)).pixels
        assert full.size > 300
        np.testing.assert_array_equal(np.sort(boxed), np.sort(full))
    _, truth = cell.render_with_truth(int(round(t * cell.frame_rate_hz)))
    hand_now = cell.hand_state(round(t * cell.frame_rate_hz) / cell.frame_rate_hz)
    view = cell.depth_stream.view
    full = view.cast_hand(hand_now.scene, hand_now.T_hand_world, np.arange(view.dirs.shape[0])).pixels
    assert np.array_equal(np.flatnonzero(truth.labels.ravel() == Label.HAND), np.sort(full))
