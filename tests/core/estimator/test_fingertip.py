"""Touch and anchor from the fitted fingertip: against the analytic capsule over a plane, from any viewpoint."""

import numpy as np
import pytest
from estimator_scenes import Z0, capsule_finger_points, plane_points

from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.fingertip import find_fingertip, fit_sphere, fit_surface_patch
from thermoteach_app.core.estimator.pipeline import ContactEstimator


def _rotation_about_x(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def seen_from(
    view_deg: float, *, radius_m=0.008, gap_m=0.0, pitch_deg=45.0, azimuth_deg=180.0, noise_m=1.5e-4
):
    """Object and hand points a sensor at the origin sees of a capsule over a plane tilted by ``view_deg``.

    The scene (plane z = Z0 facing the sensor, finger touching at (0, 0, Z0)) is rotated about
    the contact point, so the sensor looks at the surface ``view_deg`` off its normal. Only
    points facing the sensor and not hidden behind the finger are kept; depth noise is added.
    Returns (object points, hand points, true contact point, surface normal toward the sensor).
    """
    rng = np.random.default_rng(int(view_deg * 10 + radius_m * 1e4))
    contact = np.array([0.0, 0.0, Z0])
    rot = _rotation_about_x(view_deg)
    obj = plane_points(0.05, 0.0008, jitter_m=0.0002, seed=3)
    hand = capsule_finger_points(
        (0.0, 0.0),
        radius_m=radius_m,
        gap_m=gap_m,
        pitch_deg=pitch_deg,
        azimuth_deg=azimuth_deg,
        spacing_m=0.0006,
    )
    # the capsule's axis (for the visibility test) in the unrotated scene
    az, pitch = np.deg2rad(azimuth_deg), np.deg2rad(pitch_deg)
    u = np.array([np.cos(az) * np.cos(pitch), np.sin(az) * np.cos(pitch), -np.sin(pitch)])
    c = np.array([0.0, 0.0, Z0 - gap_m - radius_m])
    obj = (obj - contact) @ rot.T + contact
    hand = (hand - contact) @ rot.T + contact
    c = (c - contact) @ rot.T + contact
    u = rot @ u
    normal = rot @ np.array([0.0, 0.0, -1.0])

    def hidden(p):
        # the ray from the sensor (origin) to p passes through the capsule before reaching p
        ts = np.linspace(0.0, 1.0, 400)[None, :, None]
        q = p[:, None, :] * ts  # (N, T, 3)
        d = q - c
        lam = np.clip(d @ u, 0.0, 0.06)
        dist = np.linalg.norm(d - lam[..., None] * u, axis=2)
        before = np.linalg.norm(q, axis=2) < np.linalg.norm(p, axis=1)[:, None] - 1e-3
        return np.any((dist < radius_m - 1e-4) & before, axis=1)

    obj = obj[~hidden(obj)]
    # hand points facing the sensor and not hidden by another part of the finger
    d = hand - c
    lam = np.clip(d @ u, 0.0, None)
    outward = d - lam[:, None] * u
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", outward, -hand) > 0
    hand = hand[facing]
    hand = hand[~hidden(hand)]
    obj = obj + rng.normal(0.0, noise_m, obj.shape) * (obj / np.linalg.norm(obj, axis=1, keepdims=True))
    hand = hand + rng.normal(0.0, noise_m, hand.shape) * (hand / np.linalg.norm(hand, axis=1, keepdims=True))
    return obj, hand, contact, normal


def test_sphere_fit_is_exact_on_a_sphere():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] > 0.3]  # a cap only
    c, r = fit_sphere(np.array([0.1, -0.2, 1.0]) + 0.009 * d)
    assert np.allclose(c, [0.1, -0.2, 1.0], atol=1e-9) and r == pytest.approx(0.009, abs=1e-9)


def test_surface_patch_follows_a_cylinder_and_extends_under_a_hole():
    # a cylinder of 150 mm radius (the simulated cell's), points missing where a finger would be
    rng = np.random.default_rng(1)
    s = rng.uniform(-0.03, 0.03, (4000, 2))
    s = s[np.hypot(s[:, 0], s[:, 1]) > 0.01]
    R = 0.15
    pts = np.c_[s[:, 0], s[:, 1], Z0 - (np.sqrt(R**2 - s[:, 0] ** 2) - R)]
    patch = fit_surface_patch(pts, np.array([0.0, 0.0, 0.0]))
    # under the hole: the true surface point at (0, 0, Z0) has zero height, a point 5 mm in
    # front of it (toward the sensor) 5 mm
    assert patch.height(np.array([[0.0, 0.0, Z0]]))[0] == pytest.approx(0.0, abs=5e-5)
    assert patch.height(np.array([[0.0, 0.0, Z0 - 0.005]]))[0] == pytest.approx(0.005, abs=5e-5)
    foot, n = patch.foot(np.array([0.004, 0.0, Z0 - 0.01]))
    assert np.allclose(n, [0.0, 0.0, -1.0], atol=0.03)
    assert foot[2] == pytest.approx(Z0 - (np.sqrt(R**2 - foot[0] ** 2) - R), abs=5e-5)


@pytest.mark.parametrize("view_deg", [0.0, 30.0, 53.0, 70.0])
def test_touch_and_anchor_from_any_viewpoint(view_deg):
    obj, hand, contact, normal = seen_from(view_deg)
    tip = find_fingertip(obj, hand)
    assert tip is not None
    assert np.linalg.norm(tip.anchor - contact) < 0.0008
    assert abs(tip.gap_m) < 0.0008
    assert tip.radius_m == pytest.approx(0.008, abs=4e-4)
    assert float(tip.normal @ normal) > 0.999


@pytest.mark.parametrize("radius_m", [0.006, 0.011])
def test_finger_radius_is_measured_not_assumed(radius_m):
    obj, hand, contact, _ = seen_from(0.0, radius_m=radius_m)
    tip = find_fingertip(obj, hand)
    assert tip is not None
    assert tip.radius_m == pytest.approx(radius_m, abs=5e-4)
    assert np.linalg.norm(tip.anchor - contact) < 0.001


@pytest.mark.parametrize("view_deg", [0.0, 60.0])
def test_hover_of_5_mm_is_measured_and_refused(view_deg):
    obj, hand, _, _ = seen_from(view_deg, gap_m=0.005)
    tip = find_fingertip(obj, hand)
    assert tip is not None and tip.gap_m == pytest.approx(0.005, abs=0.0008)
    # the estimator refuses it: no anchor, no contact point
    est = ContactEstimator(EstimatorConfig(method="anchor"))
    temps = np.full(len(obj), 22.0)
    assert est.step(0, 0.0, obj, temps, hand) == []
    # and says how far above the fingertip stayed, for process's one-line reason
    assert est.stats.frames_with_fingertip == 1 and est.stats.frames_with_touch == 0
    assert est.stats.lowest_gap_m == pytest.approx(0.005, abs=0.0008)


def test_touch_seen_straight_from_above_gives_a_contact_point():
    obj, hand, contact, _ = seen_from(0.0)
    est = ContactEstimator(EstimatorConfig(method="anchor"))
    pts = est.step(0, 0.0, obj, np.full(len(obj), 22.0), hand)
    assert len(pts) == 1 and np.linalg.norm(pts[0].position - contact) < 0.0008
    # the paper's ring sees no touch from there: the visible hand and object points are a
    # finger radius apart
    ring = ContactEstimator(EstimatorConfig(method="anchor", anchor_method="ring"))
    assert ring.step(0, 0.0, obj, np.full(len(obj), 22.0), hand) == []


def test_a_surface_not_seen_near_the_contact_gives_no_fingertip():
    # with the object's points within 16 mm of the contact hidden (finger, silhouette holes)
    # the surface under the finger is extrapolated and the touch found; with none within
    # 26 mm (3.25 radii) it would be a guess: no fingertip
    obj, hand, contact, _ = seen_from(0.0)
    r = np.hypot(obj[:, 0] - contact[0], obj[:, 1] - contact[1])
    tip = find_fingertip(obj[r > 0.016], hand)
    assert tip is not None and np.linalg.norm(tip.anchor - contact) < 0.001
    assert find_fingertip(obj[r > 0.026], hand) is None
    # the bound is in fitted finger radii: a wider allowance takes the extrapolation
    wide = find_fingertip(obj[r > 0.026], hand, max_support_radii=3.5)
    assert wide is not None and np.linalg.norm(wide.anchor - contact) < 0.002


def test_no_hand_or_far_hand_gives_no_fingertip():
    obj, hand, _, _ = seen_from(0.0, gap_m=0.05)
    assert find_fingertip(obj, np.empty((0, 3))) is None
    assert find_fingertip(obj, hand) is None  # 5 cm above: out of reach


def test_a_forearm_resting_on_points_labelled_object_does_not_hide_the_fingertip():
    # seen from above, the touching fingertip's visible points lie about a finger radius from
    # the nearest visible object point; a segmentation that calls the table object puts object
    # points right under the forearm, 60-140 mm away (the classical one on held-out recordings)
    obj, hand, contact, _ = seen_from(0.0)
    # holes in the depth at the finger's silhouette (the 3D sensor's edge artefacts and its
    # shadow) widen that gap to 11-13 mm
    obj = obj[np.hypot(obj[:, 0] - contact[0], obj[:, 1] - contact[1]) > 0.016]
    rng = np.random.default_rng(9)
    table, forearm = [], []
    for x in (-0.14, -0.10, -0.06):
        # a patch of "object" points (the table) with a few hand points resting on it
        t = np.column_stack([rng.uniform(-0.004, 0.004, (40, 2)) + [x, 0.0], np.full(40, Z0 + 0.01)])
        table.append(t)
        forearm.append(t[:12] - [0.0, 0.0, 0.0005])
    obj2 = np.vstack([obj, *table])
    hand2 = np.vstack([hand, *forearm])
    # the places of the hand nearest the object are the forearm's: each is tried and fails
    tip = find_fingertip(obj2, hand2)
    assert tip is not None
    assert np.linalg.norm(tip.anchor - contact) < 0.0008
    # with the seeds limited to the nearest 10 mm band (the old rule) the fingertip is not found
    assert find_fingertip(obj2, hand2, seed_reach_m=0.0) is None


def test_a_touch_begins_near_the_surface_and_ends_above_the_touch_gap():
    # the analytic capsule at known gaps, frame after frame at 10 Hz (method anchor: a touch is
    # a contact point). Descending 1.0 mm above: not yet a touch (it begins under 0.75 mm);
    # 0.3 mm: a touch, which goes on at 1.0 mm (under touch_gap_m, 1.5 mm) and ends at 2.0 mm;
    # back at 1.0 mm it does not begin again. Without a hand the touch ends as well.
    scenes = {g: seen_from(30.0, gap_m=g) for g in (0.001, 0.0003, 0.002)}
    measured = {g: find_fingertip(o, h).gap_m for g, (o, h, _, _) in scenes.items()}
    assert measured[0.001] == pytest.approx(0.001, abs=2e-4)  # the fit sees the true gap
    cfg = EstimatorConfig(method="anchor")
    assert cfg.touch_start_gap_m < measured[0.001] < cfg.touch_gap_m
    est = ContactEstimator(cfg)
    touched = []
    for k, g in enumerate((0.001, 0.0003, 0.001, 0.002, 0.001, 0.0003, None, 0.001)):
        obj, hand = (scenes[g][0], scenes[g][1]) if g is not None else (scenes[0.001][0], np.zeros((0, 3)))
        touched.append(len(est.step(k, 0.1 * k, obj, np.full(len(obj), 22.0), hand)) == 1)
    assert touched == [False, True, True, False, False, True, False, False]
    # with the start limit at the touch gap (no hysteresis) the descending frame reads as a touch
    flat = ContactEstimator(EstimatorConfig(method="anchor", touch_start_gap_m=cfg.touch_gap_m))
    obj, hand = scenes[0.001][0], scenes[0.001][1]
    assert len(flat.step(0, 0.0, obj, np.full(len(obj), 22.0), hand)) == 1
    with pytest.raises(ValueError, match="touch_start_gap_m"):
        EstimatorConfig(touch_start_gap_m=0.002)


def test_the_first_frame_of_a_touch_down_fits_a_tip_on_the_surface():
    # the simulated line experiment's seed 109 (half resolution, the simulator's labels): in the
    # first frame of contact the tip's cap is not seen, and a search that kept the farthest place
    # on the axis put the tip sphere 4.1 mm into the plate (refused: the touch came a frame
    # late). The least extended place gives a touch at the true contact.
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import segment
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    cfg = SimulationConfig(
        length_m=0.15,
        speed_m_s=0.03,
        material="abs",
        pressure_variation=0.3,
        depth_scale=0.5,
        rgb_scale=0.25,
        seed=109,
    )
    cell = SimulatedCell(cfg)
    frame, truth = cell.render_with_truth(11)
    assert truth.contact_point_sensor is not None  # the first frame in contact
    cloud = fuse_frame(frame, cell.rig)
    labels = segment(cloud, "truth", truth_pixel_labels=truth.labels)
    est = EstimatorConfig()
    tip = find_fingertip(
        cloud.xyz[labels == 1], cloud.xyz[labels == 2], radius_bounds_m=est.finger_radius_bounds_m
    )
    assert tip is not None and -2e-3 < tip.gap_m < est.touch_start_gap_m
    assert np.linalg.norm(tip.anchor - truth.contact_point_sensor) < 1.5e-3
